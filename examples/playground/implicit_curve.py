"""The seed's implicit circle and line, and the plane's partition into F > 0, F = 0 and F < 0."""
import glpipe
from glpipe.frame import write_png
from common import HERE, options

args = options(__doc__)
pg = glpipe.Playground(HERE / "implicit_curve.frag", size=args.size)
pg.uniforms["u_radius"] = 0.6
write_png(args.out / "implicit_curve.png", pg.render())
print(f"wrote {args.out / 'implicit_curve.png'}")
