"""Shift-invert solves of ``K x = lam M x`` on the free DOFs: shift choice, definiteness.

The primitives behind :func:`cabdyn.fem.modal.solve_modes` (its module docstring
describes the shift strategy and the checks): one solve at a given or default
shift, dense (LAPACK) for small problems and Lanczos (ARPACK) otherwise, with
the inertia of ``K - sigma M`` counting the eigenvalues below the shift.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from cabdyn.core.errors import ModelError
from cabdyn.core.progress import Progress
from cabdyn.fem.block_lanczos import Breakdown, block_modes, use_block
from cabdyn.fem.lanczos import NoConvergence, SolveLimits, Steps, lanczos_modes
from cabdyn.fem.linalg import Factor, FactorizationError, factorize
from cabdyn.fem.pencil import Pencil
from cabdyn.fem.sturm import count_below

SHIFT_FACTOR = 1e-8  # first shift: -SHIFT_FACTOR * median(diag K / diag M) on free DOFs
SHIFT_OF_LOWEST = 1.0  # final shift: -SHIFT_OF_LOWEST * (estimated lowest elastic eigenvalue)
DENSE_LIMIT = 400  # at most this many free DOFs: dense generalized eigensolver
FIRST_RESTARTS = 100  # restarts allowed at the default shift before it is re-estimated
ESTIMATE_ITERATIONS = 12  # block inverse iterations that re-estimate the lowest eigenvalue

#: Names of the eigen-methods (``Solution.method``, :attr:`cabdyn.fem.modal.ModalResult.method`).
DENSE = "dense shift-invert (LAPACK)"
ARPACK = "shift-invert Lanczos (ARPACK)"
BLOCK = "block shift-invert Lanczos"


@dataclass(frozen=True, eq=False)
class Problem:
    """The free-DOF eigenproblem and how to solve it."""

    K: sp.csr_matrix
    M: sp.csr_matrix
    backend: str
    limits: SolveLimits
    progress: Progress | None
    start: float
    user_lam: float  # (2 pi zero_tol_hz)^2, or 0 [rad^2/s^2]
    steps: Steps  # Lanczos steps of the whole solve (progress)
    pencil: Pencil  # K - s M at any shift on one prebuilt pattern
    #: eigenvalues below a point counted without a factorisation, or None (then factorised)
    count_below: Callable[[float], int | None] | None = None

    @property
    def n(self) -> int:
        """Number of free DOFs."""
        return self.K.shape[0]


@dataclass(frozen=True, eq=False)
class Solution:
    """One solve: eigenpairs (unsorted), its final shift and the factor kept open at it.

    ``factor`` is ``None`` on the dense path; the caller releases it.
    """

    lam: np.ndarray
    x: np.ndarray
    sigma: float
    below_shift: int
    factor: Factor | None
    solves: int
    #: How the eigenpairs were computed (:data:`DENSE`, :data:`ARPACK`, :data:`BLOCK`),
    #: with the reason when the block method gave way to ARPACK.
    method: str = ""


def default_shift(K: sp.spmatrix, M: sp.spmatrix) -> float:
    """The first, conditioning-safe shift: ``-SHIFT_FACTOR * median(diag K / diag M)``.

    The median is taken over DOFs with positive diagonal mass and stiffness; it
    is of the order of the mesh's high eigenvalues, so this shift lies far
    below the lowest elastic eigenvalue while keeping ``cond(K - sigma M)`` near
    ``1 / SHIFT_FACTOR``.
    """
    dk = K.diagonal()
    dm = M.diagonal()
    ok = (dm > 0) & (dk > 0)
    if not np.any(ok):
        return -1.0
    return -SHIFT_FACTOR * float(np.median(dk[ok] / dm[ok]))


def _refine_shift(lam: np.ndarray, sigma0: float, zero_lam: float) -> float:
    """``-SHIFT_OF_LOWEST * (lowest eigenvalue above the zero threshold)``, else ``sigma0``.

    With ``sigma = -lam_1`` zero modes map to ``1/lam_1`` and elastic ones to
    at most ``1/(2 lam_1)``: well separated for Lanczos, and the elastic parts
    of the shift-inverted vectors are not swamped by the near-null space.
    """
    elastic = lam[lam > zero_lam]
    if elastic.size == 0:
        return sigma0
    return -SHIFT_OF_LOWEST * float(elastic.min())


def not_definite(count: int | None, lam: float | None, sigma: float) -> ModelError:
    """The error for a stiffness matrix with a negative eigenvalue ``lam``."""
    found = "" if count is None else f"{count} eigenvalue(s) below the shift {sigma:.4g}; "
    named = ("" if lam is None else f"lambda = {lam:.6g} rad^2/s^2 (an imaginary frequency "
             f"of {np.sqrt(-lam) / (2 * np.pi):.4g} Hz)")
    return ModelError(
        f"the stiffness matrix is not positive semi-definite: {found}{named}; a negative "
        "spring stiffness or modulus, or an element defect (expected K >= 0; such a mode "
        "is not reported as a zero mode)")


def singular_message(sigma: float) -> str:
    """The error text for a singular ``K - sigma M``."""
    return (
        f"K - sigma M (sigma = {sigma:.3g}) is singular: some DOF combination has neither "
        "stiffness nor mass (a massless mechanism, e.g. an unrestrained rotation of a node "
        "that only carries springs or point masses without rotary inertia)"
    )


def eigenvalues_below(p: Problem, tau: float) -> int | None:
    """Eigenvalues below ``tau``: the inertia of ``K - tau M``, from its dense eigenvalues
    on the dense path (exact signs for a symmetric matrix), else from an LDL^T factor;
    ``None`` when ``K - tau M`` is numerically singular."""
    if p.n > DENSE_LIMIT:
        return count_below(p.pencil.at(tau), p.backend)
    return int(np.sum(np.linalg.eigvalsh((p.K - tau * p.M).toarray()) < 0))


def _below_shift(p: Problem, sigma: float, factor: Factor | None = None) -> int:
    """Eigenvalues below ``sigma`` from the factor's inertia (or a counting factorisation)."""
    if factor is not None and factor.inertia is not None:
        return factor.inertia.negative
    below = eigenvalues_below(p, sigma)
    if below is None:
        raise ModelError(singular_message(sigma))
    return below


