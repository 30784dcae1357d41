"""A parametric curve drawn as it grows with t: an animated GIF."""
import glpipe
from glpipe.playground import write_animation
from common import HERE, options

args = options(__doc__, size=(320, 320))
pg = glpipe.Playground(HERE / "parametric_curve.frag", size=args.size)
frames = list(pg.frames(args.frames, fps=args.frames / 6.2832))  # one period over the animation
write_animation(args.out / "parametric_curve.gif", frames, fps=12)
print(f"wrote {args.out / 'parametric_curve.gif'}")
