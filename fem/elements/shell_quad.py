"""Local matrices of the 4-node flat shell: drilling membrane + MITC4 plate.

Reference square ``[-1, 1]^2``, nodes ``(-1,-1), (1,-1), (1,1), (-1,1)``; Gauss
rules from scikit-fem mapped from ``[0, 1]^2`` (3 x 3 for the membrane strain
energy, the centre for the drilling penalty, 2 x 2 for the plate and the
mass).  Plate kinematics of
Reissner-Mindlin: ``beta_x = theta_y``, ``beta_y = -theta_x``; curvatures from
the bilinear rotations; transverse shear from the MITC4 assumed covariant
strains tied at the edge midpoints (Dvorkin & Bathe 1984).

References
----------
Dvorkin, E. N., Bathe, K.-J. (1984). A continuum mechanics based four-node shell
element for general nonlinear analysis. Engineering Computations 1, 77-88.
Bathe, K.-J., Dvorkin, E. N. (1985). A four-node plate bending element based on
Mindlin/Reissner plate theory and a mixed interpolation. IJNME 21, 367-383.
"""

from __future__ import annotations

import functools

import numpy as np
from skfem.quadrature import get_quadrature
from skfem.refdom import RefQuad

from cabdyn.fem.elements.shell_membrane import (
    SHEAR_FACTOR,
    drilling_rows,
    edge_coefficients,
    edge_derivatives,
    membrane_rows,
    plane_stress,
    plate_bending,
    stacked_gram,
)

_XI = np.array([-1.0, 1.0, 1.0, -1.0])
_ETA = np.array([-1.0, -1.0, 1.0, 1.0])
_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])


@functools.cache
def _rule(order: int) -> tuple[np.ndarray, np.ndarray]:
    """scikit-fem's rule on ``[0, 1]^2`` mapped to ``[-1, 1]^2``, computed once per order
    (it solves for the Gauss-Legendre nodes each time it is asked)."""
    pts, w = get_quadrature(RefQuad, order)
    return 2.0 * pts.T - 1.0, 4.0 * w


def gauss_2x2() -> tuple[np.ndarray, np.ndarray]:
    """2 x 2 Gauss points ``(4, 2)`` on ``[-1, 1]^2`` and weights ``(4,)``."""
    return tuple(a.copy() for a in _rule(3))


def gauss_3x3() -> tuple[np.ndarray, np.ndarray]:
    """3 x 3 Gauss points ``(9, 2)`` on ``[-1, 1]^2`` and weights ``(9,)``."""
    return tuple(a.copy() for a in _rule(5))


