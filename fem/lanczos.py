"""One shift-invert Lanczos run (ARPACK) with an iteration limit, a time limit and progress.

ARPACK's reverse-communication loop runs in Python (``scipy.sparse.linalg.eigsh``),
calling the shift-inverted operator once per Lanczos step; the operator given
here counts those calls, reports them through a
:data:`cabdyn.core.progress.Progress` callback once the solve has run for
:data:`PROGRESS_AFTER_S` seconds, and stops the run at the wall-time limit.
Non-convergence within the iteration limit and the time limit are
:class:`cabdyn.core.errors.ModelError` with what was reached.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from cabdyn.core.errors import ModelError
from cabdyn.core.progress import Progress
from cabdyn.fem.linalg import Solve

#: Progress is reported only for solves running longer than this [s].
PROGRESS_AFTER_S = 2.0


@dataclass(frozen=True)
class SolveLimits:
    """Limits of the eigen-solve.

    Attributes
    ----------
    max_iterations : int
        Implicit restarts of the Lanczos iteration (ARPACK ``maxiter``).
    time_limit_s : float or None [s]
        Wall time from the start of :func:`cabdyn.fem.modal.solve_modes`
        (factorisations included, checked between Lanczos steps); ``None``: none.
    """

    max_iterations: int = 1000
    time_limit_s: float | None = 600.0


class Steps:
    """Lanczos steps taken by all the runs of one solve (progress counts them in turn)."""

    def __init__(self) -> None:
        self.count = 0


class Stop(Exception):
    """Raised from inside the operator to end a Lanczos run at the time limit."""


class Monitor:
    """The shift-inverted operator, counting the vectors it is applied to (Lanczos steps;
    a block of ``b`` right-hand sides counts ``b``) against the limits."""

    def __init__(self, solve: Solve, limits: SolveLimits, start: float,
                 progress: Progress | None, budget: int, steps: Steps) -> None:
        self.solve, self.limits, self.start = solve, limits, start
        self.progress, self.steps, self.calls = progress, steps, 0
        self.total = steps.count + budget

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def __call__(self, b: np.ndarray) -> np.ndarray:
        elapsed = self.elapsed()
        limit = self.limits.time_limit_s
        if limit is not None and elapsed > limit:
            raise Stop
        columns = 1 if b.ndim == 1 else b.shape[1]
        self.calls += columns
        self.steps.count += columns
        if self.progress is not None and elapsed > PROGRESS_AFTER_S:
            self.progress(self.steps.count, self.total, "eigen-solve: Lanczos steps")
        return self.solve(b)


def time_limit_error(limits: SolveLimits, calls: int, count: int, n: int,
                     sigma: float) -> ModelError:
    """The error of a Lanczos run stopped at its time limit."""
    return ModelError(
        f"eigen-solve stopped at its time limit of {limits.time_limit_s:g} s "
        f"([modes] time_limit_s) after {calls} Lanczos steps for {count} modes "
        f"of {n} unknowns (shift {sigma:.4g} rad^2/s^2); raise the limit or ask for "
        "fewer modes, and check the model's units (a mesh in mm makes the solve slow)")


def no_convergence_message(found: int, count: int, limits: SolveLimits, monitor: Monitor,
                           n: int, sigma: float, method: str = "ARPACK") -> str:
    """The text of :class:`NoConvergence`."""
    return (f"eigen-solve did not converge: {method} found {found} of {count} "
            f"modes within {limits.max_iterations} restarts ([modes] max_iterations; "
            f"{monitor.calls} Lanczos steps, {monitor.elapsed():.1f} s, {n} unknowns, shift "
            f"{sigma:.4g} rad^2/s^2); raise the limit or ask for fewer modes, and check the "
            "model's units and for nearly unrestrained parts")


class NoConvergence(ModelError):
    """ARPACK stopped at its restart limit; ``found`` holds the eigenvalues it had."""

    def __init__(self, message: str, found: np.ndarray) -> None:
        super().__init__(message)
        self.found = np.asarray(found, dtype=float).real


def lanczos_modes(
    K: sp.csr_matrix, M: sp.csr_matrix, count: int, solve: Solve, sigma: float, *,
    limits: SolveLimits, start: float, progress: Progress | None = None, seed: int = 0,
    steps: Steps | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` eigenpairs of ``K x = lam M x`` nearest ``sigma``.

    Parameters
    ----------
    K, M : (n, n) sparse
    count : int
        ``count < n``.
    solve : callable
        ``(K - sigma M)^-1`` applied to a vector.
    sigma : float [rad^2/s^2]
    limits : SolveLimits
    start : float [s]
        ``time.monotonic()`` when the solve began (the time limit counts from it).
    progress : callable, optional
        ``progress(done, total, label)``: Lanczos steps of the whole solve
        (``steps``) against the most this run's iteration limit allows.
    seed : int
        Of the random start vector (a repeated solve uses another one).
    steps : Steps, optional
        The count of the whole solve, shared by its runs.

    Returns
    -------
    lam : (count,) float [rad^2/s^2]
    x : (n, count) float

    Raises
    ------
    ModelError
        ARPACK did not converge within ``limits.max_iterations`` restarts, or the
        time limit was reached.
    """
    n = K.shape[0]
    ncv = min(n, max(2 * count + 1, count + 20))
    monitor = Monitor(solve, limits, start, progress, limits.max_iterations * ncv,
                       steps or Steps())
    op = spla.LinearOperator((n, n), matvec=monitor, dtype=float)
    v0 = np.random.default_rng(seed).standard_normal(n)  # generic and reproducible start
    try:
        lam, x = spla.eigsh(K, k=count, M=M, sigma=sigma, which="LM", OPinv=op, v0=v0,
                            ncv=ncv, maxiter=limits.max_iterations)
    except Stop:
        raise time_limit_error(limits, monitor.calls, count, n, sigma) from None
    except spla.ArpackNoConvergence as exc:
        raise NoConvergence(
            no_convergence_message(len(exc.eigenvalues), count, limits, monitor, n, sigma),
            exc.eigenvalues) from None
    except spla.ArpackError as exc:
        raise ModelError(f"eigen-solve failed in ARPACK ({exc}) for {count} modes of {n} "
                         f"unknowns at shift {sigma:.4g} rad^2/s^2") from None
    return lam, x
