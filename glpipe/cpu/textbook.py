"""The seed's algorithms in their textbook forms: small, loop by loop, to read and to test against.

The fast path (raster.rasterize, fragment_ops.VisibilityBuffer) does the same work on whole
arrays; the tests show the two give the same pixels. These run in Python loops, so they are for
small images.
"""
from __future__ import annotations

import numpy as np

from .raster import ONE, Triangles, edge_coefficients


def inside(tris: Triangles, t: int, i: int, j: int) -> bool:
    """Is the centre of pixel (i, j) inside triangle t? Three edge functions and the tie rule."""
    A, B, C = _coefficients(tris)
    return all(A[t, k] * i + B[t, k] * j + C[t, k] >= 0 for k in range(3))


def _coefficients(tris: Triangles):
    cached = getattr(tris, "_textbook_coefficients", None)
    if cached is None:
        cached = edge_coefficients(tris)
        tris._textbook_coefficients = cached
    return cached


def zbuffer(tris: Triangles, depth_of, size):
    """The seed's z-buffer loop::

        For every pixel (x,y) do PutZ(x,y,MaxZ);
        For each polygon P in Scene do
           For each pixel (x,y) in Q do
              z1 := Depth(Q,x,y);
              if (z1 < GetZ(x,y)) then PutZ(x,y,z1); PutColor(x,y,Col(P));

    ``depth_of(t, i, j)`` gives the (integer) depth of triangle t at pixel (i, j). Returns the
    depth buffer and, standing in for the colour, the index of the polygon each pixel shows
    (-1 for none); both (H, W), rows in GL order.
    """
    width, height = size
    max_z = np.iinfo(np.int64).max
    z_buffer = np.full((height, width), max_z, dtype=np.int64)
    shown = np.full((height, width), -1, dtype=np.int64)
    for t in range(len(tris)):
        for j, i_left, i_right in spans(tris, t, size):
            for i in range(i_left, i_right + 1):
                z1 = depth_of(t, i, j)
                if z1 < z_buffer[j, i]:
                    z_buffer[j, i] = z1
                    shown[j, i] = t
    return z_buffer, shown


def spans(tris: Triangles, t: int, size):
    """Edge walking: yield (row j, leftmost i, rightmost i) of the pixel centres inside triangle t.

    The seed's loop ``for y = yB..yT: for x = xL..xR: setPixel; xL += DxL; xR += DxR``, in exact
    integers. Each edge bounds the span on one side; its bound moves by a fixed amount per row
    (DxL, DxR), kept here as a numerator that grows by B each row, so no rounding ever builds up.
    """
    width, height = size
    A, B, C = _coefficients(tris)
    y_bottom = max(-(-int(tris.Y[t].min()) // ONE), 0)
    y_top = min(int(tris.Y[t].max()) // ONE, height - 1)
    # E_k(i, j) = A i + B j + C >= 0  <=>  A i >= -(B j + C): a left bound if A > 0, a right one if A < 0
    numerators = [-(int(B[t, k]) * y_bottom + int(C[t, k])) for k in range(3)]
    for j in range(y_bottom, y_top + 1):
        x_left, x_right = 0, width - 1
        for k in range(3):
            a, n = int(A[t, k]), numerators[k]
            if a > 0:
                x_left = max(x_left, -(-n // a))        # ceil(n / a)
            elif a < 0:
                x_right = min(x_right, n // a)           # floor(n / a); the inequality flips for a < 0
            elif n > 0:                                # a horizontal edge this row is outside of
                x_left, x_right = 1, 0
            numerators[k] -= int(B[t, k])              # next row: x_L += DxL, x_R += DxR
        if x_left <= x_right:
            yield j, x_left, x_right


def scanline_barycentrics(P1, P2, P3, P) -> np.ndarray:
    """The seed's barycentrics from scanline edge points, for one point P inside triangle P1 P2 P3.

    On P's scanline, P_L lies on edge P2 P3 and P_R on edge P2 P1 (P2 is the vertex the two edges
    share, P1 and P3 are on opposite sides of the scanline)::

        P_L = d2/(d1+d2) P2 + d1/(d1+d2) P3,   P_R = b2/(b1+b2) P2 + b1/(b1+b2) P1
        P   = c2/(c1+c2) P_L + c1/(c1+c2) P_R

    Returns (a1, a2, a3) with P = a1 P1 + a2 P2 + a3 P3. Any vertex order is accepted: the
    vertex alone on its side of the scanline is taken as P2.
    """
    P1, P2, P3, P = (np.asarray(v, dtype=np.float64) for v in (P1, P2, P3, P))
    vertices = [P1, P2, P3]
    above = [v[1] > P[1] for v in vertices]
    lone = next((k for k in range(3) if above.count(above[k]) == 1), 1)
    order = [(lone + 2) % 3, lone, (lone + 1) % 3]
    if order != [0, 1, 2]:
        weights = scanline_barycentrics(*(vertices[k] for k in order), P)
        out = np.empty(3)
        out[order] = weights
        return out
    y = P[1]
    # distances along each edge, as fractions of its height: d1 = |P2 P_L|, d2 = |P_L P3| (in y)
    d1, d2 = abs(y - P2[1]), abs(P3[1] - y)
    b1, b2 = abs(y - P2[1]), abs(P1[1] - y)
    PL = (d2 * P2 + d1 * P3) / (d1 + d2)
    PR = (b2 * P2 + b1 * P1) / (b1 + b2)
    c1, c2 = abs(P[0] - PL[0]), abs(PR[0] - P[0])
    if c1 + c2 == 0:
        wl = wr = 0.5
    else:
        wl, wr = c2 / (c1 + c2), c1 / (c1 + c2)
    a1 = wr * b1 / (b1 + b2)
    a2 = wl * d2 / (d1 + d2) + wr * b2 / (b1 + b2)
    a3 = wl * d1 / (d1 + d2)
    return np.array([a1, a2, a3])


def back_facing_object_space(positions: np.ndarray, faces: np.ndarray, eye) -> np.ndarray:
    """The seed's object-space test: a face is a back face when its normal points away from the eye.

    positions : (n, 3) world-space vertices; faces : (m, 3) counter-clockwise from outside.
    Returns (m,) bool: ``N . (eye - P) <= 0`` with N the face normal and P a vertex of the face.
    """
    p = np.asarray(positions, dtype=np.float64)[faces]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return np.einsum("ij,ij->i", normal, np.asarray(eye, dtype=np.float64) - p[:, 0]) <= 0
