"""Flat, Gouraud and Phong shading of the same faceted sphere, side by side."""
import glpipe
from glpipe.frame import write_png
from common import HERE, options

args = options(__doc__, size=(720, 240))
pg = glpipe.Playground(HERE / "shading_modes.frag", size=args.size)
write_png(args.out / "shading_modes.png", pg.render())
print(f"wrote {args.out / 'shading_modes.png'}")
