"""Undamped natural modes: shift-invert Lanczos on the free DOFs, Sturm-checked.

``K phi = omega^2 M phi`` is solved on the unconstrained DOFs with ARPACK
(:func:`cabdyn.fem.lanczos.lanczos_modes`) in shift-invert mode, the operator
``(K - sigma M)^-1`` coming from one sparse factorisation
(:func:`cabdyn.fem.linalg.factorize`); many modes of a large problem are found by a
block Lanczos method with multi-right-hand-side solves instead
(:mod:`cabdyn.fem.block_lanczos`, ARPACK its fallback), under the same checks.
Problems with at most ``DENSE_LIMIT`` free DOFs use the same spectral transformation
with dense LAPACK.

Shift
-----
The shift is negative, so ``K - sigma M`` is positive definite for a positive
semi-definite ``K`` and the modes nearest to it are the lowest ones, zero modes
first.  Its size matters: ``|sigma|`` far below the lowest elastic eigenvalue
``lam_1`` lets the near-null space swamp the elastic part of every
shift-inverted vector (measured: 5e-7 relative eigenvalue error instead of
4e-11 at ``lam_1 / |sigma| = 4000``), far above it slows Lanczos down.  By
default :func:`solve_modes` solves at :func:`default_shift` (about 1e-8 of
the mesh's typical eigenvalue); only when that solution contains zero modes
is it repeated at ``sigma = -lam_1``, the lowest elastic eigenvalue just found.

Checks
------
- The inertia of the factor of ``K - sigma M`` counts the eigenvalues below the
  shift: with ``sigma < 0`` any is a negative eigenvalue, and so is a computed
  one below minus the rounding threshold.  ``K`` is then not positive
  semi-definite (a negative spring, an element defect): a ``ModelError`` naming
  the eigenvalue, never a mode clipped to 0 Hz.
- Sturm check (:mod:`cabdyn.fem.sturm`): ``GUARD`` more modes than wanted are
  computed, a checkpoint is placed in the first clear gap above the wanted
  ones (so a cluster of repeated eigenvalues is counted whole) and the inertia
  of ``K - tau M`` must equal the number of computed eigenvalues below it.  On a
  mismatch the missing modes are sought by Lanczos runs with the found ones
  deflated (at most ``MAX_DEFLATIONS``), then by a solve at another shift; a
  count that still disagrees is a ``ModelError`` saying what disagreed.
- ARPACK non-convergence and the iteration and time limits
  (:class:`cabdyn.fem.lanczos.SolveLimits`) are ``ModelError``.

Zero modes
----------
One criterion for the project (:mod:`cabdyn.core.zero_modes`): ``|lam| <=
ZERO_RTOL * |x|^T |K| |x| / x^T M x``, the rounding scale of each computed mode,
optionally raised by ``zero_tol_hz``.
Zero modes are reported as 0 Hz in ``frequencies_hz``; ``eigenvalues`` keeps
the computed rounding-level values.  :func:`mechanism_report` names the nodes
of zero modes beyond the rigid-body ones.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import scipy.sparse as sp

from cabdyn.core.errors import ModelError
from cabdyn.core.progress import Progress
from cabdyn.core.zero_modes import mode_scales, zero_mask, zero_threshold
from cabdyn.fem.lanczos import SolveLimits, Steps, lanczos_modes
from cabdyn.fem.linalg import default_backend, factorize, solver_threads
from cabdyn.fem.mechanisms import MechanismReport, mechanism_report
from cabdyn.fem.pencil import FreePencil, Pencil, free_pencil
from cabdyn.fem.shift_invert import (
    Problem,
    Solution,
    default_shift,
    eigenvalues_below,
    not_definite,
    solve_free,
)
from cabdyn.fem.static import (
    Loads,
    StaticSolution,
    loads_on,
    refined_static,
    static_block,
    static_direct,
)
from cabdyn.fem.sturm import GAP_RTOL, SturmCheck, checkpoint

__all__ = ["FreePencil", "MechanismReport", "ModalResult", "SolveLimits", "StaticSolution",
           "SturmCheck", "count_modes_below", "default_shift", "free_pencil", "mechanism_report",
           "solve_modes", "sturm_count"]

GUARD = 3  # modes computed beyond the wanted ones: room for the Sturm checkpoint
MAX_DEFLATIONS = 8  # deflated Lanczos runs per shift (each finds one more copy of a cluster)


@dataclass(frozen=True)
class ModalResult:
    """Natural modes of ``K phi = omega^2 M phi``.

    Attributes
    ----------
    frequencies_hz : (k,) float [Hz]
        Ascending; zero modes included, reported as exactly 0.
    eigenvalues : (k,) float [rad^2/s^2]
        ``omega^2`` as computed (rounding-level, possibly negative, for zero modes).
    shapes : (ndof, k) float
        Full length (zeros on constrained DOFs), mass-normalised:
        ``shapes.T @ M @ shapes = I``.
    zero_modes : int
        Number of modes at or below their zero threshold.
    sigma : float [rad^2/s^2]
        Shift of the final solve.
    zero_tol_hz : float [Hz]
        The largest zero threshold as a frequency, ``sqrt(max(zero_thresholds)) / (2 pi)``.
    zero_thresholds : (k,) float [rad^2/s^2]
        Each mode is a zero mode when ``|eigenvalue|`` is at most its threshold
        (:func:`cabdyn.core.zero_modes.zero_threshold`).
    sturm : SturmCheck or None
        The inertia count that confirmed the spectrum (``None`` without modes).
    static : StaticSolution, tuple of them, or None
        ``K^-1 B`` of the ``static_rhs`` given to :func:`solve_modes` (full length,
        zeros on the eliminated DOFs), made with the solve's own factor; a tuple for a
        tuple of load blocks.
    method : str
        How the eigenpairs were computed: ``"dense shift-invert (LAPACK)"``,
        ``"shift-invert Lanczos (ARPACK)"`` or ``"block shift-invert Lanczos"``
        (:mod:`cabdyn.fem.shift_invert`), with what else the solve needed: the reason when
        the block method gave way to ARPACK, a second shift, deflated runs that found
        modes the first run missed.  Empty when no mode was asked for.
    """

    frequencies_hz: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    zero_modes: int
    sigma: float
    zero_tol_hz: float = 0.0
    zero_thresholds: np.ndarray | None = None
    sturm: SturmCheck | None = None
    static: StaticSolution | tuple[StaticSolution | None, ...] | None = None
    method: str = ""


def _sign_convention(x: np.ndarray) -> np.ndarray:
    """Sign per column that makes its largest-magnitude entry positive.

    An eigenvector's sign is arbitrary and changes with the shift, the Lanczos start or
    the number of modes solved; fixing it keeps shapes, rigid coordinates and pictures the
    same from one solve to another. Entries within 1e-8 relative of the largest are taken
    as equal and the first of them decides, so rounding cannot flip the choice between
    two symmetric entries (e.g. the two sides of a symmetric cab).
    """
    if x.size == 0:
        return np.ones(x.shape[1])
    mag = np.abs(x)
    top = mag.max(axis=0)
    first = np.argmax(mag >= top * (1 - 1e-8), axis=0)
    sign = np.sign(x[first, np.arange(x.shape[1])])
    return np.where(sign == 0, 1.0, sign)


def _reduced(K: sp.spmatrix, M: sp.spmatrix, fixed: np.ndarray | None
             ) -> tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix, Pencil]:
    """The DOFs the solver keeps (neither ``fixed`` nor empty), ``K`` and ``M`` on them
    and their pencil (:func:`cabdyn.fem.pencil.free_pencil`)."""
    made = free_pencil(K, M, fixed)
    return made.free, made.kf, made.mf, made.pencil


def _prepared(K: sp.spmatrix, M: sp.spmatrix, fixed: np.ndarray | None,
              pencil: FreePencil | None) -> FreePencil:
    """``pencil`` when it was made of ``K``, ``M`` and ``fixed`` (else ``ValueError``);
    made now when ``None``."""
    if pencil is None:
        return free_pencil(K, M, fixed)
    pencil.check(K, M, fixed)
    return pencil


def _sorted(lam: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ascending; the arrays themselves when they already are (no ``(n, k)`` copy)."""
    order = np.argsort(lam, kind="stable")
    if np.array_equal(order, np.arange(lam.size)):
        return lam, x
    return lam[order], x[:, order]


