"""Local frames of flat shell elements and the local-to-global transformation.

Each element is formulated in a local Cartesian frame ``(e1, e2, e3)`` whose
``e3`` is the normal of the element's mean plane.  The local DOF of a node are
``[u, v, w, theta_x, theta_y, theta_z]`` along/about ``e1, e2, e3``; the global
DOF are ``[ux, uy, uz, rx, ry, rz]``.  A warped quadrilateral is formulated on
its nodes projected onto the mean plane; the projected points are tied to the
real nodes by rigid links (the warping correction), which keeps rigid-body
motions exact.
"""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0.0, norm, 1.0)


def quad_frame(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean-plane frame of quadrilaterals.

    Parameters
    ----------
    xyz : (n, 4, 3) float [m]
        Corner coordinates, nodes in cyclic order.

    Returns
    -------
    rot : (n, 3, 3) float
        Rows ``e1, e2, e3``: ``e3`` along the cross product of the diagonals,
        ``e1`` from the midpoint of edge 4-1 to the midpoint of edge 2-3.
    local : (n, 4, 2) float [m]
        In-plane coordinates of the nodes projected onto the mean plane, about
        the element centre; counter-clockwise about ``e3``.
    height : (n, 4) float [m]
        Distance of each node above the mean plane (``+h, -h, +h, -h``).
    """
    centre = xyz.mean(axis=1)
    d1 = xyz[:, 2] - xyz[:, 0]
    d2 = xyz[:, 3] - xyz[:, 1]
    e3 = _unit(np.cross(d1, d2))
    e1 = _unit(d1 - d2)
    e2 = np.cross(e3, e1)
    rot = np.stack([e1, e2, e3], axis=1)
    rel = np.einsum("cij,caj->cai", rot, xyz - centre[:, None, :])
    return rot, rel[:, :, :2], rel[:, :, 2]


def tri_frame(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plane frame of triangles.

    Parameters
    ----------
    xyz : (n, 3, 3) float [m]

    Returns
    -------
    rot : (n, 3, 3) float
        Rows ``e1`` (along edge 1-2), ``e2``, ``e3`` (the normal, right-handed
        with the node order).
    local : (n, 3, 2) float [m]
        In-plane coordinates about the centroid, counter-clockwise.
    """
    centre = xyz.mean(axis=1)
    e1 = _unit(xyz[:, 1] - xyz[:, 0])
    e3 = _unit(np.cross(xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0]))
    e2 = np.cross(e3, e1)
    rot = np.stack([e1, e2, e3], axis=1)
    rel = np.einsum("cij,caj->cai", rot, xyz - centre[:, None, :])
    return rot, rel[:, :, :2]


