"""Writes the validation scenes' own images (run once; the PNGs are committed).

seam_cross.png   a 4:3 cross of six 16 px cube faces whose texels name themselves:
                 R = the texel's column (s), G = its row (t), B = the face. A texel taken from
                 the wrong face, column or row shows as a wrong colour, where flat faces hide it.
alpha_tiles.png  16 x 16 RGBA: colour cells whose alpha steps from 1/8 to 1, so a blend that
                 ignores the texture's alpha changes the picture.
npot_noise.png   96 x 80 random texels (seeded): not a power of two, so its mipmap chain has odd
                 sizes (6 x 5, 3 x 2) where one box filter differs from another, and random
                 texels make every level differ from its neighbours.
"""
from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent / "assets"
FACE = 16
# (row, column) of each face in the 4:3 cross glpipe reads (glpipe/environment.py)
CELLS = {"px": (1, 2), "nx": (1, 0), "py": (0, 1), "ny": (2, 1), "pz": (1, 1), "nz": (1, 3)}


def seam_cross() -> np.ndarray:
    image = np.zeros((3 * FACE, 4 * FACE, 4), dtype=np.uint8)
    t, s = np.meshgrid(np.arange(FACE), np.arange(FACE), indexing="ij")
    for face, (r, c) in enumerate(CELLS.values()):
        cell = image[r * FACE:(r + 1) * FACE, c * FACE:(c + 1) * FACE]
        cell[..., 0] = 8 + 16 * s
        cell[..., 1] = 8 + 16 * t
        cell[..., 2] = 30 + 40 * face
        cell[..., 3] = 255
    return image


def alpha_tiles() -> np.ndarray:
    y, x = np.meshgrid(np.arange(16), np.arange(16), indexing="ij")
    image = np.zeros((16, 16, 4), dtype=np.uint8)
    image[..., 0] = np.where((x // 4) % 2 == 0, 230, 40)
    image[..., 1] = np.where((y // 4) % 2 == 0, 200, 60)
    image[..., 2] = 90
    image[..., 3] = np.minimum(32 * (1 + (x + y) // 4), 255)
    return image


def npot_noise() -> np.ndarray:
    rng = np.random.default_rng(13)
    image = rng.integers(0, 256, size=(80, 96, 4), dtype=np.uint8)
    image[..., 3] = 255
    return image


if __name__ == "__main__":
    HERE.mkdir(exist_ok=True)
    Image.fromarray(seam_cross(), "RGBA").save(HERE / "seam_cross.png")
    Image.fromarray(alpha_tiles(), "RGBA").save(HERE / "alpha_tiles.png")
    Image.fromarray(npot_noise(), "RGBA").save(HERE / "npot_noise.png")
