"""Flat shell elements: 4-node quadrilateral and 3-node triangle, 6 DOF per node.

Every function is batched over elements and returns matrices in global axes,
node-major DOF order ``[ux, uy, uz, rx, ry, rz]`` per node.

* Quadrilateral: drilling membrane (Allman-type edge modes of Ibrahimbegovic,
  Taylor & Wilson, 3 x 3 rule; Hughes-Brezzi penalty ``gamma = drilling * G`` at
  the centre, default ``drilling = 1``) + MITC4 plate (Reissner-Mindlin,
  assumed transverse shear tied at the edge midpoints).  Formulated on the
  mean plane; a warped element is tied to its nodes by rigid links.
* Triangle: Allman drilling membrane (penalty at the centroid, default
  ``drilling = 1e-3``, see :data:`TRI_DRILLING`) + MITC3 plate
  (Reissner-Mindlin, assumed transverse shear tied at the edge midpoints,
  shear rigidity stabilised by ``t^2 / (t^2 + alpha h^2)``, see
  :data:`TRI_SHEAR_STABILISATION`).
* Shear moduli: the transverse shear of both plates uses ``shear_modulus``
  (a material's ``G``; default ``E / (2 (1 + nu))``).  The membrane, the
  bending rigidities and the drilling penalty use the isotropic plane-stress
  law of ``E`` and ``nu`` (in-plane shear modulus ``E / (2 (1 + nu))``): an
  in-plane shear modulus other than that would make the in-plane law
  anisotropic and the element depend on its local frame.
* Mass: consistent (linear/bilinear interpolation of translations and
  rotations) or row-sum lumped; translational density ``rho t``, rotary
  inertia ``rho t^3 / 12`` per unit area about every axis (about the normal it
  is a small regularising inertia: the physical inertia about the normal comes
  from the translations).

References
----------
Dvorkin & Bathe (1984), Eng. Comput. 1, 77-88; Bathe & Dvorkin (1985), IJNME
21, 367-383; Lee & Bathe (2004), C&S 82, 945-962; Lyly, Stenberg & Vihinen
(1993), CMAME 110, 343-357; Allman (1984), C&S 19, 1-8; Hughes & Brezzi (1989), CMAME 72,
105-121; Ibrahimbegovic, Taylor & Wilson (1990), IJNME 30, 445-457.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cabdyn.fem.elements.shell_frame import (
    blocks_to_global,
    local_blocks,
    quad_frame,
    tri_frame,
    warp_blocks,
)
from cabdyn.fem.elements.shell_geometry import check_shell_geometry, shell_area, warp_ratio
from cabdyn.fem.elements.shell_quad import mitc4_plate, quad_membrane, quad_shape_integrals
from cabdyn.fem.elements.shell_tri import allman_membrane, mitc3_plate, tri_shape_integrals

__all__ = [
    "check_shell_geometry",
    "quad_mass",
    "quad_stiffness",
    "shell_area",
    "tri_mass",
    "tri_stiffness",
    "warp_ratio",
]

#: Default Hughes-Brezzi penalty of the quadrilateral, ``gamma / G``.
QUAD_DRILLING = 1.0
#: Default penalty of the triangle.  A triangle mesh has about two elements per
#: node, so the centroid constraints outnumber the drilling rotations and a
#: penalty of order ``G`` stiffens the in-plane bending response (slender
#: cantilever, 6 x 1 cells: 0.15 of the beam deflection at ``G``, 0.22 at
#: ``1e-3 G``, 0.23 in the limit); ``1e-3 G`` keeps the equal-rotation mode
#: stiff (``1e-3 G t A``) without that over-constraint.
TRI_DRILLING = 0.1
#: Shear stabilisation ``alpha`` of the triangle's MITC3 plate: shear rigidity
#: ``k G t * t^2 / (t^2 + alpha h^2)``, ``h`` the longest edge (Lyly, Stenberg &
#: Vihinen 1993 and Bletzinger, Bischoff & Ramm 2000 use ``alpha`` of order
#: 0.1).  Plain MITC3 (``alpha = 0``) locks as ``t / h -> 0``; measured effects
#: in docs/theory-shells.md.
TRI_SHEAR_STABILISATION = 0.1

#: Elements per batch: bounds the temporaries (about 5 MB per array, so that a batch's
#: chain of small products stays in cache; measured in docs/performance.md).
CHUNK = 1024


def _per_element(value: float | np.ndarray, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n,))


def _chunked(fn: Callable[..., np.ndarray], xyz: np.ndarray, *props: np.ndarray) -> np.ndarray:
    """``fn(xyz, *props, out=...)`` batch by batch, each batch written into one result array."""
    n, k = xyz.shape[0], xyz.shape[1]
    out = np.empty((n, 6 * k, 6 * k))
    for s in range(0, n, CHUNK):
        sl = slice(s, s + CHUNK)
        fn(xyz[sl], *(p[sl] for p in props), out=out[sl])
    return out


def _shear_modulus(E: np.ndarray, nu: np.ndarray, G: float | np.ndarray | None) -> np.ndarray:
    return E / (2.0 * (1.0 + nu)) if G is None else _per_element(G, E.shape[0])


def _quad_k(xyz: np.ndarray, t: np.ndarray, E: np.ndarray, nu: np.ndarray, G: np.ndarray,
            drilling: float, out: np.ndarray) -> np.ndarray:
    rot, local, height = quad_frame(xyz)
    plate = mitc4_plate(local, t, E, nu, G)
    kl = local_blocks(quad_membrane(local, t, E, nu, drilling), plate, 4)
    if np.any(height):
        warp_blocks(kl, height)
    return blocks_to_global(kl, rot, out=out)


def _tri_k(xyz: np.ndarray, t: np.ndarray, E: np.ndarray, nu: np.ndarray, G: np.ndarray,
           drilling: float, alpha: float, out: np.ndarray) -> np.ndarray:
    rot, local = tri_frame(xyz)
    plate = mitc3_plate(local, t, E, nu, G, alpha)
    kl = local_blocks(allman_membrane(local, t, E, nu, drilling), plate, 3)
    return blocks_to_global(kl, rot, out=out)


def _density_blocks(t: np.ndarray, rho: np.ndarray, nsm: np.ndarray | float = 0.0
                    ) -> np.ndarray:
    """Per-node inertia per unit area ``(n, 6)``: ``rho t + nsm`` x 3, ``rho t^3 / 12`` x 3.

    ``nsm`` [kg/m^2] is non-structural mass on the mid-surface: translational only.
    """
    rt = rho * t + nsm
    rot = rho * t**3 / 12.0
    return np.stack([rt, rt, rt, rot, rot, rot], axis=1)


def _consistent(shape_int: np.ndarray, dens: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``S[a, b] diag(dens)`` in every nodal block, written into ``out`` ``(n, 6k, 6k)``.

    One broadcast product over all ``36 k^2`` entries (the zeros included), so every
    entry of ``out`` is written once.
    """
    n, k, _ = shape_int.shape
    diag = dens[:, :, None] * np.eye(6)  # (n, 6, 6) diagonal nodal blocks
    np.multiply(shape_int[:, :, None, :, None], diag[:, None, :, None, :],
                out=out.reshape(n, k, 6, k, 6))
    return out