def warp_correction(mat: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Apply the rigid-link warping correction ``W^T A W`` in local axes.

    The flat element sees the displacement of the projected point
    ``p = x - h e3``: ``u_p = u - h theta_y``, ``v_p = v + h theta_x``, which
    defines ``W = I + E`` with ``E[6a, 6a+4] = -h_a`` and
    ``E[6a+1, 6a+3] = +h_a``.

    Parameters
    ----------
    mat : (n, 6k, 6k) float
        Local matrices of the flat (projected) element.
    height : (n, k) float [m]
        Node heights above the mean plane.

    Returns
    -------
    (n, 6k, 6k) float
        A new array; ``mat`` is left unchanged.
    """
    base = 6 * np.arange(height.shape[1])
    out = mat.copy()
    h = height[:, None, :]
    out[:, :, base + 4] -= h * mat[:, :, base]
    out[:, :, base + 3] += h * mat[:, :, base + 1]
    right = out.copy()
    h = height[:, :, None]
    out[:, base + 4, :] -= h * right[:, base, :]
    out[:, base + 3, :] += h * right[:, base + 1, :]
    return out


def to_global(mat: np.ndarray, rot: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotate local element matrices to global axes: ``T^T A T``.

    Parameters
    ----------
    mat : (n, 6k, 6k) float
        Local matrices, node-major ``[u, v, w, theta_x, theta_y, theta_z]``.
    rot : (n, 3, 3) float
        Rows ``e1, e2, e3`` in global coordinates (local = ``rot @ global``).
    out : (n, 6k, 6k) float, optional
        C-contiguous array to write the result into (it must not overlap ``mat``).

    Returns
    -------
    (n, 6k, 6k) float
        ``out`` when given.
    """
    n, size, _ = mat.shape
    groups = size // 3
    if out is None:
        out = np.empty((n, size, size))
    # Batched 3 x 3 products on each block row, then on each block column.
    left = np.matmul(rot.transpose(0, 2, 1)[:, None], mat.reshape(n, groups, 3, size))
    np.matmul(left.reshape(n, size, groups, 3), rot[:, None],
              out=out.reshape(n, size, groups, 3))
    return out


def scatter_local(membrane: np.ndarray, plate: np.ndarray, nodes: int) -> np.ndarray:
    """Combine membrane ``(u, v, theta_z)`` and plate ``(w, theta_x, theta_y)`` matrices.

    Parameters
    ----------
    membrane, plate : (n, 3k, 3k) float
        Node-major blocks in the orders ``(u, v, theta_z)`` and
        ``(w, theta_x, theta_y)``.
    nodes : int
        ``k``, the number of element nodes.

    Returns
    -------
    (n, 6k, 6k) float
        Local matrix in the node-major order ``[u, v, w, theta_x, theta_y, theta_z]``.
    """
    n, k = membrane.shape[0], nodes
    out = np.zeros((n, 6 * k, 6 * k))
    view = out.reshape(n, k, 6, k, 6)
    mem = membrane.reshape(n, k, 3, k, 3)
    # membrane (u, v, theta_z) -> local slots (0, 1, 5); plate (w, tx, ty) -> (2, 3, 4)
    view[:, :, 0:2, :, 0:2] = mem[:, :, 0:2, :, 0:2]
    view[:, :, 0:2, :, 5] = mem[:, :, 0:2, :, 2]
    view[:, :, 5, :, 0:2] = mem[:, :, 2, :, 0:2]
    view[:, :, 5, :, 5] = mem[:, :, 2, :, 2]
    view[:, :, 2:5, :, 2:5] = plate.reshape(n, k, 3, k, 3)
    return out


# Block layout.  The kernels build local element matrices as ``(n, k, k, 2, 2, 3, 3)``
# arrays: node pair ``(a, b)``, then translation/rotation group ``(s, s')`` (0: ``u, v, w``,
# 1: ``theta_x, theta_y, theta_z``), then the 3 x 3 block ``(i, j)``.  Every 3 x 3 block
# rotates with the same ``R``, so the rotation of all of them is one batched product with
# ``R (x) R`` per element instead of two products per group of three rows or columns.


def local_blocks(membrane: np.ndarray, plate: np.ndarray, nodes: int) -> np.ndarray:
    """:func:`scatter_local` in block layout: ``(n, k, k, 2, 2, 3, 3)``.

    Local slots: membrane ``(u, v, theta_z)`` -> ``(0, 0), (0, 1), (1, 2)``, plate
    ``(w, theta_x, theta_y)`` -> ``(0, 2), (1, 0), (1, 1)`` as ``(group, component)``.
    """
    n, k = membrane.shape[0], nodes
    out = np.zeros((n, k, k, 2, 2, 3, 3))
    mem = membrane.reshape(n, k, 3, k, 3).transpose(0, 1, 3, 2, 4)  # (n, a, b, 3, 3)
    plt = plate.reshape(n, k, 3, k, 3).transpose(0, 1, 3, 2, 4)
    out[:, :, :, 0, 0, 0:2, 0:2] = mem[..., 0:2, 0:2]  # uv-uv
    out[:, :, :, 0, 1, 0:2, 2] = mem[..., 0:2, 2]  # uv-theta_z
    out[:, :, :, 1, 0, 2, 0:2] = mem[..., 2, 0:2]  # theta_z-uv
    out[:, :, :, 1, 1, 2, 2] = mem[..., 2, 2]  # theta_z-theta_z
    out[:, :, :, 0, 0, 2, 2] = plt[..., 0, 0]  # w-w
    out[:, :, :, 0, 1, 2, 0:2] = plt[..., 0, 1:3]  # w-theta_xy
    out[:, :, :, 1, 0, 0:2, 2] = plt[..., 1:3, 0]  # theta_xy-w
    out[:, :, :, 1, 1, 0:2, 0:2] = plt[..., 1:3, 1:3]  # theta_xy-theta_xy
    return out


def node_blocks(mat: np.ndarray) -> np.ndarray:
    """Node-major ``(n, 6k, 6k)`` matrices as a block-layout copy ``(n, k, k, 2, 2, 3, 3)``."""
    n, size, _ = mat.shape
    k = size // 6
    view = mat.reshape(n, k, 2, 3, k, 2, 3).transpose(0, 1, 4, 2, 5, 3, 6)
    return np.ascontiguousarray(view)


def warp_blocks(blocks: np.ndarray, height: np.ndarray) -> np.ndarray:
    """:func:`warp_correction` ``W^T A W`` on block-layout matrices, in place.

    ``W``: ``u_p = u - h theta_y``, ``v_p = v + h theta_x`` at each node.  The right
    factor changes the rotation columns from the translation columns, the left one the
    rotation rows from the translation rows, so both steps can run in place.

    Parameters
    ----------
    blocks : (n, k, k, 2, 2, 3, 3) float
    height : (n, k) float [m]

    Returns
    -------
    ``blocks``
    """
    h = height[:, None, :, None, None]  # node b of the columns
    blocks[:, :, :, :, 1, :, 1] -= h * blocks[:, :, :, :, 0, :, 0]  # theta_y col -= h u col
    blocks[:, :, :, :, 1, :, 0] += h * blocks[:, :, :, :, 0, :, 1]  # theta_x col += h v col
    h = height[:, :, None, None, None]  # node a of the rows
    blocks[:, :, :, 1, :, 1, :] -= h * blocks[:, :, :, 0, :, 0, :]
    blocks[:, :, :, 1, :, 0, :] += h * blocks[:, :, :, 0, :, 1, :]
    return blocks


def blocks_to_global(blocks: np.ndarray, rot: np.ndarray, out: np.ndarray | None = None
                     ) -> np.ndarray:
    """Rotate block-layout local matrices to global axes, node-major: ``T^T A T``.

    Every 3 x 3 block ``X`` becomes ``R^T X R``, i.e. ``vec(X) (R (x) R)`` with
    ``(R (x) R)[(k, l), (i, j)] = R[k, i] R[l, j]``: one ``(4 k^2, 9) @ (9, 9)`` product per
    element, then one strided copy into node-major order.

    Parameters
    ----------
    blocks : (n, k, k, 2, 2, 3, 3) float
    rot : (n, 3, 3) float
        Rows ``e1, e2, e3`` (local = ``rot @ global``).
    out : (n, 6k, 6k) float, optional
        C-contiguous array to write into.

    Returns
    -------
    (n, 6k, 6k) float
        ``out`` when given.
    """
    n, k = blocks.shape[0], blocks.shape[1]
    if out is None:
        out = np.empty((n, 6 * k, 6 * k))
    kron = (rot[:, :, None, :, None] * rot[:, None, :, None, :]).reshape(n, 9, 9)
    glob = np.matmul(blocks.reshape(n, 4 * k * k, 9), kron)
    # (n, a, b, s, s', i, j) -> (n, a, s, i, b, s', j)
    np.copyto(out.reshape(n, k, 2, 3, k, 2, 3),
              glob.reshape(n, k, k, 2, 2, 3, 3).transpose(0, 1, 3, 5, 2, 4, 6))
    return out
