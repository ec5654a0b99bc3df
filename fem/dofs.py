"""The DOF map: six degrees of freedom per node, node-major global numbering.

Every FE node carries ``[ux, uy, uz, rx, ry, rz]`` (translations [m], small
rotations [rad] about the global axes); global DOF number ``6 * node + k``.
"""

from __future__ import annotations

import numpy as np

NDOF_PER_NODE = 6
DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


def element_dofs(conn: np.ndarray) -> np.ndarray:
    """Global DOF numbers of every element, node-major.

    Parameters
    ----------
    conn : (n_el, k) int
        Node indices (0-based, into the node array) of each element.

    Returns
    -------
    dofs : (n_el, 6 k) int64
        ``dofs[e, 6 a + j] = 6 conn[e, a] + j``.
    """
    conn = np.asarray(conn, dtype=np.int64)
    if conn.ndim != 2:
        raise ValueError(f"conn must be (n_el, k), got shape {conn.shape}")
    local = np.arange(NDOF_PER_NODE, dtype=np.int64)
    dofs = NDOF_PER_NODE * conn[:, :, None] + local
    return dofs.reshape(conn.shape[0], -1)


def node_dofs(nodes: np.ndarray) -> np.ndarray:
    """Global DOF numbers of nodes: ``(m,) -> (m, 6)``."""
    nodes = np.asarray(nodes, dtype=np.int64)
    return NDOF_PER_NODE * nodes[:, None] + np.arange(NDOF_PER_NODE, dtype=np.int64)


def dof_mask(n_nodes: int, nodes: np.ndarray, components: np.ndarray | list[int]) -> np.ndarray:
    """Boolean mask ``(6 n_nodes,)`` selecting the given components of the given nodes.

    Parameters
    ----------
    n_nodes : int
    nodes : (m,) int
        Node indices.
    components : sequence of int
        Components in ``0..5`` (see :data:`DOF_NAMES`).
    """
    mask = np.zeros(NDOF_PER_NODE * n_nodes, dtype=bool)
    comps = np.asarray(components, dtype=np.int64)
    nodes = np.asarray(nodes, dtype=np.int64)
    mask[(NDOF_PER_NODE * nodes[:, None] + comps[None, :]).ravel()] = True
    return mask