def _consistent_blocks(shape_int: np.ndarray, dens: np.ndarray) -> np.ndarray:
    """:func:`_consistent` in the block layout of :func:`local_blocks`."""
    n, k, _ = shape_int.shape
    out = np.zeros((n, k, k, 2, 2, 3, 3))
    for g in range(2):
        for i in range(3):
            np.multiply(shape_int, dens[:, 3 * g + i, None, None], out=out[..., g, g, i, i])
    return out


def _lumped(shape_int: np.ndarray, dens: np.ndarray, out: np.ndarray) -> np.ndarray:
    n, k, _ = shape_int.shape
    diag = (shape_int.sum(axis=2)[:, :, None] * dens[:, None, :]).reshape(n, 6 * k)
    out[...] = 0.0
    idx = np.arange(6 * k)
    out[:, idx, idx] = diag
    return out


def _quad_m(xyz: np.ndarray, t: np.ndarray, rho: np.ndarray, lumped: bool,
            nsm: np.ndarray | float, out: np.ndarray) -> np.ndarray:
    rot, local, height = quad_frame(xyz)
    s = quad_shape_integrals(local)
    dens = _density_blocks(t, rho, nsm)
    if lumped:
        return _lumped(s, dens, out)
    # The nodal blocks are isotropic, hence frame-independent, until the rigid
    # links of a warped element are applied (in local axes).
    if not np.any(height):
        return _consistent(s, dens, out)
    m = warp_blocks(_consistent_blocks(s, dens), height)
    return blocks_to_global(m, rot, out=out)


def _tri_m(xyz: np.ndarray, t: np.ndarray, rho: np.ndarray, lumped: bool,
           nsm: np.ndarray | float, out: np.ndarray) -> np.ndarray:
    _, local = tri_frame(xyz)
    s = tri_shape_integrals(local)
    dens = _density_blocks(t, rho, nsm)
    return _lumped(s, dens, out) if lumped else _consistent(s, dens, out)


