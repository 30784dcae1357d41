"""The seed's BSP tree: polygons sorted by planes, once, then drawn back to front from any eye.

Each node holds a splitting plane (the plane of its first polygon) and the polygons in it; the
others go to the front subtree (the side the plane's normal points to: the seed's convention,
"right sibling in N_p direction") or the back one, and a polygon that straddles the plane is
split in two. The tree depends only on the geometry; the traversal order depends on the eye.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

EPSILON = 1e-9


@dataclass
class Polygon:
    """A convex planar polygon: (n, 3) float64 vertices, counter-clockwise seen from its front;
    ``source``, the index of the input polygon it was cut from; and ``attributes``, (n, k) values
    at the vertices that follow the cuts (interpolated along the cut edges)."""

    vertices: np.ndarray
    source: int
    attributes: np.ndarray | None = None

    @property
    def plane(self):
        """(normal (3,), offset): points p of the plane satisfy normal . p = offset."""
        v = self.vertices
        normal = np.cross(v[1] - v[0], v[2] - v[0])
        normal /= np.linalg.norm(normal)
        return normal, float(normal @ v[0])


@dataclass
class Node:
    normal: np.ndarray
    offset: float
    polygons: list = field(default_factory=list)
    front: "Node | None" = None
    back: "Node | None" = None


def split(polygon: Polygon, normal: np.ndarray, offset: float, d: np.ndarray | None = None):
    """(front part or None, back part or None) of a polygon cut by a plane; ``d``, the vertices'
    signed distances to it when the caller has them."""
    if d is None:
        d = polygon.vertices @ normal - offset
    if (d >= -EPSILON).all():
        return polygon, None
    if (d <= EPSILON).all():
        return None, polygon
    front, back = [], []
    # positions and attributes travel together, so the cut points get both
    v = polygon.vertices if polygon.attributes is None else np.concatenate([polygon.vertices, polygon.attributes], axis=1)
    n = len(v)
    for k in range(n):
        a, b = v[k], v[(k + 1) % n]
        da, db = d[k], d[(k + 1) % n]
        if da >= -EPSILON:
            front.append(a)
        if da <= EPSILON:
            back.append(a)
        if (da > EPSILON and db < -EPSILON) or (da < -EPSILON and db > EPSILON):
            p = a + (da / (da - db)) * (b - a)
            front.append(p)
            back.append(p)

    def make(points):
        if len(points) < 3:
            return None
        p = np.array(points)
        return Polygon(p[:, :3], polygon.source, None if polygon.attributes is None else p[:, 3:])

    return make(front), make(back)


def build(polygons: list) -> Node | None:
    """The BSP tree of ``polygons`` (a list of Polygon); iterative, so deep trees are fine."""
    if not polygons:
        return None
    root = None
    stack = [(polygons, None, None)]
    while stack:
        items, parent, side = stack.pop()
        if not items:
            continue
        normal, offset = items[0].plane
        node = Node(normal, offset, [items[0]])
        front, back = [], []
        rest = items[1:]
        if rest:
            # every vertex's signed distance at once, then each polygon's least and greatest: a
            # polygon is cut only when it has vertices on both sides
            counts = np.fromiter((len(p.vertices) for p in rest), dtype=np.intp, count=len(rest))
            starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
            d = np.concatenate([p.vertices for p in rest]) @ normal - offset
            lowest = (np.minimum.reduceat(d, starts) >= -EPSILON).tolist()
            highest = (np.maximum.reduceat(d, starts) <= EPSILON).tolist()
            for k, (p, low, high) in enumerate(zip(rest, lowest, highest)):
                if low and high:
                    node.polygons.append(p)  # coplanar: kept at the node
                elif low:
                    front.append(p)
                elif high:
                    back.append(p)
                else:
                    f, b = split(p, normal, offset, d[starts[k]:starts[k] + counts[k]])
                    if f is not None:
                        front.append(f)
                    if b is not None:
                        back.append(b)
        if parent is None:
            root = node
        else:
            setattr(parent, side, node)
        stack.append((front, node, "front"))
        stack.append((back, node, "back"))
    return root


def back_to_front(root: Node | None, eye) -> list:
    """The polygons in the order a painter draws them for ``eye``: farther sides first.

    At each node, the subtree on the far side of its plane, then the node's own polygons, then
    the near subtree.
    """
    eye = np.asarray(eye, dtype=np.float64)
    order = []
    stack = [("visit", root)]
    while stack:
        action, item = stack.pop()
        if item is None:
            continue
        if action == "emit":
            order.extend(item)
            continue
        in_front = float(item.normal @ eye) - item.offset > 0
        near, far = (item.front, item.back) if in_front else (item.back, item.front)
        # a stack: push in reverse of the drawing order
        stack.append(("visit", near))
        stack.append(("emit", item.polygons))
        stack.append(("visit", far))
    return order


def count(root: Node | None) -> int:
    """How many polygons the tree holds (splitting makes more than went in)."""
    total, stack = 0, [root]
    while stack:
        node = stack.pop()
        if node is not None:
            total += len(node.polygons)
            stack += [node.front, node.back]
    return total
