"""Membrane with drilling rotations (Allman-type interpolation, Hughes-Brezzi penalty).

Shared by the quadrilateral and the triangle.  The in-plane displacement is the
linear/bilinear field plus, on every edge ``k`` from node ``i`` to node ``j``,
a quadratic edge mode carrying the normal displacement
``(l_k / 8) (omega_j - omega_i)`` at the edge midpoint (Allman 1984;
Ibrahimbegovic, Taylor & Wilson 1990):

    u = sum_i N_i u_i + sum_k P_k (y_j - y_i) (omega_j - omega_i) / 8
    v = sum_i N_i v_i + sum_k P_k (x_i - x_j) (omega_j - omega_i) / 8

with ``P_k`` the edge function (serendipity midside function of the 8-node
quadrilateral, ``4 L_i L_j`` on the triangle).  The drilling rotation
``omega`` is interpolated with ``N_i`` and tied to the continuum rotation by the
Hughes-Brezzi term ``gamma t int (skew(grad u) - omega)^2 dA``, which removes
the zero-energy mode of equal drilling rotations (the rule used for it is the
element's choice, see :mod:`cabdyn.fem.elements.shell_quad` and
:mod:`cabdyn.fem.elements.shell_tri`).

References
----------
Allman, D. J. (1984). A compatible triangular element including vertex rotations
for plane elasticity analysis. Computers & Structures 19, 1-8.
Hughes, T. J. R., Brezzi, F. (1989). On drilling degrees of freedom. CMAME 72,
105-121.
Ibrahimbegovic, A., Taylor, R. L., Wilson, E. L. (1990). A robust quadrilateral
membrane finite element with drilling degrees of freedom. IJNME 30, 445-457.
"""

from __future__ import annotations

import numpy as np

#: Transverse shear correction factor of the plates (Reissner-Mindlin, 5/6).
SHEAR_FACTOR = 5.0 / 6.0