def quad_stiffness(
    xyz: np.ndarray,
    thickness: np.ndarray,
    E: np.ndarray,
    nu: np.ndarray,
    *,
    drilling: float = QUAD_DRILLING,
    shear_modulus: float | np.ndarray | None = None,
) -> np.ndarray:
    """Stiffness matrices of 4-node flat shells in global axes.

    Parameters
    ----------
    xyz : (n, 4, 3) float [m]
        Corner coordinates in cyclic order.
    thickness : (n,) float [m]
    E : (n,) float [Pa]
        Young's modulus.
    nu : (n,) float [-]
        Poisson's ratio.
    drilling : float
        Hughes-Brezzi penalty ``gamma / G`` (default 1), ``G = E / (2 (1 + nu))``.
    shear_modulus : (n,) float [Pa] or None
        Transverse shear modulus of the plate (default ``E / (2 (1 + nu))``).

    Returns
    -------
    (n, 24, 24) float
        [N/m], [N/rad], [N m/rad] blocks; node-major ``[ux, uy, uz, rx, ry, rz]``.
    """
    xyz = np.asarray(xyz, dtype=float)
    n = xyz.shape[0]
    t, e, v = (_per_element(p, n) for p in (thickness, E, nu))
    g = _shear_modulus(e, v, shear_modulus)
    return _chunked(lambda *a, out: _quad_k(*a, drilling, out), xyz, t, e, v, g)


def tri_stiffness(
    xyz: np.ndarray,
    thickness: np.ndarray,
    E: np.ndarray,
    nu: np.ndarray,
    *,
    drilling: float = TRI_DRILLING,
    shear_modulus: float | np.ndarray | None = None,
    shear_stabilisation: float = TRI_SHEAR_STABILISATION,
) -> np.ndarray:
    """Stiffness matrices ``(n, 18, 18)`` of 3-node flat shells (Allman + MITC3), global axes.

    Parameters are as for :func:`quad_stiffness` with ``xyz : (n, 3, 3)``
    and the penalty default :data:`TRI_DRILLING`; ``shear_stabilisation`` is
    the ``alpha`` of :data:`TRI_SHEAR_STABILISATION` (``0``: plain MITC3, which
    locks on thin plates).  Reissner-Mindlin: thick and thin plates alike.
    """
    xyz = np.asarray(xyz, dtype=float)
    n = xyz.shape[0]
    t, e, v = (_per_element(p, n) for p in (thickness, E, nu))
    g = _shear_modulus(e, v, shear_modulus)
    return _chunked(lambda *a, out: _tri_k(*a, drilling, shear_stabilisation, out), xyz, t, e,
                    v, g)


def quad_mass(
    xyz: np.ndarray, thickness: np.ndarray, rho: np.ndarray, lumped: bool = False,
    nonstructural: float | np.ndarray = 0.0,
) -> np.ndarray:
    """Mass matrices ``(n, 24, 24)`` [kg], [kg m^2] of 4-node flat shells, global axes.

    Parameters
    ----------
    xyz : (n, 4, 3) float [m]
    thickness : (n,) float [m]
    rho : (n,) float [kg/m^3]
    lumped : bool
        Row-sum lumping (diagonal; ``int N_a dA`` per node) instead of the
        consistent bilinear mass.
    nonstructural : float or (n,) float [kg/m^2]
        Non-structural mass per unit area on the mid-surface (translational only).
    """
    xyz = np.asarray(xyz, dtype=float)
    n = xyz.shape[0]
    props = (_per_element(p, n) for p in (thickness, rho, nonstructural))
    return _chunked(lambda x, t, r, a, out: _quad_m(x, t, r, lumped, a, out), xyz, *props)


def tri_mass(
    xyz: np.ndarray, thickness: np.ndarray, rho: np.ndarray, lumped: bool = False,
    nonstructural: float | np.ndarray = 0.0,
) -> np.ndarray:
    """Mass matrices ``(n, 18, 18)`` of 3-node flat shells (consistent linear or lumped ``A/3``).

    ``nonstructural`` [kg/m^2] as for :func:`quad_mass`.
    """
    xyz = np.asarray(xyz, dtype=float)
    n = xyz.shape[0]
    props = (_per_element(p, n) for p in (thickness, rho, nonstructural))
    return _chunked(lambda x, t, r, a, out: _tri_m(x, t, r, lumped, a, out), xyz, *props)
