"""Regenerate the pictures of the README under docs/ (run from the repository root)."""
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

import glpipe
from glpipe.frame import write_png

DOCS = Path("docs")


def mosaic(names, size, path, columns, zoom=None):
    """Renders side by side with captions; ``zoom``: render at the scene's own size (shapes are in
    its pixels) and enlarge by that factor instead of rendering at ``size``."""
    font = ImageFont.load_default(size=13)
    tiles = []
    for name in names:
        scene = glpipe.load_scene(f"scenes/{name}.toml")
        frame = glpipe.render(scene if zoom else scene.with_size(size))
        tile = Image.fromarray(np.ascontiguousarray(frame.color)).convert("RGB")
        if zoom:
            tile = tile.resize((tile.width * zoom, tile.height * zoom), Image.NEAREST).crop((0, 0, *size))
        canvas = Image.new("RGB", (size[0], size[1] + 20), (24, 26, 30))
        canvas.paste(tile, (0, 20))
        ImageDraw.Draw(canvas).text((4, 3), f"{name}.toml", fill=(230, 232, 235), font=font)
        tiles.append(canvas)
    rows = -(-len(tiles) // columns)
    sheet = Image.new("RGB", (columns * (size[0] + 4) + 4, rows * (size[1] + 24) + 4), (24, 26, 30))
    for k, tile in enumerate(tiles):
        sheet.paste(tile, (4 + (k % columns) * (size[0] + 4), 4 + (k // columns) * (size[1] + 24)))
    write_png(path, np.asarray(sheet))


def playground_sheet(path):
    """The playground examples, run at their default sizes, on one sheet (middle frame of each GIF)."""
    out = Path("out/playground")
    for script in ("implicit_curve", "shading_modes", "cubemap_reflection", "parametric_curve", "raymarch_phong", "solid_texture"):
        subprocess.run([sys.executable, f"examples/playground/{script}.py", "--out", str(out)], check=True)
    tiles = []
    for name in ("implicit_curve.png", "parametric_curve.gif", "raymarch_phong.gif", "solid_texture.gif",
                 "cubemap_reflection.png", "shading_modes.png"):
        image = Image.open(out / name)
        if getattr(image, "n_frames", 1) > 1:
            image.seek(image.n_frames // 2)
        image = image.convert("RGB")
        image.thumbnail((720, 200))
        tiles.append(image)
    width = max(sum(t.width for t in tiles[:5]) + 24, tiles[5].width + 8)
    sheet = Image.new("RGB", (width, 200 * 2 + 12), (24, 26, 30))
    x = 4
    for t in tiles[:5]:
        sheet.paste(t, (x, 4))
        x += t.width + 4
    sheet.paste(tiles[5], (4, 208))
    write_png(path, np.asarray(sheet))


def main():
    DOCS.mkdir(exist_ok=True)
    glpipe.render(glpipe.load_scene("scenes/showcase.toml")).save(DOCS / "showcase.png")
    mosaic(["texture_perspective", "texture_affine", "checker_repeat", "bump_sphere", "transparency",
            "textured_mesh"], (256, 192), DOCS / "textures.png", columns=3)
    mosaic(["mirror_sky", "debug_faces", "dynamic_reflection", "solid_textures", "volume_box"], (256, 192),
           DOCS / "environment.png", columns=5)
    mosaic(["lines_and_circles", "polygons_and_curves", "clipping_partition"], (384, 256), DOCS / "shapes.png",
           columns=3, zoom=2)
    mosaic(["bresenham_ideal"], (384, 168), DOCS / "bresenham.png", columns=1, zoom=12)
    mosaic(["outcodes"], (320, 240), DOCS / "outcodes.png", columns=1, zoom=2)
    mosaic(["bsp_painter", "abuffer"], (320, 240), DOCS / "hidden.png", columns=2)
    playground_sheet(DOCS / "playground.png")
    glpipe_cli = [sys.executable, "-m", "glpipe"]
    subprocess.run([*glpipe_cli, "compare", "scenes/showcase.toml", "--size", "384x216", "-o", str(DOCS / "compare_showcase.png")])
    subprocess.run([*glpipe_cli, "compare", "scenes/validation/affine_floor_crop.toml", "-o", str(DOCS / "compare_affine_crop.png")])
    subprocess.run([*glpipe_cli, "compare", *sorted(map(str, Path("scenes").glob("*.toml"))), "--report", "out/report"])
    subprocess.run(["bash", "scripts/report_screenshot.sh", "out/report/index.html", str(DOCS / "report.png"), "1300x760"], check=True)
    print("docs/ updated")


if __name__ == "__main__":
    main()
