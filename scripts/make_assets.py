"""Regenerate the files under scenes/assets (run from the repository root).

trefoil.obj: a tube around the trefoil knot x = sin t + 2 sin 2t, y = cos t - 2 cos 2t,
z = -sin 3t, with normals and texture coordinates, so the mesh-file path is exercised with a
shape no built-in primitive makes.

grass.png, rgb_cube.ply, tile.glb (scenes/mesh_visuals.toml): a cut-out (alpha 0 or 255, white
where it is 0), a cube with a vertex colour at each corner, and a glTF quad with an embedded
texture and a baseColorFactor.
"""
import math
from pathlib import Path

import numpy as np


def trefoil(segments=160, sides=14, tube=0.32, scale=0.33):
    t = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    curve = np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)], axis=1)
    tangent = np.roll(curve, -1, axis=0) - np.roll(curve, 1, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    # a frame that turns smoothly: project a fixed axis off the tangent, then complete it
    ref = np.array([0.0, 0.0, 1.0])
    normal = ref - tangent * (tangent @ ref)[:, None]
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    binormal = np.cross(tangent, normal)
    a = np.linspace(0, 2 * math.pi, sides, endpoint=False)
    ring = np.cos(a)[None, :, None] * normal[:, None] + np.sin(a)[None, :, None] * binormal[:, None]
    positions = (curve[:, None] + tube * ring) * scale
    uv = np.stack(np.meshgrid(np.arange(segments) / segments, np.arange(sides) / sides, indexing="ij"), -1)
    faces = []
    for i in range(segments):
        for j in range(sides):
            a0, a1 = i * sides + j, i * sides + (j + 1) % sides
            b0, b1 = ((i + 1) % segments) * sides + j, ((i + 1) % segments) * sides + (j + 1) % sides
            faces += [(a0, b0, a1), (a1, b0, b1)]
    return positions.reshape(-1, 3), ring.reshape(-1, 3), uv.reshape(-1, 2), np.array(faces)


def write_obj(path, positions, normals, uvs, faces):
    p, n, t = positions, normals, uvs
    # make the winding agree with the outward normals
    f = faces
    cross = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    if np.einsum("ij,ij->i", cross, n[f[:, 0]]).sum() < 0:
        f = f[:, ::-1]
    lines = ["# trefoil knot tube, made by scripts/make_assets.py"]
    lines += [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in p]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in n]
    lines += [f"vt {u:.5f} {v:.5f}" for u, v in t]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in tri) for tri in f]
    Path(path).write_text("\n".join(lines) + "\n")


