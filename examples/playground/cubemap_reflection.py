"""A mirror sphere in a cube map whose six faces are made here: each face its own colour and grid."""
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

import glpipe
from glpipe.frame import write_png
from common import HERE, options

FACES = {"px": (220, 60, 50), "nx": (60, 200, 200), "py": (230, 220, 80), "ny": (70, 60, 170),
         "pz": (70, 190, 80), "nz": (200, 80, 200)}

args = options(__doc__, size=(320, 320))
with tempfile.TemporaryDirectory() as folder:
    size = 128
    grid = (np.arange(size) % 16 < 2)
    for name, color in FACES.items():
        face = np.zeros((size, size, 3), dtype=np.uint8)
        face[:] = color
        face[grid, :] = 255
        face[:, grid] = 255
        Image.fromarray(face).save(Path(folder) / f"{name}.png")
    pg = glpipe.Playground(HERE / "cubemap_reflection.frag", size=args.size, channels=[folder])
    write_png(args.out / "cubemap_reflection.png", pg.render())
print(f"wrote {args.out / 'cubemap_reflection.png'}")