def bilinear(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear shape functions ``(p, 4)`` and natural derivatives ``(p, 4, 2)``."""
    xi, eta = pts[:, 0:1], pts[:, 1:2]
    n = 0.25 * (1 + xi * _XI) * (1 + eta * _ETA)
    dxi = 0.25 * _XI * (1 + eta * _ETA)
    deta = 0.25 * _ETA * (1 + xi * _XI)
    return n, np.stack([dxi, deta], axis=-1)


def edge_functions_grad(pts: np.ndarray) -> np.ndarray:
    """Natural derivatives ``(p, 4, 2)`` of the serendipity midside functions.

    Edges 1-2 (eta = -1), 2-3 (xi = 1), 3-4 (eta = 1), 4-1 (xi = -1).
    """
    xi, eta = pts[:, 0], pts[:, 1]
    d = np.empty((len(pts), 4, 2))
    d[:, 0] = np.stack([-xi * (1 - eta), -0.5 * (1 - xi**2)], axis=-1)
    d[:, 1] = np.stack([0.5 * (1 - eta**2), -(1 + xi) * eta], axis=-1)
    d[:, 2] = np.stack([-xi * (1 + eta), 0.5 * (1 - xi**2)], axis=-1)
    d[:, 3] = np.stack([-0.5 * (1 - eta**2), -(1 - xi) * eta], axis=-1)
    return d


def jacobian(dnat: np.ndarray, local: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jacobians ``J[r, s] = dx_s / dxi_r`` at points, their inverses and determinants.

    Parameters
    ----------
    dnat : (p, 4, 2) float
    local : (n, 4, 2) float [m]

    Returns
    -------
    jac, inv : (n, p, 2, 2) float
    det : (n, p) float [m^2]
    """
    # one (2n, 4) @ (4, 2p) product: J[n, p, r, s] = sum_a dnat[p, a, r] local[n, a, s]
    jac = np.tensordot(local, dnat, axes=([1], [1])).transpose(0, 2, 3, 1)
    det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
    inv = np.empty(jac.shape)
    inv[..., 0, 0] = jac[..., 1, 1] / det
    inv[..., 1, 1] = jac[..., 0, 0] / det
    inv[..., 0, 1] = -jac[..., 0, 1] / det
    inv[..., 1, 0] = -jac[..., 1, 0] / det
    return jac, inv, det


def cartesian(inv: np.ndarray, dnat: np.ndarray) -> np.ndarray:
    """Cartesian gradients ``(n, p, k, 2)`` from natural ones ``(p, k, 2)`` and ``J^-1``.

    ``grad[n, p, a, x] = sum_r inv[n, p, x, r] dnat[p, a, r]``: linear in ``inv`` with
    coefficients shared by all elements, so it is one ``(n, 4p) @ (4p, 2kp)`` product with
    the block-diagonal matrix ``C[(p, x', r), (p, a, x)] = delta_xx' dnat[p, a, r]``
    (a batched 2 x 2 product per point would be ``n p`` tiny matrix products).
    """
    p, k, _ = dnat.shape
    coef = np.zeros((p, 2, 2, p, k, 2))
    for x in range(2):
        coef[np.arange(p), x, :, np.arange(p), :, x] = dnat.transpose(0, 2, 1)
    n = inv.shape[0]
    out = inv.reshape(n, 4 * p) @ coef.reshape(4 * p, 2 * k * p)
    return out.reshape(n, p, k, 2)


def quad_membrane(
    local: np.ndarray, thickness: np.ndarray, E: np.ndarray, nu: np.ndarray, drilling: float
) -> np.ndarray:
    """Membrane stiffness ``(n, 12, 12)``, DOF ``(u, v, theta_z)`` per node.

    Strain energy with the 3 x 3 rule (exact on parallelograms; 2 x 2 would
    leave the zero-energy mode of the reduced-integrated 8-node serendipity
    field on rectangles and parallelograms).  The drilling penalty at the
    centre: one constraint per element, which removes the equal-rotation mode
    and keeps the in-plane response insensitive to ``gamma`` (a 2 x 2 penalty
    over-constrains the edge modes and stiffens the element as ``gamma``
    grows).
    """
    # the 9 strain points and the centre, in one pass
    pts, w = gauss_3x3()
    pts, w = np.vstack([pts, np.zeros((1, 2))]), np.append(w, 4.0)
    shape, dnat = bilinear(pts)
    _, inv, det = jacobian(dnat, local)
    grad = cartesian(inv, dnat)
    ux, uy, vx, vy = edge_derivatives(cartesian(inv, edge_functions_grad(pts)),
                                      *edge_coefficients(local, _EDGES))
    wdet = det * w
    strain = membrane_rows(grad[:, :9], ux[:, :9], uy[:, :9], vx[:, :9], vy[:, :9])
    shape_c = np.broadcast_to(shape[9:], (local.shape[0], 1, 4))
    penalty = drilling_rows(shape_c, grad[:, 9:], uy[:, 9:], vx[:, 9:])
    gamma_t = drilling * E / (2.0 * (1.0 + nu)) * thickness
    return stacked_gram([
        (strain, plane_stress(E, nu) * thickness[:, None, None], wdet[:, :9]),
        (penalty, None, wdet[:, 9:] * gamma_t[:, None]),
    ])


#: MITC4 tying points (edge midpoints) and the covariant component tied at each:
#: ``e_xi`` at A ``(0, -1)`` and C ``(0, 1)``, ``e_eta`` at D ``(-1, 0)`` and B ``(1, 0)``.
_TYING = np.array([[0.0, -1.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]])
_TYING_DIR = np.array([0, 0, 1, 1])


def _tying_rows(shape: np.ndarray, dnat: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """Covariant shear ``e_r = dw/dxi_r + beta . dx/dxi_r`` at the tying points, ``(n, 4, 12)``.

    ``shape, dnat`` at the 4 :data:`_TYING` points, ``jac : (n, 4, 2, 2)`` there.
    """
    r = _TYING_DIR
    pts = np.arange(4)
    rows = np.empty((jac.shape[0], 4, 4, 3))
    rows[..., 0] = dnat[pts, :, r]
    rows[..., 1] = -shape * jac[:, pts, r, 1][:, :, None]
    rows[..., 2] = shape * jac[:, pts, r, 0][:, :, None]
    return rows.reshape(-1, 4, 12)


def mitc4_plate(
    local: np.ndarray, thickness: np.ndarray, E: np.ndarray, nu: np.ndarray, G: np.ndarray
) -> np.ndarray:
    """Plate stiffness ``(n, 12, 12)``, DOF ``(w, theta_x, theta_y)`` per node.

    ``G : (n,) float [Pa]`` is the transverse shear modulus (rigidity ``k G t``).
    """
    n = local.shape[0]
    pts, w = gauss_2x2()
    shape, dnat = bilinear(np.vstack([pts, _TYING]))  # 4 Gauss points, 4 tying points
    jac, inv, det = jacobian(dnat, local)
    grad = cartesian(inv[:, :4], dnat[:4])
    bend = np.zeros((n, 3, 4, 4, 3))  # component-major: (kappa_xx, kappa_yy, 2 kappa_xy)
    bend[:, 0, :, :, 2] = grad[..., 0]
    bend[:, 1, :, :, 1] = -grad[..., 1]
    bend[:, 2, :, :, 2] = grad[..., 1]
    bend[:, 2, :, :, 1] = -grad[..., 0]
    bend = bend.reshape(n, 3, 4, 12)
    tied = _tying_rows(shape[4:], dnat[4:], jac[:, 4:])
    xi, eta = pts[:, 0], pts[:, 1]
    e_xi = 0.5 * ((1 - eta)[None, :, None] * tied[:, None, 0]
                  + (1 + eta)[None, :, None] * tied[:, None, 1])
    e_eta = 0.5 * ((1 - xi)[None, :, None] * tied[:, None, 2]
                   + (1 + xi)[None, :, None] * tied[:, None, 3])
    inv = inv[:, :4, :, :, None]
    shear = np.stack([inv[:, :, 0, 0] * e_xi + inv[:, :, 0, 1] * e_eta,
                      inv[:, :, 1, 0] * e_xi + inv[:, :, 1, 1] * e_eta], axis=1)
    wdet = det[:, :4] * w
    kgt = SHEAR_FACTOR * G * thickness
    return stacked_gram([(bend, plate_bending(E, nu, thickness), wdet),
                         (shear, None, wdet * kgt[:, None])])


def quad_shape_integrals(local: np.ndarray) -> np.ndarray:
    """``S[a, b] = int N_a N_b dA`` ``(n, 4, 4)`` [m^2] (2 x 2 Gauss is exact)."""
    pts, w = gauss_2x2()
    shape, dnat = bilinear(pts)
    _, _, det = jacobian(dnat, local)
    return np.einsum("pa,pb,cp->cab", shape, shape, det * w)
