"""A closed seat-plus-operator surface: a chair profile extruded laterally.

The solid is a prism: a polygon in the vertical-longitudinal (y, z) plane
(pedestal, cushion and backrest in one outline) extruded along x.  Its
surface is a closed, outward-oriented triangle mesh written as ASCII STL, the
input of a ``[[surface_masses]]`` entry (rigid body with trimesh's mass
properties).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def chair_profile(z_centre: float, floor_y: float) -> np.ndarray:
    """The (y, z) outline of a seat on a 0.4 m pedestal, operator envelope included [m].

    Pedestal 0.40 m long and 0.30 m high, cushion 0.53 m long to 0.45 m above the
    floor, backrest 0.13 m thick to 1.05 m above the floor; counter-clockwise in (y, z).
    """
    zc, f = z_centre, floor_y
    zy = [(zc - 0.20, f), (zc + 0.20, f), (zc + 0.20, f + 0.30), (zc + 0.25, f + 0.30),
          (zc + 0.25, f + 0.45), (zc - 0.15, f + 0.45), (zc - 0.15, f + 1.05),
          (zc - 0.28, f + 1.05), (zc - 0.28, f + 0.30), (zc - 0.20, f + 0.30)]
    yz = np.array([(y, z) for z, y in zy])
    return yz if _signed_area(yz) > 0 else yz[::-1]


def _signed_area(poly: np.ndarray) -> float:
    """Shoelace area of a polygon ``(n, 2)``; positive when counter-clockwise."""
    u, v = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(u * np.roll(v, -1) - np.roll(u, -1) * v))


def ear_clip(poly: np.ndarray) -> np.ndarray:
    """Triangles ``(n - 2, 3)`` (indices, counter-clockwise) of a simple CCW polygon."""
    left = list(range(len(poly)))
    tris = []
    while len(left) > 3:
        for k in range(len(left)):
            i, j, m = left[k - 1], left[k], left[(k + 1) % len(left)]
            if _is_ear(poly, i, j, m, left):
                tris.append((i, j, m))
                left.pop(k)
                break
        else:  # pragma: no cover - only for a self-intersecting outline
            raise ValueError("polygon is not simple")
    tris.append(tuple(left))
    return np.array(tris)


def _is_ear(poly: np.ndarray, i: int, j: int, m: int, left: Sequence[int]) -> bool:
    """Convex corner ``j`` whose triangle holds no other remaining vertex."""
    a, b, c = poly[i], poly[j], poly[m]
    if _cross(b - a, c - b) <= 0.0:
        return False
    for n in left:
        if n in (i, j, m):
            continue
        p = poly[n]
        if _cross(b - a, p - a) >= 0 and _cross(c - b, p - b) >= 0 and _cross(a - c, p - c) >= 0:
            return False
    return True


def _cross(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def prism_surface(profile_yz: np.ndarray, x0: float, x1: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed outward triangle surface of ``profile_yz`` (CCW) extruded from x0 to x1.

    Returns
    -------
    vertices : (2 n, 3) float [m]
        The outline at ``x0``, then at ``x1``.
    faces : (n_f, 3) int
    """
    n = len(profile_yz)
    vertices = np.concatenate([np.column_stack([np.full(n, x), profile_yz]) for x in (x0, x1)])
    cap = ear_clip(profile_yz)  # CCW in (y, z): normal +x
    i = np.arange(n)
    j = (i + 1) % n
    sides = np.concatenate([np.column_stack([i, j, j + n]), np.column_stack([i, j + n, i + n])])
    faces = np.concatenate([cap[:, ::-1], cap + n, sides])
    return vertices, faces


def stl_text(vertices: np.ndarray, faces: np.ndarray, name: str) -> str:
    """ASCII STL of a triangle surface (normals from the vertex order)."""
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    out = [f"solid {name}"]
    for t, nrm in zip(tri, normal):
        out.append("  facet normal " + " ".join(f"{v:.6e}" for v in nrm + 0.0))
        out.append("    outer loop")
        out += ["      vertex " + " ".join(f"{v:.9e}" for v in p) for p in t]
        out += ["    endloop", "  endfacet"]
    out.append(f"endsolid {name}")
    return "\n".join(out) + "\n"