def _sturm(p: Problem, lam: np.ndarray, x: np.ndarray, count: int, complete: bool,
           below_shift: int, solves: int, known: tuple[float, int] | None = None
           ) -> tuple[SturmCheck | None, str]:
    """Definiteness of the computed modes, then the inertia count at a checkpoint
    (the ``known`` one when it serves: :func:`_known_serves`)."""
    rounding = zero_threshold(mode_scales(p.K, p.M, x))
    negative = lam[lam < -rounding]
    if negative.size:
        raise not_definite(None, float(negative.min()), 0.0)
    if known is not None and _known_serves(lam, count, known):
        tau, below = known
        check = SturmCheck(tau, below, int(np.sum(lam < tau)), below_shift, solves)
        return check, (f"{below} eigenvalues below {tau:.6g} rad^2/s^2 by the inertia of "
                       f"K - tau M (counted before the solve), "
                       f"{check.computed_below_checkpoint} computed")
    floor = float(np.max(rounding, where=lam <= rounding, initial=0.0))  # the zero cluster
    tau = checkpoint(lam, min(count, lam.size), floor, complete)
    if tau is None:
        return None, f"the {lam.size} computed eigenvalues end inside a cluster"
    below = None if p.count_below is None else p.count_below(tau)
    how = "without a factorisation (count_below)"
    if below is None:
        below, how = eigenvalues_below(p, tau), "by the inertia of K - tau M"
    if below is None:
        return None, f"K - tau M is numerically singular at the checkpoint {tau:.6g} rad^2/s^2"
    check = SturmCheck(tau, below, int(np.sum(lam < tau)), below_shift, solves)
    return check, (f"{below} eigenvalues below {tau:.6g} rad^2/s^2 {how}, "
                   f"{check.computed_below_checkpoint} computed")


