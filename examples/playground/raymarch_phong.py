"""Phong lighting on a ray-marched sphere with a moving light: an animated GIF."""
import math

import glpipe
from glpipe.playground import write_animation
from common import HERE, options

args = options(__doc__, size=(256, 256))
pg = glpipe.Playground(HERE / "raymarch_phong.frag", size=args.size)
fps = args.frames / (2 * math.pi)  # the light goes round once
write_animation(args.out / "raymarch_phong.gif", list(pg.frames(args.frames, fps)), fps=12)
print(f"wrote {args.out / 'raymarch_phong.gif'}")