def bricks(size=256, rows=8, cols=4, mortar=0.06, seed=3):
    """(colour, height, specular) images of a brick wall, each (size, size, 4) uint8, top row first."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    row = np.floor(y * rows)
    shifted = x * cols + 0.5 * (row % 2)
    col = np.floor(shifted)
    fy, fx = y * rows - row, shifted - col
    edge = np.minimum.reduce([fy, 1 - fy, (fx) * rows / cols, (1 - fx) * rows / cols])
    in_brick = edge > mortar
    tint = rng.uniform(0.75, 1.1, (rows + 1, cols + 2))[row.astype(int), col.astype(int) % (cols + 2)]
    grain = rng.normal(0, 0.04, (size, size))
    color = np.where(in_brick[..., None], np.stack([0.62 * tint, 0.28 * tint, 0.2 * tint], -1) + grain[..., None],
                     np.array([0.72, 0.7, 0.66]) + grain[..., None] * 0.5)
    # height: bricks raised with rounded edges, mortar low
    height = np.clip((edge - mortar) / 0.08, 0, 1) ** 0.5 * 0.8 + grain * 0.05
    shine = np.where(in_brick, 0.35 + grain * 2, 0.05)
    def rgba(c):
        c = np.clip(c, 0, 1)
        if c.ndim == 2:
            c = np.repeat(c[..., None], 3, axis=2)
        return np.concatenate([np.rint(c * 255), np.full(c.shape[:2] + (1,), 255)], axis=2).astype(np.uint8)
    return rgba(color), rgba(height), rgba(shine)


def write_png(path, image):
    from PIL import Image

    Image.fromarray(image).save(path, optimize=True)
    print(f"wrote {path}")


def cloud(size=32, seed=5):
    """A (D, H, W, 4) uint8 volume: soft coloured blobs in a clear box, for the 3D-texture scene."""
    rng = np.random.default_rng(seed)
    z, y, x = np.mgrid[0:size, 0:size, 0:size] / (size - 1)
    density = np.zeros((size, size, size))
    color = np.zeros((size, size, size, 3))
    for _ in range(7):
        centre = rng.uniform(0.0, 1.0, 3)
        radius = rng.uniform(0.15, 0.3)
        hue = rng.uniform(0.2, 1.0, 3)
        blob = np.exp(-(((x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2) / radius ** 2))
        density += blob
        color += blob[..., None] * hue
    color /= np.maximum(density, 1e-6)[..., None]
    shade = np.clip(density, 0, 1)[..., None]
    # clear space takes the colour of its position, so every face of a box shows a gradient
    rgb = color * shade + (1 - shade) * (0.3 + 0.6 * np.stack([x, y, z], axis=3))
    return np.concatenate([np.rint(rgb * 255), np.full(rgb.shape[:3] + (1,), 255)], axis=3).astype(np.uint8)


def grass(size=128, blades=11, seed=7):
    """(size, size, 4) uint8, top row first: green blades (alpha 255) on white that is fully
    transparent (alpha 0), so the cut-out shows as a white box wherever alpha is ignored."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] + 0.5
    up = (size - y) / size  # 0 at the bottom row, 1 at the top
    inside = np.zeros((size, size), bool)
    shade = np.zeros((size, size))
    for k in range(blades):
        root = (k + rng.uniform(0.2, 0.8)) * size / blades
        tip_x, height = root + rng.uniform(-0.25, 0.25) * size, rng.uniform(0.5, 0.95)
        t = np.clip(up / height, 0, 1)
        centre = root + (tip_x - root) * t ** 2
        half = 0.045 * size * (1 - t)
        blade = (np.abs(x - centre) < half) & (up < height)
        inside |= blade
        shade = np.where(blade, rng.uniform(0.75, 1.0) * (0.55 + 0.45 * t), shade)
    rgb = np.where(inside[..., None], np.stack([0.25 * shade, 0.75 * shade, 0.2 * shade], -1), 1.0)
    alpha = np.where(inside, 255, 0)
    return np.concatenate([np.rint(rgb * 255), alpha[..., None]], axis=2).astype(np.uint8)


def write_rgb_cube(path):
    """A unit cube, one vertex per corner, its vertex colour the corner's position (RGB cube)."""
    import trimesh

    box = trimesh.creation.box()
    colors = np.concatenate([np.rint((box.vertices + 0.5) * 255), np.full((8, 1), 255)], axis=1).astype(np.uint8)
    box.visual = trimesh.visual.ColorVisuals(box, vertex_colors=colors)
    box.export(path)
    print(f"wrote {path}")


def write_tile(path, size=64):
    """A 2 x 2 quad facing +z in a GLB, its texture (a checker of two warm colours with a border)
    embedded, tinted by a baseColorFactor."""
    import trimesh
    from PIL import Image

    i = np.arange(size) * 4 // size
    board = (i[:, None] + i[None, :]) % 2
    image = np.where(board[..., None] == 0, np.array([240, 200, 120, 255]), np.array([180, 90, 60, 255]))
    image[:3], image[-3:], image[:, :3], image[:, -3:] = (60, 40, 30, 255), (60, 40, 30, 255), (60, 40, 30, 255), (60, 40, 30, 255)
    quad = trimesh.Trimesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    material = trimesh.visual.material.PBRMaterial(baseColorFactor=[255, 235, 215, 255],
                                                   baseColorTexture=Image.fromarray(image.astype(np.uint8), "RGBA"))
    quad.visual = trimesh.visual.TextureVisuals(uv=[[0, 0], [1, 0], [1, 1], [0, 1]], material=material)
    quad.export(path)
    print(f"wrote {path}")


if __name__ == "__main__":
    write_obj("scenes/assets/trefoil.obj", *trefoil())
    print("wrote scenes/assets/trefoil.obj")
    color, height, shine = bricks()
    write_png("scenes/assets/bricks.png", color)
    write_png("scenes/assets/bricks_height.png", height)
    write_png("scenes/assets/bricks_specular.png", shine)
    np.save("scenes/assets/cloud.npy", cloud())
    print("wrote scenes/assets/cloud.npy")
    write_png("scenes/assets/grass.png", grass())
    write_rgb_cube("scenes/assets/rgb_cube.ply")
    write_tile("scenes/assets/tile.glb")
