"""Roots of the damped quadratic eigenproblem, given to modes and classified.

``(lambda^2 M + lambda C + K) phi = 0`` (``K`` complex, ``K + j H``, with
hysteretic damping) has ``2 n`` roots.  :func:`state_space_roots` finds them all,
:func:`assign_roots` gives each undamped mode its two by eigenvector
correlation, :func:`classify_roots` turns a mode's two roots into a damped
frequency, a damping ratio and a class (underdamped, overdamped, rigid-body).
The theory is in ``docs/theory-lumped.md``.

References
----------
.. [1] Tisseur, F. and Meerbergen, K., "The quadratic eigenvalue problem",
   *SIAM Review* 43(2), 235-286, 2001 (linearisation, real and complex roots).
.. [2] Kuhn, H. W., "The Hungarian method for the assignment problem",
   *Naval Research Logistics Quarterly* 2, 83-97, 1955.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cabdyn.core.correlation import weighted_mac

#: Roots with ``|Im| <= REAL_TOL * max |lambda|`` count as real.
REAL_TOL = 1e-10


def state_space_roots(
    K: np.ndarray, C: np.ndarray, M: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """All roots of ``(lambda^2 M + lambda C + K) phi = 0`` from the first-order form.

    ``[[0, I], [-K, -C]] s = lambda [[I, 0], [0, M]] s`` with ``s = [phi, lambda phi]``.

    Parameters
    ----------
    K : (n, n) float or complex
        Stiffness, complex ``K + j H`` with hysteretic damping.
    C : (n, n) float
    M : (n, n) float

    Returns
    -------
    lam : (2 n,) complex [rad/s]
    vec : (n, 2 n) complex
        The displacement parts ``phi`` of the eigenvectors.
    """
    n = K.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    lam, vec = scipy.linalg.eig(A, B)
    if not np.all(np.isfinite(lam)):
        raise ValueError("damped modes: the mass matrix is singular (infinite eigenvalues)")
    return lam, vec[:n]


def assign_roots(
    shapes: np.ndarray,
    lam: np.ndarray,
    vec: np.ndarray,
    M: np.ndarray,
    conjugate_pairs: bool = True,
) -> list[np.ndarray]:
    """Give each undamped mode its two state-space roots, by eigenvector correlation.

    With real matrices (``conjugate_pairs``) a complex root and its conjugate
    belong to one mode and a real root fills half of one; every choice of the
    modes that take the real roots is tried, each completed by a one-to-one
    assignment (Hungarian algorithm) maximising the total mass-weighted MAC
    with the undamped shapes, and the best total wins.  With complex matrices
    (hysteretic damping) every root fills half of a mode.

    Parameters
    ----------
    shapes : (n, n) float
        Undamped mode shapes (columns).
    lam : (2 n,) complex [rad/s]
    vec : (n, 2 n) complex
    M : (n, n) float
    conjugate_pairs : bool

    Returns
    -------
    list of n (2,) int arrays
        Indices into ``lam`` of each undamped mode's roots.

    Raises
    ------
    ValueError
        The roots do not split into the expected structure.
    """
    n = shapes.shape[1]
    mac = weighted_mac(shapes, vec, M)
    if conjugate_pairs:
        upper = np.flatnonzero(lam.imag > 0.0)
        lower = np.flatnonzero(lam.imag < 0.0)
        real = np.flatnonzero(lam.imag == 0.0)
        partner = upper + 1  # LAPACK stores a conjugate pair as (j, j + 1), Im > 0 first
        if lower.size != upper.size or not _conjugates(lam, upper, partner):
            raise ValueError("damped modes: the roots of the real system are not in "
                             "conjugate pairs")
    else:
        upper, real = np.empty(0, dtype=int), np.arange(lam.size)
        partner = upper
    if real.size % 2 or upper.size + real.size // 2 != n:
        raise ValueError(f"damped modes: {upper.size} complex pairs and {real.size} real "
                         f"roots do not make {n} modes")
    best, groups = -np.inf, None
    for halves in itertools.combinations(range(n), real.size // 2):
        wholes = [r for r in range(n) if r not in halves]
        score, got = _complete(mac, wholes, upper, list(halves), real)
        if score > best:
            best, groups = score, got
    assert groups is not None
    for k, u in enumerate(upper):
        groups[_owner(groups, u)] = np.array([u, partner[k]])
    return groups


def _conjugates(lam: np.ndarray, upper: np.ndarray, partner: np.ndarray) -> bool:
    """``lam[partner]`` are the conjugates of ``lam[upper]`` (to round-off)."""
    if np.any(partner >= lam.size):
        return False
    gap = np.abs(lam[partner] - np.conj(lam[upper]))
    return bool(np.all(gap <= 1e-8 * np.abs(lam).max()))


def _complete(mac: np.ndarray, wholes: list[int], upper: np.ndarray,
              halves: list[int], real: np.ndarray) -> tuple[float, list[np.ndarray]]:
    """Total MAC and root groups of one choice of the modes that take real roots."""
    from scipy.optimize import linear_sum_assignment  # deferred: 0.3 s of import

    groups: list[list[int]] = [[] for _ in range(mac.shape[0])]
    score = 0.0
    if upper.size:
        rows, cols = linear_sum_assignment(-mac[np.ix_(wholes, upper)])
        score += mac[np.ix_(wholes, upper)][rows, cols].sum()
        for i, j in zip(rows, cols):
            groups[wholes[i]].append(int(upper[j]))
    if real.size:
        slots = np.repeat(halves, 2)
        rows, cols = linear_sum_assignment(-mac[np.ix_(slots, real)])
        score += mac[np.ix_(slots, real)][rows, cols].sum()
        for i, j in zip(rows, cols):
            groups[int(slots[i])].append(int(real[j]))
    return float(score), [np.array(g, dtype=int) for g in groups]


def _owner(groups: list[np.ndarray], root: int) -> int:
    return next(r for r, g in enumerate(groups) if root in g)


@dataclass(frozen=True)
class ModeRoots:
    """One mode's roots, classified (see :func:`classify_roots`).

    Attributes
    ----------
    eigenvalues : (1,) or (2,) complex [rad/s]
        The upper-half-plane root, or both real roots (slower first).
    damped_frequency_hz : float [Hz]
    damping_ratio : float
        NaN for a rigid-body (zero-frequency) mode.
    overdamped : bool
    representative : int
        Index, into the roots given, of ``eigenvalues[0]``.
    """

    eigenvalues: np.ndarray
    damped_frequency_hz: float
    damping_ratio: float
    overdamped: bool
    representative: int


def classify_roots(roots: np.ndarray, zero: bool = False, scale: float = 0.0) -> ModeRoots:
    """Damped frequency and damping ratio of one mode from its two roots.

    * Complex roots: the one with the larger imaginary part ``s`` gives
      ``f_d = Im(s) / 2 pi`` and ``zeta = -Re(s) / |s|``.  For a conjugate
      pair that is the exact viscous result; with hysteretic damping the two
      roots are not conjugate and ``s`` is the one of positive frequency
      (for negative frequencies the stiffness is ``K (1 - j eta)``, whose
      roots are the conjugates).
    * Two real roots (``|Im| <= 1e-10 scale``): overdamped, ``f_d = 0``,
      ``omega_n = sqrt(s1 s2)``, ``zeta = -(s1 + s2) / (2 omega_n) > 1``.
    * A rigid-body mode (``zero``): ``f_d = 0``, no damping ratio (NaN).

    Parameters
    ----------
    roots : (2,) complex [rad/s]
    zero : bool
        The undamped mode has zero frequency.
    scale : float [rad/s]
        Magnitude of the largest root of the system (for the real-root test).

    Returns
    -------
    ModeRoots
    """
    roots = np.asarray(roots, dtype=complex)
    real = np.all(np.abs(roots.imag) <= REAL_TOL * scale)
    if zero or real:
        i = np.argsort(-roots.real, kind="stable")
        s = roots.real[i].astype(complex)
        wn2 = float(s.real.prod())
        if zero or not wn2 > 0.0:
            return ModeRoots(s, 0.0, float("nan"), False, int(i[0]))
        wn = np.sqrt(wn2)
        return ModeRoots(s, 0.0, float(-s.real.sum() / (2.0 * wn)), True, int(i[0]))
    k = int(np.argmax(roots.imag))
    top = roots[k]
    return ModeRoots(np.array([top]), float(top.imag / (2.0 * np.pi)),
                     float(-top.real / abs(top)), False, k)