def edge_coefficients(local: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maps from nodal drilling rotations to the edge-mode amplitudes.

    Parameters
    ----------
    local : (n, k, 2) float [m]
        Counter-clockwise in-plane node coordinates.
    edges : (m, 2) int
        Node pairs ``(i, j)`` of the edges, in cyclic order.

    Returns
    -------
    au, av : (n, m, k) float [m]
        ``du_k = sum_a au[k, a] omega_a`` (and ``dv_k`` with ``av``).
    """
    i, j = edges[:, 0], edges[:, 1]
    dx = local[:, j, 0] - local[:, i, 0]
    dy = local[:, j, 1] - local[:, i, 1]
    n, k = local.shape[0], local.shape[1]
    au = np.zeros((n, len(edges), k))
    av = np.zeros((n, len(edges), k))
    rows = np.arange(len(edges))
    au[:, rows, j] += dy / 8.0
    au[:, rows, i] -= dy / 8.0
    av[:, rows, j] -= dx / 8.0
    av[:, rows, i] += dx / 8.0
    return au, av


def plane_stress(E: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Plane-stress constitutive matrices ``(n, 3, 3)`` [Pa], Voigt ``(xx, yy, xy)``."""
    d = np.zeros((E.shape[0], 3, 3))
    c = E / (1.0 - nu**2)
    d[:, 0, 0] = d[:, 1, 1] = c
    d[:, 0, 1] = d[:, 1, 0] = c * nu
    d[:, 2, 2] = c * (1.0 - nu) / 2.0
    return d


def plate_bending(E: np.ndarray, nu: np.ndarray, thickness: np.ndarray) -> np.ndarray:
    """Bending rigidities ``(n, 3, 3)`` [N m]: ``t^3 / 12`` times :func:`plane_stress`.

    Voigt ``(kappa_xx, kappa_yy, 2 kappa_xy)``; ``D = E t^3 / (12 (1 - nu^2))`` on the
    diagonal.
    """
    return plane_stress(E, nu) * (thickness**3 / 12.0)[:, None, None]


def apply_d(d: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``D B_q`` at every point, component-major rows ``(n, s, q, m)``.

    ``d : (n, s, s)`` is the same at all ``q`` points of an element, so with the strain
    component first the product is one ``(s, s) @ (s, q m)`` product per element (a
    batched product per point would be ``n q`` tiny matrix products).
    """
    n, s, q, m = b.shape
    return np.matmul(d, b.reshape(n, s, q * m)).reshape(n, s, q, m)


def stacked_gram(terms: list[tuple[np.ndarray, np.ndarray | None, np.ndarray]]) -> np.ndarray:
    """Sum of weighted Gram terms ``(b, d, wdet)`` as one batched matrix product.

    Each term is ``sum_q wdet_q B_q^T D B_q`` with component-major rows ``b : (n, s, q, m)``
    (strain component first), ``d : (n, s, s)`` or ``None`` (identity), ``wdet : (n, q)``.
    The rows of all terms are stacked: the sum is ``L^T R`` with ``L`` the rows times their
    weights and ``R`` the rows times ``D``, one ``(m, rows) @ (rows, m)`` product per
    element.
    """
    lefts, rights = [], []
    for b, d, wdet in terms:
        n, s, q, m = b.shape
        lefts.append((b * wdet[:, None, :, None]).reshape(n, s * q, m))
        rights.append((b if d is None else apply_d(d, b)).reshape(n, s * q, m))
    left = lefts[0] if len(lefts) == 1 else np.concatenate(lefts, axis=1)
    right = rights[0] if len(rights) == 1 else np.concatenate(rights, axis=1)
    return np.matmul(left.transpose(0, 2, 1), right)


def weighted_gram(b: np.ndarray, d: np.ndarray | None, wdet: np.ndarray) -> np.ndarray:
    """``sum_q wdet_q B_q^T D B_q`` as one batched matrix product.

    Parameters
    ----------
    b : (n, q, s, m) float
        Strain-displacement rows at the quadrature points.
    d : (n, s, s) float or None
        Constitutive matrices (``None``: identity).
    wdet : (n, q) float
        Weights times Jacobian determinants (and any scalar factor).

    Returns
    -------
    (n, m, m) float
    """
    return stacked_gram([(np.ascontiguousarray(b.transpose(0, 2, 1, 3)), d, wdet)])


def edge_derivatives(
    edge_grad: np.ndarray, au: np.ndarray, av: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``du/dx, du/dy, dv/dx, dv/dy`` of the edge modes per nodal rotation, ``(n, q, k)``.

    """
    gx, gy = edge_grad[..., 0], edge_grad[..., 1]
    ux, uy = np.matmul(gx, au), np.matmul(gy, au)
    vx, vy = np.matmul(gx, av), np.matmul(gy, av)
    return ux, uy, vx, vy


def membrane_rows(
    grad: np.ndarray, ux: np.ndarray, uy: np.ndarray, vx: np.ndarray, vy: np.ndarray
) -> np.ndarray:
    """Plane strain-displacement rows ``(n, 3, q, 3k)`` on ``(u, v, omega)`` per node.

    ``(eps_xx, eps_yy, gamma_xy)`` of the nodal field (``grad``) plus the edge modes
    (their derivatives per nodal rotation, from :func:`edge_derivatives`).
    """
    n, q, k, _ = grad.shape
    b = np.zeros((n, 3, q, k, 3))  # component-major: (eps_xx, eps_yy, gamma_xy) first
    b[:, 0, :, :, 0] = grad[..., 0]
    b[:, 0, :, :, 2] = ux
    b[:, 1, :, :, 1] = grad[..., 1]
    b[:, 1, :, :, 2] = vy
    b[:, 2, :, :, 0] = grad[..., 1]
    b[:, 2, :, :, 1] = grad[..., 0]
    b[:, 2, :, :, 2] = uy + vx
    return b.reshape(n, 3, q, 3 * k)


def drilling_rows(shape: np.ndarray, grad: np.ndarray, uy: np.ndarray, vx: np.ndarray
                  ) -> np.ndarray:
    """Hughes-Brezzi constraint rows ``skew(grad u) - omega``, ``(n, 1, q, 3k)``."""
    n, q, k = shape.shape
    p = np.empty((n, q, k, 3))
    p[..., 0] = -0.5 * grad[..., 1]
    p[..., 1] = 0.5 * grad[..., 0]
    p[..., 2] = 0.5 * (vx - uy) - shape
    return p.reshape(n, 1, q, 3 * k)


def membrane_strain_stiffness(
    grad: np.ndarray,
    edge_grad: np.ndarray,
    au: np.ndarray,
    av: np.ndarray,
    wdet: np.ndarray,
    thickness: np.ndarray,
    E: np.ndarray,
    nu: np.ndarray,
) -> np.ndarray:
    """Plane-stress strain energy part, local DOF ``(u, v, omega)`` per node.

    Parameters
    ----------
    grad : (n, q, k, 2) float [1/m]
        Cartesian gradients of the nodal shape functions at the quadrature points.
    edge_grad : (n, q, m, 2) float [1/m]
        Cartesian gradients of the edge functions.
    au, av : (n, m, k) float [m]
        From :func:`edge_coefficients`.
    wdet : (n, q) float [m^2]
        Quadrature weight times Jacobian determinant.
    thickness, E, nu : (n,) float
        [m], [Pa], [-].

    Returns
    -------
    (n, 3k, 3k) float [N/m]
    """
    b = membrane_rows(grad, *edge_derivatives(edge_grad, au, av))
    dt = plane_stress(E, nu) * thickness[:, None, None]
    return stacked_gram([(b, dt, wdet)])


def drilling_penalty(
    shape: np.ndarray,
    grad: np.ndarray,
    edge_grad: np.ndarray,
    au: np.ndarray,
    av: np.ndarray,
    wdet: np.ndarray,
    gamma_t: np.ndarray,
) -> np.ndarray:
    """Hughes-Brezzi term ``gamma t int (skew(grad u) - omega)^2 dA``.

    Parameters are as for :func:`membrane_strain_stiffness`, at the points of
    the rule chosen for this term, with ``shape : (n, q, k)`` the nodal shape
    functions there and ``gamma_t : (n,)`` [N/m] the penalty times thickness.

    Returns
    -------
    (n, 3k, 3k) float [N/m]
    """
    _, uy, vx, _ = edge_derivatives(edge_grad, au, av)
    return stacked_gram([(drilling_rows(shape, grad, uy, vx), None, wdet * gamma_t[:, None])])
