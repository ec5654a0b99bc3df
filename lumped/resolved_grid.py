"""Per-design frequency grids that resolve lightly damped resonances.

A mode with damping ratio ``zeta`` and natural frequency ``f_n`` puts into an
auto-spectrum a peak of half-power bandwidth ``2 gamma`` with ``gamma = zeta f_n``
(``= -Re(lambda) / 2 pi`` for the pole ``lambda``), centred on the damped frequency
``f_d = Im(lambda) / 2 pi``: near it ``|1 / (jw - lambda)|^2`` is the Lorentzian
``1 / (4 pi^2 ((f - f_d)^2 + gamma^2))``.  A uniform grid resolves it only with a
spacing well below ``gamma`` over the whole band (for the BR-400's ``zeta`` of
0.06-0.2 % some 10^5 points over 0.5-80 Hz).  The resolved grid of one design is

- the excitation's own grid (for the smooth parts: input spectra, ISO 2631-1
  weightings, the tails; it sets the band ``[f_lo, f_hi]``) and ``BASE_POINTS``
  geometric points over the band (for power-law parts that a coarse uniform grid
  misses, e.g. the relative-displacement PSD ``~ 1 / f^4`` of uncorrelated inputs
  near ``f_lo``), plus
- per pole with ``Im(lambda) > 0``, ``PEAK_POINTS`` points
  ``f_d + gamma sinh(u)``, ``u`` uniform on ``[-U, U]`` with
  ``gamma sinh(U) = REACH f_d``: the spacing is ``gamma du`` at the peak (a fraction
  ``du`` of the half-width) and grows with the distance from it, so the Lorentzian
  becomes the smooth ``1 / cosh(u)`` in ``u``.  Points outside the band are moved to its
  edges (zero-width trapezoid intervals).  A pole with a damping ratio below
  ``MIN_DAMPING_RATIO`` (an undamped mode, e.g. a rotation without rotational damping)
  gets no cluster: its peak has no finite integral if it is excited, and the grid
  would otherwise put a point on the pole itself.

Every design of a batch gets the same number of points, so a batch is one
``(n, n_f)`` array.  RMS values are integrals on it by Richardson's extrapolation of
the trapezoid (:func:`integrate`): ``(4 T(F) - T(F_2)) / 3`` with ``F_2`` the same grid
with every other geometric and clustered point left out (``BASE_POINTS`` and
``PEAK_POINTS`` are odd so that ``F_2`` keeps the ends and the peak centres).  The
trapezoid's error there is second order in the step, and the excitation's points are
in both sums, so the extrapolation cancels its leading term: 121 points per peak then
give 8e-5 where the trapezoid alone needs 481.  The accuracy against the closed form of
a 1-DOF and against a uniform grid fine enough to converge is stated in
docs/selection.md and checked by tests/lumped/test_resolved_grid.py.

Evaluation: the auto-spectra ``diag(W S_in W^H)`` of the outputs ``W = Y H`` as
``sum_k |W L_k|^2`` with a factor ``S_in = L L^H`` of the input matrix
(:func:`input_factor`: one column per track or independent input), ``W L`` from the
poles and residues (:func:`cabdyn.lumped.modal_frf.pole_residue`) at each design's
own frequencies, where that is exact (well-conditioned eigenvectors, no zero pole),
else by the direct solve of :func:`cabdyn.lumped.frf.transmissibility` design by
design; the designs are taken in blocks that bound the working arrays.  Hysteretic
damping and frequency-dependent mounts are not supported (their peaks are not located
by viscous poles), nor recorded input spectra (they exist only on the recording's
grid): :class:`cabdyn.core.errors.ModelError`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.lumped import iso2631
from cabdyn.lumped.excitation import input_delays, input_psds
from cabdyn.lumped.frf import transmissibility
from cabdyn.lumped.modal_frf import (
    MAX_CONDITION,
    MIN_DAMPING_RATIO,
    MIN_POLE,
    PoleResidue,
    pole_residue,
)
from cabdyn.lumped.model import LumpedModel
from cabdyn.lumped.random import LocationResponse, mount_longitudinal, summarise

#: Geometric points over the band added to the excitation's grid (power-law parts); odd.
BASE_POINTS = 101
#: Points clustered around each resonance; odd (the centre is a point of both grids of
#: :func:`integrate`).
PEAK_POINTS = 121
#: The clustered points reach ``REACH f_d`` on either side of a peak.
REACH = 0.5


def peak_points(poles: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Points clustered about the damped frequency of every pole with ``Im > 0``.

    Parameters
    ----------
    poles : (n, p) complex [rad/s]
    lo, hi : float [Hz]
        The band; points outside it are moved to its edges.

    Returns
    -------
    (n, p_up * PEAK_POINTS) float [Hz]
        ``p_up`` = the most poles with positive imaginary part of any design; a design
        with fewer (a mode overdamped in it: two real roots) has its spare clusters on
        ``lo`` (zero-width intervals), so that every design has the same count.
    """
    n = poles.shape[0]
    pos = poles.imag > 0
    p_up = int(pos.sum(axis=1).max(initial=0))
    order = np.argsort(np.where(pos, poles.imag, np.inf), axis=1, kind="stable")[:, :p_up]
    up = np.take_along_axis(poles, order, 1)
    spare = ~np.take_along_axis(pos, order, 1)
    up = np.where(spare, 1j, up)                 # a placeholder, moved to lo below
    fd = up.imag / (2.0 * np.pi)
    gamma = np.maximum(-up.real / (2.0 * np.pi), 1e-12 * fd)       # half-width [Hz]
    big_u = np.arcsinh(REACH * fd / gamma)
    u = np.linspace(-1.0, 1.0, PEAK_POINTS)
    pts = fd[..., None] + gamma[..., None] * np.sinh(big_u[..., None] * u)
    undamped = (spare | (-up.real < MIN_DAMPING_RATIO * np.abs(up)))[..., None]
    return np.clip(np.where(undamped, lo, pts).reshape(n, -1), lo, hi)