def _known_serves(lam: np.ndarray, count: int, known: tuple[float, int]) -> bool:
    """Whether a count made before the solve (``below`` eigenvalues below ``tau``) checks
    the ``count`` wanted modes: it covers them (``below >= count``), the solve computed
    enough modes to reach it (``below <= lam.size``) and no computed eigenvalue lies within
    :data:`cabdyn.fem.sturm.GAP_RTOL` of ``tau`` (where rounding would decide the side)."""
    tau, below = known
    if not count <= below <= lam.size:
        return False
    return bool(np.all(np.abs(lam - tau) > GAP_RTOL * abs(tau)))


def _deflated_modes(p: Problem, sigma: float, lam: np.ndarray, x: np.ndarray, more: int,
                    seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``more`` further eigenpairs nearest the shift, M-orthogonal to ``x``, merged in.

    The operator ``(I - X X^T M)(K - sigma M)^-1 M`` (``X`` the M-normalised
    ``x``) maps the found modes to ``mu = 0`` and keeps every other eigenpair:
    missed copies of a repeated eigenvalue become the ones nearest the shift.
    """
    more = min(more, p.n - x.shape[1] - 1)
    if more < 1:
        return lam, x
    xn = x / np.sqrt(np.einsum("ik,ik->k", x, p.M @ x))
    mx = np.asarray(p.M @ xn)
    with factorize(p.pencil.at(sigma), backend=p.backend) as factor:

        def deflated(b: np.ndarray) -> np.ndarray:
            y = factor(b)
            return y - xn @ (mx.T @ y)

        new_lam, new_x = lanczos_modes(p.K, p.M, more, deflated, sigma, limits=p.limits,
                                       start=p.start, progress=p.progress, seed=seed,
                                       steps=p.steps)
    return _sorted(np.concatenate([lam, new_lam]), np.hstack([x, new_x]))


def _verified(p: Problem, count: int, sigma: float | None,
              known: tuple[float, int] | None = None,
              rhs: Loads | tuple[Loads, ...] | None = None,
              ) -> tuple[np.ndarray, np.ndarray, float, SturmCheck,
                         StaticSolution | tuple[StaticSolution | None, ...] | None, str]:
    """Solve, check definiteness and the Sturm count; repair a mismatch (module docstring).
    The last item returned names the eigen-method (:attr:`ModalResult.method`).

    The static solution of ``rhs`` (if any) is made once, with the first solve's factor
    and its Lanczos modes (:func:`cabdyn.fem.static.refined_static`; its accuracy rests
    on its own backward error, not on those modes being the lowest); a tuple of load
    blocks is solved block by block (each refined on its own, as if given alone), and
    a tuple of solutions returned.  The factor is then
    released before any counting factorisation (one factor alive at a time) and made
    again only for a repair.
    """
    solves, shift, seen, static = 0, sigma, [], None
    for attempt in range(2):
        m = min(count + GUARD, p.n)
        s = solve_free(p, m, shift, seed=attempt)
        solves += s.solves
        sparse = s.factor is not None
        if rhs is not None and static is None:
            blocks = rhs if isinstance(rhs, tuple) else (rhs,)
            if sparse:
                solve = partial(refined_static, p.K, s.factor, s.sigma, s.lam, s.x)
            else:
                solve = partial(static_direct, p.K, backend=p.backend)
            solved = tuple(static_block(b, p.M, solve) for b in blocks)
            static = solved if isinstance(rhs, tuple) else solved[0]
        if sparse:
            s.factor.release()
        lam, x = _sorted(s.lam, s.x)
        s = replace(s, lam=lam, x=x, factor=None)  # the unsorted modes are not kept beside
        for deflation in range(MAX_DEFLATIONS + 1):
            complete = not sparse and (lam.size < m or m == p.n)
            check, said = _sturm(p, lam, x, count, complete, s.below_shift, solves, known)
            if check is not None and check.passed:
                method = s.method if attempt == 0 else f"{s.method} at a second shift"
                if deflation:
                    method += (f", with {deflation} deflated run(s) of ARPACK for the modes "
                               "the Sturm count showed missing")
                return lam, x, s.sigma, check, static, method
            seen.append(said)
            missing = GUARD if check is None else (check.below_checkpoint
                                                   - check.computed_below_checkpoint)
            if not sparse or missing <= 0 or _missed_below_shift(lam, s):
                break  # dense, spurious modes, or a shift inside the spectrum: new solve
            lam, x = _deflated_modes(p, s.sigma, lam, x, missing + GUARD, seed=10 + deflation)
            solves += 1
        shift = 2.0 * s.sigma if s.sigma < 0 else None  # another shift, below the first
    raise ModelError(
        f"Sturm check failed for {count} modes of {p.n} unknowns after {solves} solves "
        f"(last shift {s.sigma:.4g} rad^2/s^2): " + "; ".join(seen)
        + "; the modes found are not the lowest ones")


def _missed_below_shift(lam: np.ndarray, s: Solution) -> bool:
    """A (positive) shift with eigenvalues below it that the solve did not return."""
    return s.below_shift > int(np.sum(lam < s.sigma))


def solve_modes(
    K: sp.spmatrix,
    M: sp.spmatrix,
    count: int,
    fixed: np.ndarray | None = None,
    *,
    sigma: float | None = None,
    zero_tol_hz: float | None = None,
    backend: str | None = None,
    limits: SolveLimits | None = None,
    progress: Progress | None = None,
    known_below: tuple[float, int] | None = None,
    static_rhs: Loads | tuple[Loads, ...] | None = None,
    count_below: Callable[[float], int | None] | None = None,
    pencil: FreePencil | None = None,
) -> ModalResult:
    """Lowest ``count`` natural modes of ``K phi = omega^2 M phi``, Sturm-checked.

    Parameters
    ----------
    K, M : (ndof, ndof) sparse, symmetric
        Stiffness [N/m, N m/rad] and mass [kg, kg m^2]; K positive semi-definite,
        M positive semi-definite.
    count : int
        Number of modes wanted (fewer are returned if the free DOFs with
        mass are fewer).
    fixed : (ndof,) bool or (m,) int, optional
        Constrained DOFs, eliminated (their shape entries are zero).  DOFs
        whose K and M rows are both zero are eliminated as well.
    sigma : float, optional [rad^2/s^2]
        Shift; default: placed at minus the estimated lowest elastic eigenvalue
        (module docstring).  A given shift whose modes fail the Sturm check is
        replaced.
    zero_tol_hz : float, optional [Hz]
        Frequencies below this count as zero modes as well (it can only raise
        the scale-relative threshold of :mod:`cabdyn.core.zero_modes`).
    backend : str, optional
        Factorisation backend for :func:`cabdyn.fem.linalg.factorize`.
    limits : SolveLimits, optional
        Iteration and wall-time limits (default ``SolveLimits()``).
    progress : callable, optional
        ``progress(done, total, label)`` for long Lanczos runs.
    known_below : (tau, below), optional
        A Sturm count of the same pencil made before (:func:`sturm_count`: ``below``
        eigenvalues below ``tau`` [rad^2/s^2]).  When it covers the wanted modes
        (``count <= below``, at most the modes computed, and no computed eigenvalue
        within :data:`cabdyn.fem.sturm.GAP_RTOL` of ``tau``) it is the Sturm check: the modes
        computed below ``tau`` must be ``below`` (a mismatch is repaired or an error as
        for the solve's own checkpoint), and the solve makes no counting factorisation
        of its own.
    static_rhs : (ndof, r) float, optional
        Right-hand sides ``B`` whose static solution ``K^-1 B`` (on the DOFs kept) is
        wanted: made with the shift-invert factor and iterative refinement
        (:func:`cabdyn.fem.static.refined_static`), returned in ``static``.  A tuple of
        such blocks is solved block by block (the same as each alone) and ``static`` is
        then a tuple of solutions.  A :class:`cabdyn.fem.static.KrylovLoads` block also
        solves the blocks ``K^-1 M`` of the one before (its solution has them side by side).
    count_below : callable, optional
        ``count_below(tau)``: the eigenvalues below ``tau`` [rad^2/s^2] found without a
        factorisation (e.g. :class:`cabdyn.fem.sturm.StiffenedCount`), or ``None`` when it
        cannot tell.  The solve's own Sturm checkpoint asks it first and factorises
        ``K - tau M`` only when it answers ``None``.
    pencil : FreePencil, optional
        The free-DOF problem of these ``K``, ``M`` and ``fixed``
        (:func:`cabdyn.fem.pencil.free_pencil`), e.g. the one a :func:`sturm_count` used:
        not made again.  ``ValueError`` when it was made of other matrices.

    Returns
    -------
    ModalResult

    Raises
    ------
    ModelError
        If ``K - sigma M`` is singular (a mechanism without mass), ``K`` has a
        negative eigenvalue, the solve does not converge within the limits, or
        the Sturm count disagrees with the modes found.

    References
    ----------
    Ericsson, T. and Ruhe, A., "The spectral transformation Lanczos method for
    the numerical solution of large sparse generalized symmetric eigenvalue
    problems", Math. Comp. 35 (1980) 1251-1268.
    """
    start = time.monotonic()
    n = K.shape[0]
    made = _prepared(K, M, fixed, pencil)
    kf, mf = made.kf, made.mf
    idx = np.flatnonzero(made.free)
    count = min(int(count), idx.size)
    if count <= 0:
        return ModalResult(np.zeros(0), np.zeros(0), np.zeros((n, 0)), 0, float(sigma or 0.0),
                           0.0, np.zeros(0))
    user_lam = 0.0 if zero_tol_hz is None else float((2 * np.pi * zero_tol_hz) ** 2)
    p = Problem(kf, mf, backend or default_backend(), limits or SolveLimits(), progress,
                start, user_lam, Steps(), made.pencil, count_below)
    if isinstance(static_rhs, tuple):
        rhs = tuple(loads_on(b, idx) for b in static_rhs)
    else:
        rhs = None if static_rhs is None else loads_on(static_rhs, idx)
    with solver_threads(p.backend):
        lam, x, sigma, sturm, static, method = _verified(p, count, sigma, known_below, rhs)
    lam, x = lam[:count], x[:, :count]
    # normalised and signed in place: no (n, k) copies beside the solver's (1 GB each for
    # 120 modes of a 1 M DOF cab)
    x /= np.sqrt(np.einsum("ik,ik->k", x, mf @ x))
    x *= _sign_convention(x)
    thresholds = zero_threshold(mode_scales(kf, mf, x), zero_tol_hz)
    zero = zero_mask(lam, thresholds)
    freq = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    freq[zero] = 0.0  # rounding-level values carry no information
    tol_hz = float(np.sqrt(thresholds.max()) / (2 * np.pi))
    if idx.size == n:
        shapes = x
    else:
        shapes = np.zeros((n, x.shape[1]))
        shapes[idx] = x
    del x
    if static is not None:
        static = (tuple(_full_static(b, idx, n) for b in static) if isinstance(static, tuple)
                  else _full_static(static, idx, n))
    return ModalResult(freq, lam, shapes, int(np.sum(zero)), float(sigma), tol_hz, thresholds,
                       sturm, static, method)


def _full_static(static: StaticSolution | None, idx: np.ndarray, n: int
                 ) -> StaticSolution | None:
    """A static solution on the solver's unknowns ``idx`` on all ``n`` (zeros elsewhere)."""
    if static is None:
        return None
    full = np.zeros((n, static.x.shape[1]))
    full[idx] = static.x
    return replace(static, x=full)


def count_modes_below(
    K: sp.spmatrix,
    M: sp.spmatrix,
    frequency_hz: float,
    fixed: np.ndarray | None = None,
    *,
    backend: str | None = None,
) -> int:
    """Number of natural frequencies below ``frequency_hz``, zero modes included.

    Sylvester's law of inertia on ``K - tau M`` (``tau = (2 pi f)^2``) over the DOFs
    :func:`solve_modes` keeps (``fixed`` and empty ones eliminated): the count of
    negative pivots of its ``L D L^T`` factor (dense eigenvalues for small problems).
    It tells how many modes a solve must return to reach ``frequency_hz`` without
    computing them.  :func:`sturm_count` gives the point counted at as well.

    Raises
    ------
    ModelError
        If ``K - tau M`` is numerically singular at ``frequency_hz`` and at the two
        points 1e-6 of ``tau`` on either side (a frequency on an eigenvalue is moved off
        it: an eigenvalue within 1e-6 relative is then counted on one side or the
        other).
    """
    return sturm_count(K, M, frequency_hz, fixed, backend=backend)[1]


def sturm_count(
    K: sp.spmatrix,
    M: sp.spmatrix,
    frequency_hz: float,
    fixed: np.ndarray | None = None,
    *,
    backend: str | None = None,
    pencil: FreePencil | None = None,
) -> tuple[float, int]:
    """``(tau, below)``: the eigenvalues below ``tau`` [rad^2/s^2] by the inertia of
    ``K - tau M``, ``tau = (2 pi frequency_hz)^2`` or a point 1e-6 beside it
    (:func:`count_modes_below`, which raises the same errors); a
    :func:`solve_modes` of the same matrices takes it as ``known_below``.

    ``pencil`` (:func:`cabdyn.fem.pencil.free_pencil` of ``K``, ``M``, ``fixed``) is used
    instead of making the free-DOF problem again; given to that solve as well, the two
    make it once."""
    made = _prepared(K, M, fixed, pencil)
    tau = float((2 * np.pi * frequency_hz) ** 2)
    p = Problem(made.kf, made.mf, backend or default_backend(), SolveLimits(), None,
                time.monotonic(), 0.0, Steps(), made.pencil)
    with solver_threads(p.backend):
        for t in (tau, tau * (1 - 1e-6), tau * (1 + 1e-6)):
            below = eigenvalues_below(p, t)
            if below is not None:
                return t, int(below)
    raise ModelError(f"K - tau M is numerically singular at and around {frequency_hz:.6g} Hz: "
                     "no eigenvalue count there")
