"""Geometry checks and areas of flat shell elements."""

from __future__ import annotations

import numpy as np

from cabdyn.errors import ModelError

#: Default limit of the warp ratio ``max|h| / sqrt(A)`` of a quadrilateral.
MAX_WARP = 0.1
_REL_TOL = 1e-8


def shell_area(xyz: np.ndarray) -> np.ndarray:
    """Areas of triangles or (mean-plane) quadrilaterals.

    Parameters
    ----------
    xyz : (n, 3 | 4, 3) float [m]

    Returns
    -------
    (n,) float [m^2]
        ``|d1 x d2| / 2`` with the diagonals of a quadrilateral (the exact area
        of a plane quadrilateral, and of the projection onto the mean plane that
        the element models when warped); half the edge cross product for a
        triangle.
    """
    xyz = np.asarray(xyz, dtype=float)
    if xyz.shape[1] == 4:
        c = np.cross(xyz[:, 2] - xyz[:, 0], xyz[:, 3] - xyz[:, 1])
    else:
        c = np.cross(xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0])
    return 0.5 * np.linalg.norm(c, axis=-1)


def warp_ratio(xyz: np.ndarray) -> np.ndarray:
    """Warp of quadrilaterals: ``max |h_i| / sqrt(A)``, ``(n,)``; 0 for a plane element.

    ``h_i`` is the distance of node ``i`` from the mean plane (through the
    centre, normal to both diagonals).
    """
    d1 = xyz[:, 2] - xyz[:, 0]
    d2 = xyz[:, 3] - xyz[:, 1]
    c = np.cross(d1, d2)
    norm = np.linalg.norm(c, axis=-1)
    e3 = c / np.where(norm > 0, norm, 1.0)[:, None]
    h = np.einsum("cai,ci->ca", xyz - xyz.mean(axis=1, keepdims=True), e3)
    return np.abs(h).max(axis=1) / np.sqrt(np.maximum(0.5 * norm, 1e-300))


def _fail(bad: np.ndarray, ids: np.ndarray, what: str, values: np.ndarray | None = None) -> None:
    where = np.flatnonzero(bad)
    if where.size == 0:
        return
    first = where[0]
    detail = f" ({values[first]:.3g})" if values is not None else ""
    more = f"; {where.size - 1} more element(s) alike" if where.size > 1 else ""
    raise ModelError(f"shell element {ids[first]}: {what}{detail}{more}")


def check_shell_geometry(
    xyz: np.ndarray, element_ids: np.ndarray, *, max_warp: float = MAX_WARP
) -> None:
    """Reject degenerate and too warped shell elements.

    Parameters
    ----------
    xyz : (n, 3 | 4, 3) float [m]
        Node coordinates per element, in connectivity order.
    element_ids : (n,) int
        Element ids used in the messages.
    max_warp : float
        Largest accepted warp ratio ``max|h| / sqrt(A)`` of a quadrilateral.

    Raises
    ------
    ModelError
        Naming the first offending element: non-finite coordinates, repeated
        nodes, zero area or collinear nodes, a non-convex or self-intersecting
        quadrilateral, or a warp above ``max_warp``.
    """
    xyz = np.asarray(xyz, dtype=float)
    ids = np.asarray(element_ids)
    if xyz.ndim != 3 or xyz.shape[1] not in (3, 4) or xyz.shape[2] != 3:
        raise ModelError(f"shell coordinates must be (n, 3 or 4, 3), found shape {xyz.shape}")
    if ids.shape != (xyz.shape[0],):
        raise ModelError(f"element_ids must be ({xyz.shape[0]},), found shape {ids.shape}")
    _fail(~np.isfinite(xyz).all(axis=(1, 2)), ids, "non-finite node coordinates")
    k = xyz.shape[1]
    pair = xyz[:, :, None, :] - xyz[:, None, :, :]
    dist = np.where(np.eye(k, dtype=bool), np.inf, np.linalg.norm(pair, axis=-1))
    size = np.linalg.norm(xyz - np.roll(xyz, -1, axis=1), axis=-1).max(axis=1)
    _fail(dist.min(axis=(1, 2)) <= _REL_TOL * size, ids, "repeated nodes (coincident corners)")
    area = shell_area(xyz)
    what = "zero area (collinear nodes" + (" or a bow-tie)" if k == 4 else ")")
    _fail(area <= _REL_TOL * size**2, ids, what, area)
    if k == 4:
        _check_convex(xyz, ids, size)
        warp = warp_ratio(xyz)
        _fail(warp > max_warp, ids, f"warped quadrilateral, warp ratio above {max_warp}", warp)


def _check_convex(xyz: np.ndarray, ids: np.ndarray, size: np.ndarray) -> None:
    d1 = xyz[:, 2] - xyz[:, 0]
    d2 = xyz[:, 3] - xyz[:, 1]
    normal = np.cross(d1, d2)
    before = xyz - np.roll(xyz, 1, axis=1)
    after = np.roll(xyz, -1, axis=1) - xyz
    corner = np.einsum("cai,ci->ca", np.cross(before, after), normal)
    corner /= np.linalg.norm(normal, axis=-1)[:, None]
    worst = corner.min(axis=1)
    _fail(worst <= _REL_TOL * size**2, ids,
          "non-convex, self-intersecting or degenerate quadrilateral (corner cross product)",
          worst)