def _dense_modes(p: Problem, count: int, sigma: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Same shift-invert problem, dense: ``M x = mu (K - sigma M) x``, ``mu = 1/(lam - sigma)``."""
    below = _below_shift(p, sigma)
    if below and sigma <= 0:
        lam = sla.eigvals(p.K.toarray(), p.M.toarray())
        lam = lam.real[np.isfinite(lam) & (np.abs(lam.imag) <= 1e-9 * np.abs(lam))]
        raise not_definite(below, float(lam.min()) if lam.size else None, sigma)
    a = (p.K - sigma * p.M).toarray()
    n = a.shape[0]
    try:
        mu, x = sla.eigh(p.M.toarray(), a, subset_by_index=[max(n - count, 0), n - 1])
    except np.linalg.LinAlgError as exc:
        raise ModelError(singular_message(sigma)) from exc
    finite = mu > 1e-14 * max(mu.max(initial=0.0), 1e-300)  # mu = 0: massless, infinite freq
    return sigma + 1.0 / mu[finite], x[:, finite], below


def _sparse_modes(p: Problem, count: int, sigma: float, seed: int) -> Solution:
    """Factor at ``sigma``, check the count below it, run Lanczos; the factor stays open."""
    try:
        factor = factorize(p.pencil.at(sigma), backend=p.backend)
    except FactorizationError as exc:
        raise ModelError(singular_message(sigma)) from exc
    try:
        below = _below_shift(p, sigma, factor)
        if below and sigma <= 0:
            raise not_definite(below, _nearest_below(p, factor, sigma), sigma)
        lam, x, method = _lanczos(p, count, factor, sigma, seed)
        if not np.all(np.isfinite(lam)):
            raise ModelError(singular_message(sigma))
    except BaseException:
        factor.release()
        raise
    return Solution(lam, x, sigma, below, factor, 1, method)


def _lanczos(p: Problem, count: int, factor: Factor, sigma: float, seed: int
             ) -> tuple[np.ndarray, np.ndarray, str]:
    """The shift-invert Lanczos run and its method's name: the block method for many modes
    of a large problem (:func:`cabdyn.fem.block_lanczos.use_block`), ARPACK otherwise and
    when the block method breaks down (a block it cannot orthonormalise, a Ritz vector
    whose true residual disagrees with its estimate; the name then says why)."""
    method = ARPACK
    if use_block(p.n, count):
        try:
            lam, x = block_modes(p.K, p.M, count, factor, sigma, limits=p.limits,
                                 start=p.start, progress=p.progress, seed=seed, steps=p.steps)
            return lam, x, BLOCK
        except Breakdown as exc:
            method = f"{ARPACK}, after the block method broke down ({exc})"
    lam, x = lanczos_modes(p.K, p.M, count, factor, sigma, limits=p.limits, start=p.start,
                           progress=p.progress, seed=seed, steps=p.steps)
    return lam, x, method


def _nearest_below(p: Problem, factor: Factor, sigma: float) -> float | None:
    """The eigenvalue just below ``sigma`` (most negative ``1/(lam - sigma)``), if it converges."""
    n = p.n
    op = spla.LinearOperator((n, n), matvec=factor, dtype=float)
    try:
        lam = spla.eigsh(p.K, k=1, M=p.M, sigma=sigma, which="SA", OPinv=op,
                         v0=np.ones(n), maxiter=p.limits.max_iterations,
                         return_eigenvectors=False)
    except (spla.ArpackNoConvergence, spla.ArpackError):  # pragma: no cover - count suffices
        return None
    return float(lam[0])


def _estimated_shift(p: Problem, count: int, sigma0: float, floor: float) -> float | None:
    """``-SHIFT_OF_LOWEST`` times the lowest elastic Ritz value of a block inverse iteration.

    ``ESTIMATE_ITERATIONS`` steps of ``X <- (K - sigma0 M)^-1 M X`` on ``count + 4``
    vectors, then Rayleigh-Ritz: the Ritz values bound the lowest eigenvalues from
    above, so the new shift is at least as close to them as it should be.  ``None``
    when no Ritz value lies above the near-null ``floor``.
    """
    factor = factorize(p.pencil.at(sigma0), backend=p.backend)
    try:
        X = np.random.default_rng(1).standard_normal((p.n, min(count + 4, p.n - 1)))
        for _ in range(ESTIMATE_ITERATIONS):
            X = np.column_stack([factor(p.M @ x) for x in X.T])
            X, _ = np.linalg.qr(X)
    finally:
        factor.release()
    ritz = sla.eigh(X.T @ (p.K @ X), X.T @ (p.M @ X), eigvals_only=True)
    elastic = ritz[ritz > floor]
    return -SHIFT_OF_LOWEST * float(elastic.min()) if elastic.size else None


def solve_free(p: Problem, count: int, sigma: float | None, seed: int) -> Solution:
    """Eigenpairs on the free DOFs, choosing the shift when none is given.

    Raises
    ------
    ModelError
        ``K - sigma M`` singular, eigenvalues below a negative shift (``K`` not
        positive semi-definite), or Lanczos stopped (:mod:`cabdyn.fem.lanczos`).
    """
    n = p.n
    if n <= DENSE_LIMIT or count >= n - 1:
        solves = 1
        if sigma is not None and sigma > 0 and _below_shift(p, sigma) > 0:
            sigma = None  # dense shift-invert needs K - sigma M > 0: the lowest modes directly
        if sigma is None:
            sigma0 = default_shift(p.K, p.M)
            floor = max(p.user_lam, 1e-13 * abs(sigma0) / SHIFT_FACTOR)
            sigma = _refine_shift(_dense_modes(p, min(count + 6, n), sigma0)[0], sigma0, floor)
            solves = 2
        lam, x, below = _dense_modes(p, count, sigma)
        return Solution(lam, x, sigma, below, None, solves, DENSE)
    if sigma is not None:
        return _sparse_modes(p, count, sigma, seed)
    sigma0 = default_shift(p.K, p.M)
    # Eigenvalues below this are near-null (rigid, mechanism, or far below the
    # mesh's scale: 1e-13 of its typical eigenvalue is ~500 times rounding level).
    floor = max(p.user_lam, 1e-13 * abs(sigma0) / SHIFT_FACTOR)
    short = replace(p, limits=replace(
        p.limits, max_iterations=min(p.limits.max_iterations, FIRST_RESTARTS)))
    try:
        first = _sparse_modes(short, count, sigma0, seed)
    except NoConvergence:
        # the default shift can lie far below the lowest modes (a very thin plate: the
        # rotational DOFs inflate diag K / diag M), where Lanczos separates them badly
        new = _estimated_shift(p, count, sigma0, floor)
        if new is None:
            raise
        return replace(_sparse_modes(p, count, new, seed), solves=2)
    elastic = first.lam[first.lam > floor]
    new = _refine_shift(first.lam, first.sigma, floor)
    if elastic.size in (0, first.lam.size) or 1 / 3 < new / first.sigma < 3.0:
        return first  # no near-null space to swamp the elastic modes, or a good shift already
    first.factor.release()
    return replace(_sparse_modes(p, count, new, seed), solves=2)
