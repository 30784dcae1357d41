"""A marble solid texture on a turning sphere: the pattern turns with the object (an animated GIF)."""
import math

import glpipe
from glpipe.playground import write_animation
from common import HERE, options

args = options(__doc__, size=(256, 256))
pg = glpipe.Playground(HERE / "solid_texture.frag", size=args.size)
fps = args.frames / (4 * math.pi)  # one turn: iTime from 0 to 4 pi at 0.5 rad/s
write_animation(args.out / "solid_texture.gif", list(pg.frames(args.frames, fps)), fps=12)
print(f"wrote {args.out / 'solid_texture.gif'}")
