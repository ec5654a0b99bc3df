"""Symbolic derivation of the lumped cab matrices from energy and kinematics.

The thesis prints the stiffness and damping matrices of the three-point
(eq. 2.9, 2.10) and four-point (App. I) layouts; the printed matrices contain
errors (see docs/theory-lumped.md).  This script derives them afresh:

1. kinematics: a body point at ``r`` (relative to the centroid) moves by
   ``u = t + Theta x r`` with ``t = (x, y, z)``, ``Theta = (phi, psi, theta)``
   (rotations about x, y, z);
2. strain energy ``V = 1/2 sum_i sum_d k_di (u_di - beta_di)^2`` and Rayleigh
   dissipation ``D = 1/2 sum_i sum_d c_di (u'_di - beta'_di)^2``;
3. ``K = d2V/dalpha2``, ``K' = -d2V/dalpha dbeta`` and the same for ``C, C'``,
   so that ``M alpha'' + C alpha' + K alpha = C' beta' + K' beta``.

Coordinates are the thesis's: ``alpha = (y, phi, theta, z, x, psi)``.  Front
mounts 1, 2 at ``(+h, f-e, a)``, ``(-h, f-e, a)``; rear mount 3 at
``(0, d-e, -b)`` (three points) or rear mounts 3, 4 at ``(+g, d-e, -b)``,
``(-g, d-e, -b)`` (four points).  Every mount has its own ``k_x, k_y, k_z``
(the thesis's front mounts have ``k_x = 0``: pass ``front_lateral=False``).

Run ``python derivations/lumped_matrices.py`` to print the matrices.

References
----------
.. [1] Meirovitch, L., *Methods of Analytical Dynamics*, McGraw-Hill, 1970,
   (Lagrange's equations, Rayleigh's dissipation function).
"""

from __future__ import annotations

import sympy as sp

#: The thesis's state vector, in its order.
ALPHA_NAMES = ("y", "phi", "theta", "z", "x", "psi")
#: Index in the storage order [x, y, z, rx, ry, rz] of each thesis coordinate.
THESIS_TO_STORAGE = (1, 3, 5, 2, 0, 4)

y, phi, theta, z, x, psi = sp.symbols("y phi theta z x psi")
ALPHA = sp.Matrix([y, phi, theta, z, x, psi])
m, Ixx, Iyy, Izz = sp.symbols("m I_xx I_yy I_zz", positive=True)
a, b, d, e, f, g, h = sp.symbols("a b d e f g h", real=True)


def mount_symbols(prefix: str, n: int) -> dict[str, list[sp.Symbol]]:
    """Per-direction coefficient symbols ``{prefix}_{x|y|z}{i}`` for mounts 1..n."""
    return {ax: list(sp.symbols(f"{prefix}_{ax}1:{n + 1}", nonnegative=True)) for ax in "xyz"}


def mount_displacement(r: sp.Matrix) -> sp.Matrix:
    """Displacement ``t + Theta x r`` of the body point ``r`` (rel. to the centroid)."""
    t = sp.Matrix([x, y, z])
    rotation = sp.Matrix([phi, psi, theta])
    return t + rotation.cross(r)


def positions(layout: str) -> list[sp.Matrix]:
    """Mount positions relative to the centroid for ``"three"`` or ``"four"`` points."""
    front = [sp.Matrix([h, f - e, a]), sp.Matrix([-h, f - e, a])]
    if layout == "three":
        return [*front, sp.Matrix([0, d - e, -b])]
    if layout == "four":
        return [*front, sp.Matrix([g, d - e, -b]), sp.Matrix([-g, d - e, -b])]
    raise ValueError(f"layout must be 'three' or 'four', found {layout!r}")


def excitation_symbols(layout: str) -> list[tuple[int, str, sp.Symbol]]:
    """The thesis's excitation vector beta as (mount index, direction, symbol).

    Three points: ``(y01, y02, y03, z01, z02, z03, x03)``; four points:
    ``(y01..y04, z01..z04, x03, x04)``.
    """
    n = 3 if layout == "three" else 4
    items = [(i, "y", sp.Symbol(f"y0{i + 1}")) for i in range(n)]
    items += [(i, "z", sp.Symbol(f"z0{i + 1}")) for i in range(n)]
    items += [(i, "x", sp.Symbol(f"x0{i + 1}")) for i in range(2, n)]
    return items


def quadratic_form(layout: str, coef: dict[str, list[sp.Symbol]]) -> sp.Expr:
    """``1/2 sum_i sum_d coef_di (u_di - beta_di)^2`` (energy or dissipation)."""
    base = {(i, ax): s for i, ax, s in excitation_symbols(layout)}
    total = sp.Integer(0)
    for i, r in enumerate(positions(layout)):
        u = mount_displacement(r)
        for k, ax in enumerate("xyz"):
            rel = u[k] - base.get((i, ax), 0)
            total += coef[ax][i] * rel**2 / 2
    return total


def matrices(layout: str, front_lateral: bool = True) -> dict[str, object]:
    """Derived ``M, K, C, Kp, Cp`` (thesis order) and the symbols used.

    Parameters
    ----------
    layout : "three" or "four"
    front_lateral : bool
        Keep the front mounts' lateral coefficients ``k_x1, k_x2`` (the thesis
        has none: ``False`` sets them to zero).

    Returns
    -------
    dict
        ``M, K, C`` (6x6), ``Kp, Cp`` (6 x n_beta), ``k, c`` (coefficient
        symbols by direction), ``beta`` (excitation symbols in order).
    """
    n = 3 if layout == "three" else 4
    k, c = mount_symbols("k", n), mount_symbols("c", n)
    if not front_lateral:
        for coef in (k, c):
            coef["x"][0] = coef["x"][1] = sp.Integer(0)
    beta = sp.Matrix([s for _, _, s in excitation_symbols(layout)])
    V, D = quadratic_form(layout, k), quadratic_form(layout, c)
    return {
        "M": sp.diag(m, Ixx, Izz, m, m, Iyy),
        "K": sp.hessian(V, ALPHA),
        "C": sp.hessian(D, ALPHA),
        "Kp": -_cross(V, beta),
        "Cp": -_cross(D, beta),
        "k": k,
        "c": c,
        "beta": list(beta),
    }


def _cross(expr: sp.Expr, beta: sp.Matrix) -> sp.Matrix:
    """``d2 expr / dalpha dbeta`` as a (6, n_beta) matrix."""
    return sp.Matrix(6, len(beta), lambda i, j: sp.expand(expr.diff(ALPHA[i], beta[j])))


def three_point(front_lateral: bool = False) -> dict[str, object]:
    """Matrices of the three-point layout (thesis eq. 2.9, 2.10)."""
    return matrices("three", front_lateral)


def four_point(front_lateral: bool = False) -> dict[str, object]:
    """Matrices of the four-point layout (thesis App. I)."""
    return matrices("four", front_lateral)


if __name__ == "__main__":
    for name, layout in (("three-point", three_point()), ("four-point", four_point())):
        print(f"== {name} layout, alpha = {ALPHA_NAMES}")
        for key in ("K", "C", "Kp", "Cp"):
            print(f"-- {key}")
            sp.pprint(sp.simplify(layout[key]), wrap_line=False)
