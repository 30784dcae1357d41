"""Regenerate the pictures of the README under docs/ (run from the repository root)."""
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

import glpipe
from glpipe.frame import write_png

DOCS = Path("docs")


def mosaic(names, size, path, columns):
    font = ImageFont.load_default(size=13)
    tiles = []
    for name in names:
        frame = glpipe.render(glpipe.load_scene(f"scenes/{name}.toml").with_size(size))
        tile = Image.fromarray(np.ascontiguousarray(frame.color)).convert("RGB")
        canvas = Image.new("RGB", (size[0], size[1] + 20), (24, 26, 30))
        canvas.paste(tile, (0, 20))
        ImageDraw.Draw(canvas).text((4, 3), f"{name}.toml", fill=(230, 232, 235), font=font)
        tiles.append(canvas)
    rows = -(-len(tiles) // columns)
    sheet = Image.new("RGB", (columns * (size[0] + 4) + 4, rows * (size[1] + 24) + 4), (24, 26, 30))
    for k, tile in enumerate(tiles):
        sheet.paste(tile, (4 + (k % columns) * (size[0] + 4), 4 + (k // columns) * (size[1] + 24)))
    write_png(path, np.asarray(sheet))


def main():
    DOCS.mkdir(exist_ok=True)
    glpipe.render(glpipe.load_scene("scenes/showcase.toml")).save(DOCS / "showcase.png")
    mosaic(["texture_perspective", "texture_affine", "checker_repeat", "bump_sphere", "transparency",
            "textured_mesh"], (256, 192), DOCS / "textures.png", columns=3)
    glpipe_cli = [sys.executable, "-m", "glpipe"]
    subprocess.run([*glpipe_cli, "compare", "scenes/showcase.toml", "--size", "384x216", "-o", str(DOCS / "compare_showcase.png")])
    subprocess.run([*glpipe_cli, "compare", *sorted(map(str, Path("scenes").glob("*.toml"))), "--report", "out/report"])
    subprocess.run(["bash", "scripts/report_screenshot.sh", "out/report/index.html", str(DOCS / "report.png"), "1300x760"], check=True)
    print("docs/ updated")


if __name__ == "__main__":
    main()