def resolved_frequencies(poles: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The resolved grid of every design (module docstring), and its half-step subset.

    Parameters
    ----------
    poles : (n, p) complex [rad/s]
    base : (n_b,) float [Hz]
        The excitation's grid (``base[0] > 0``): base points and the band
        ``[base[0], base[-1]]``.

    Returns
    -------
    F : (n, n_b + BASE_POINTS + p_up * PEAK_POINTS) float [Hz]
        Ascending per row.
    coarse : (n, n_f) bool
        The points of the same grid with every other clustered point left out (the
        clustering step doubled; the same count in every row), for :func:`integrate`.
    """
    F, (coarse,) = _assembled(poles, base, (2,))
    return F, coarse


def _assembled(poles: np.ndarray, base: np.ndarray, steps: tuple[int, ...]
               ) -> tuple[np.ndarray, list[np.ndarray]]:
    """:func:`resolved_frequencies`' grid and, per step ``s`` of ``steps``, the subset
    with every ``s``-th geometric and clustered point (all of the excitation's)."""
    lo, hi = float(base[0]), float(base[-1])
    base = np.concatenate([np.asarray(base, dtype=float), np.geomspace(lo, hi, BASE_POINTS)])
    peaks = peak_points(poles, lo, hi)
    n = poles.shape[0]
    grid = np.concatenate([np.broadcast_to(base, (n, base.size)), peaks], 1)
    order = np.argsort(grid, axis=1, kind="stable")
    masks = []
    for step in steps:
        keep = np.concatenate([np.ones(base.size - BASE_POINTS, bool),
                               np.arange(BASE_POINTS) % step == 0,
                               np.tile(np.arange(PEAK_POINTS) % step == 0,
                                       peaks.shape[1] // PEAK_POINTS)])
        masks.append(keep[order])
    return np.take_along_axis(grid, order, 1), masks


def integrate(psd: np.ndarray, F: np.ndarray, coarse: np.ndarray) -> np.ndarray:
    """The integral over each design's resolved grid: Richardson's extrapolation of the
    trapezoid ``(4 T(F) - T(F[coarse])) / 3``.

    The trapezoid's error on the clustered points is second order in the clustering
    step (measured: halving the step divides it by 3.8-3.9), and the base points are in
    both sums, so the combination cancels the leading term (docs/selection.md).

    Parameters
    ----------
    psd : (n, n_f, ...) float
    F, coarse : (n, n_f) float [Hz], bool
        From :func:`resolved_frequencies`.

    Returns
    -------
    (n, ...) float
    """
    n = F.shape[0]
    fine = np.trapezoid(psd, F.reshape(F.shape + (1,) * (psd.ndim - 2)), axis=1)
    Fc = F[coarse].reshape(n, -1)
    Pc = psd[coarse].reshape(n, Fc.shape[1], *psd.shape[2:])
    half = np.trapezoid(Pc, Fc.reshape(Fc.shape + (1,) * (psd.ndim - 2)), axis=1)
    return (4.0 * fine - half) / 3.0


def require_viscous(H: np.ndarray, Hp: np.ndarray, dynamic: bool, source: str) -> None:
    """ModelError unless every design has viscous damping only and constant mounts."""
    if dynamic or H.any() or Hp.any():
        raise ModelError(f"{source or 'selection'}: selection.grid = 'resolved' needs viscous "
                         "mount damping (no loss factors, no [[mounts.dynamic]] tables); use "
                         "grid = 'excitation' with a grid fine enough for the resonances")


def input_factor(model: LumpedModel,
                 f: np.ndarray) -> tuple[np.ndarray, np.ndarray | str | None]:
    """A factor of the input cross-spectral matrix at ``f``: ``S_in = L L^H``.

    Inputs described by PSDs (flat, CSV, terrain) are independent unless they share a
    track, and fully coherent with a delay when they do
    (:func:`cabdyn.lumped.excitation.input_spectral_matrix`), so ``L`` has one column
    per track or untracked input: ``L[j, k] = sqrt(G_j) exp(-2 pi j f tau_j)`` for the
    inputs ``j`` of column ``k``.  It is returned as the amplitudes ``a`` (n_f, m) and
    the 0/1 column map ``groups`` (m, k), ``None`` when every input is its own column
    (``L = diag(a)``).  A ``[vehicle]`` hull's matrix is factored by its eigenvalues
    (``a`` is then the full ``L``, (n_f, m, m), and ``groups`` is ``"full"``).

    Raises
    ------
    ModelError
        A recorded (measured) input matrix: it exists only on the recording's grid.
    """
    exc = model.excitation
    if exc.measured is not None:
        raise ModelError(f"{exc.source or 'excitation'}: selection.grid = 'resolved' needs "
                         "input spectra defined at any frequency; measured input spectra "
                         "exist only on the recording's grid (use grid = 'excitation')")
    if exc.hull is not None:
        w, V = np.linalg.eigh(exc.hull.spectral_matrix(f))
        return V * np.sqrt(np.clip(w, 0.0, None))[:, None, :], "full"
    g = input_psds(exc, f)
    tau = input_delays(exc, mount_longitudinal(model))
    a = np.sqrt(g) * np.exp(-2j * np.pi * f[:, None] * tau[None, :])
    labels: dict[object, int] = {}
    column = [labels.setdefault(i.track if i.track is not None else ("input", j), len(labels))
              for j, i in enumerate(exc.inputs)]
    if len(labels) == len(column):
        return a, None
    groups = np.zeros((len(column), len(labels)))
    groups[np.arange(len(column)), column] = 1.0
    return a, groups


#: Designs per block of the resolved evaluation: bounds the working arrays (a block of
#: ``BLOCK_ELEMENTS`` complex numbers, ~64 MB) whatever the batch size.
BLOCK_ELEMENTS = 4_000_000


def resolved_auto_spectra(chosen: Sequence[LumpedModel], M: np.ndarray, K: np.ndarray,
                          C: np.ndarray, Kp: np.ndarray, Cp: np.ndarray, Y: np.ndarray,
                          base: np.ndarray, relative: np.ndarray | None = None,
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Each design's resolved grid and the auto-spectra of outputs on it.

    The outputs are ``Y q`` (body DOF ``q``, per unit input acceleration: accelerations
    for an acceleration map), and for the last ``relative.shape[0]`` rows of ``Y`` the
    relative displacement ``(Y q - relative u_in) / (-w^2)`` (``relative`` (r_rel, m):
    which input acts along each of those rows, the mount stroke).  ``diag(W S_in W^H)``
    is evaluated as ``sum_k |W L_k|^2`` with the factor of :func:`input_factor`, and
    ``W L`` from the poles and residues, ``sum_p Y phi_p (R_p L) / (jw - lambda_p)``;
    designs whose eigenvectors are ill conditioned (or with a zero pole) use the direct
    solve of :func:`cabdyn.lumped.frf.transmissibility`.

    Parameters
    ----------
    chosen : sequence of LumpedModel
        The n designs (their excitations).
    M, K, C : (n, 6, 6) float
    Kp, Cp : (n, 6, m) float
    Y : (n, r, 6) float
        Output map from the body DOF.
    base : (n_b,) float [Hz]
        The excitation's grid.
    relative : (r_rel, m) float, optional

    Returns
    -------
    F : (n, n_f) float [Hz]
    psd : (n, n_f, r) float [(unit)^2/Hz]
    """
    pr = pole_residue(M, K, C, Kp, Cp)
    F, coarse = resolved_frequencies(pr.poles, base)
    lam = np.abs(pr.poles)
    ok = (pr.condition <= MAX_CONDITION) & (lam.min(axis=1) > MIN_POLE * lam.max(axis=1))
    n, n_f, r, m = F.shape[0], F.shape[1], Y.shape[1], Kp.shape[-1]
    psd = np.empty((n, n_f, r))
    block = max(1, BLOCK_ELEMENTS // (n_f * max(r, pr.poles.shape[1]) * m))
    for start in range(0, n, block):
        idx = np.arange(start, min(n, start + block))
        factors = [input_factor(chosen[i], F[i]) for i in idx]
        for members in _same_structure(factors):
            sub = idx[members]
            a = np.stack([factors[j][0] for j in members])
            groups = factors[members[0]][1]
            W = np.empty((sub.size, n_f, _count(a, groups), r), dtype=complex)
            good = ok[sub]
            if good.any():
                W[good] = _modal_factored(_take(pr, sub[good]), Y[sub[good]], F[sub[good]],
                                          a[good], groups)
            for t in np.flatnonzero(~good):                          # the direct solve
                i = sub[t]
                zero = np.zeros_like(K[i])
                Hb = Y[i] @ transmissibility(M[i], K[i], C[i], zero, Kp[i], Cp[i],
                                             np.zeros_like(Kp[i]), F[i])  # (n_f, r, m)
                W[t] = np.swapaxes(_dense(a[t], groups), 1, 2) @ np.swapaxes(Hb, 1, 2)
            if relative is not None:
                rr = relative.shape[0]
                E = _columns(a, groups, relative.T[None])            # (k, n_f, c, rr)
                w2 = (2.0 * np.pi * F[sub]) ** 2
                W[..., r - rr:] = (W[..., r - rr:] - E) / -w2[:, :, None, None]
            psd[sub] = (W.real**2 + W.imag**2).sum(axis=2)
    return F, psd, coarse


def _same_structure(factors: list[tuple[np.ndarray, object]]) -> list[list[int]]:
    """Indices of the factors that share a column structure (one stacked product each)."""
    out: dict[object, list[int]] = {}
    for j, (a, groups) in enumerate(factors):
        key = (a.shape, groups if isinstance(groups, str) or groups is None
               else groups.tobytes())
        out.setdefault(key, []).append(j)
    return list(out.values())


def _count(a: np.ndarray, groups: object) -> int:
    """The number of columns of the factor."""
    return a.shape[-1] if groups is None or isinstance(groups, str) else groups.shape[1]


def _columns(a: np.ndarray, groups: object, B: np.ndarray) -> np.ndarray:
    """``sum_j L[f, j, c] B[j, x]`` for the stacked factors ``a`` (k, n_f, m) (or full
    ``L`` (k, n_f, m, c)) of :func:`input_factor` and ``B`` (k or 1, m, x): (k, n_f, c, x)."""
    if groups is None:                                               # L = diag(a)
        return a[..., None] * B[:, None]
    if isinstance(groups, str):
        return np.swapaxes(a, -1, -2) @ B[:, None]
    return np.stack([(a * groups[:, c]) @ B for c in range(groups.shape[1])], axis=2)


def _dense(a: np.ndarray, groups: object) -> np.ndarray:
    """The factor of one design as a matrix: (n_f, m, c)."""
    if isinstance(groups, str):
        return a
    return a[..., None] * (np.eye(a.shape[-1]) if groups is None else groups)


def _modal_factored(pr: PoleResidue, Y: np.ndarray, F: np.ndarray, a: np.ndarray,
                    groups: object) -> np.ndarray:
    """``(Y H L)^T`` from poles and residues at per-design frequencies ``F`` (k, n_f):
    (k, n_f, c, r), ``W[f, c] = sum_p (R_p L_c) / (jw - lambda_p) Y phi_p``."""
    k, n_f = F.shape
    shapes = np.swapaxes(Y @ pr.shapes, 1, 2)                        # (k, p, r)
    R = _columns(a, groups, np.swapaxes(pr.residues, 1, 2))          # (k, n_f, c, p)
    R *= (1.0 / (2j * np.pi * F[:, :, None] - pr.poles[:, None, :]))[:, :, None, :]
    c, p = R.shape[2], R.shape[3]
    return (R.reshape(k, n_f * c, p) @ shapes).reshape(k, n_f, c, shapes.shape[-1])


def _take(pr: PoleResidue, idx: np.ndarray) -> PoleResidue:
    return PoleResidue(pr.poles[idx], pr.shapes[idx], pr.residues[idx], pr.condition[idx])


# -- the random response of one model on its resolved grid ------------------------------

#: Largest relative error estimate of a mean square on a resolved grid
#: (:func:`resolved_summary`) before the response says so.
RESOLVED_RTOL = 1e-3


def response_grid(poles: np.ndarray, base: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The resolved grid of one response (``[excitation] grid = "resolved"``).

    Parameters
    ----------
    poles : (p,) complex [rad/s]
        The resonances to resolve (those with ``Im > 0`` get a cluster of points,
        :func:`peak_points`; the others are ignored).
    base : (n_b,) float [Hz]
        The excitation's grid.

    Returns
    -------
    F : (n_f,) float [Hz]
        As :func:`resolved_frequencies` makes it for one design: ascending, with repeated
        points (a cluster moved to a band edge) whose trapezoid intervals have zero width.
    half, quarter : (n_f,) bool
        The points of the same grid with the clustering and geometric steps doubled
        (:func:`integrate`'s subset) and quadrupled (for the error estimate of
        :func:`resolved_summary`; ``PEAK_POINTS - 1`` and ``BASE_POINTS - 1`` are
        multiples of 4, so both keep the ends and the peak centres).
    """
    up = np.asarray(poles, dtype=complex)
    F, (half, quarter) = _assembled(up[up.imag > 0][None, :], base, (2, 4))
    return F[0], half[0], quarter[0]


def trapezoid_weights(F: np.ndarray) -> np.ndarray:
    """``w`` with ``sum(w * g) = trapezoid(g, F)`` for any ``g`` on the grid ``F``."""
    F = np.asarray(F, dtype=float)
    w = np.zeros(F.size)
    h = np.diff(F)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


def resolved_summary(name: str, F: np.ndarray, half: np.ndarray, quarter: np.ndarray,
                     psd: np.ndarray, weightings: tuple[str, ...]
                     ) -> tuple[LocationResponse, float]:
    """:func:`cabdyn.lumped.random.summarise` on a resolved grid, with its error estimate.

    The mean squares (of the RMS and the weighted RMS; ``a_v`` from the latter) are
    Richardson's extrapolation ``R = (4 T(F) - T(F[half])) / 3`` of the trapezoid
    (:func:`integrate`); the peak PSD and its frequency are those of the whole grid.

    Returns
    -------
    LocationResponse
    error : float
        The largest ``|R - R'| / (15 R)`` over the mean squares, ``R'`` the same
        extrapolation on the grid with every step doubled (``F[half]`` and
        ``F[quarter]``): Romberg's estimate of the error of ``R``, which falls 16-fold
        per halving of the steps once they resolve the peaks.  Over the DOFs whose mean
        square is at least 1e-12 of the location's largest.  On the built-in lumped
        BR-400 (centroid, 939 points) the estimate is at most 1.1e-4 and the error
        against a uniform 1e-4 Hz grid (277 501 points) at most 1.3e-4, the latter
        grid's own error included.
    """
    levels = [summarise(name, F[m], psd[m], weightings)
              for m in (np.ones(F.size, bool), half, quarter)]

    def extrapolated(attr: str) -> tuple[np.ndarray, float]:
        t1, t2, t4 = (getattr(loc, attr) ** 2 for loc in levels)
        r1 = np.maximum((4.0 * t1 - t2) / 3.0, 0.0)
        r2 = (4.0 * t2 - t4) / 3.0
        big = (r1 >= 1e-12 * r1.max(initial=0.0)) & (r1 > 0.0)
        return np.sqrt(r1), float(np.max(np.abs(r1 - r2)[big] / (15.0 * r1[big]), initial=0.0))

    (rms, e_rms), (weighted, e_weighted) = extrapolated("rms"), extrapolated("weighted_rms")
    a_v = float(iso2631.vibration_total_value(weighted[:3]))
    fine = levels[0]
    return (LocationResponse(name, fine.psd, rms, fine.peak, fine.msp_hz, weighted, a_v),
            max(e_rms, e_weighted))


def error_note(worst: float, where: str) -> tuple[str, ...]:
    """The note when a resolved grid's error estimate exceeds :data:`RESOLVED_RTOL`."""
    if worst <= RESOLVED_RTOL:
        return ()
    return (f"the resolved grid's error estimate for a mean square at {where} is "
            f"{100 * worst:.2g} % (more than {100 * RESOLVED_RTOL:g} %): a resonance lies "
            "away from the poles the grid was clustered on (frequency-dependent mounts, "
            "strongly coupled damping) or the excitation's spectrum has features its grid "
            "does not resolve; refine the excitation's grid there",)


def lumped_poles(model: LumpedModel) -> np.ndarray:
    """The roots of every damped mode of ``model`` (at its mounts' reference frequencies,
    :func:`cabdyn.lumped.modes.damped_modes`): (p,) complex [rad/s]."""
    from cabdyn.lumped.modes import damped_modes

    roots = damped_modes(model).roots
    return np.concatenate([np.asarray(r, dtype=complex) for r in roots]) if roots else \
        np.zeros(0, dtype=complex)
