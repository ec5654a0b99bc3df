"""Static solutions ``K^-1 B`` from the eigen-solve's factor of ``K - sigma M``.

The residual (static) correction of a modal superposition needs ``K^-1 B`` for the
few load cases ``B`` of the base inputs (:mod:`cabdyn.fem.response`).  The modal
solve (:func:`cabdyn.fem.modal.solve_modes`) has factorised ``F = K - sigma M``
(``sigma`` small and negative) and found the lowest modes ``Phi``
(``Phi^T M Phi = I``, eigenvalues ``Lambda``); iterative refinement with the
preconditioner

    P = F^-1 + Phi D Phi^T,   D = Lambda^-1 - (Lambda - sigma)^-1

gives ``K^-1 B`` without a factorisation of ``K``: ``P`` is ``K^-1`` exactly on the
computed modes, and on every other mode ``j`` the error of one step
``y <- y + P (B - K y)`` is multiplied by ``-sigma / (lambda_j - sigma)``, at most
``|sigma| / (lambda_(k+1) - sigma)`` (``lambda_(k+1)`` the lowest mode not computed):
about 1e-3 on the BR-400 cab (``sigma = -153``, the 61st mode near 100 Hz).  Without
the modal term the factor would be ``|sigma| / (lambda_1 - sigma)``, 0.4 on the same
cab.

The refinement stops when the normwise backward error of every column
(:func:`backward_error`) is at most :data:`STATIC_TARGET`, when its corrections stop
shrinking (by half a step: the rounding floor, or too slow a contraction) or after
:data:`MAX_REFINEMENT_STEPS` steps.  It has converged when that backward error is at
most :data:`STATIC_BACKWARD`; otherwise the solution is returned marked not converged.
Its user checks it again on its own system (:mod:`cabdyn.fem.response`: the backward
error at most ``STATIC_CHECK``) and factorises ``K`` itself, with a note, when it fails.
Measured on the BR-400 cab as shipped (60 modes): 2 steps, backward error 6.3e-17 (a
Cholesky factor of ``K``: 4e-17), ``a_v`` at the seat 2.9e-13 from that of the direct
solution.

References
----------
.. [1] Higham, N. J., *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM,
   2002, ch. 12 (iterative refinement).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cabdyn.fem.linalg import Factor, FactorizationError, factorize

#: Backward error (:func:`backward_error`) at which the refinement stops: about what a
#: Cholesky factor of ``K`` leaves (4e-17 on the BR-400 cab), with room for rounding.
STATIC_TARGET = 1e-15
#: Largest normwise backward error (:func:`backward_error`) of a converged solution:
#: a hundred times what a backward-stable solve leaves.
STATIC_BACKWARD = 1e-14
#: Refinement steps at most (each: one solve with the factor for all columns).
MAX_REFINEMENT_STEPS = 12


@dataclass(frozen=True, eq=False)
class StaticSolution:
    """``K^-1 B`` and how it was obtained.

    Attributes
    ----------
    x : (n, r) float
        The solution.
    steps : int
        Refinement steps taken (0: a direct solve with a factor of ``K``).
    change : float
        Largest relative correction of a column in the last step.
    residual : float
        Largest normwise backward error of a column (:func:`backward_error`).
    converged : bool
        ``residual <= STATIC_BACKWARD`` (the direct solve: always).
    method : str
        ``"refined"`` (the eigen-solve's factor) or ``"direct"``.
    """

    x: np.ndarray
    steps: int
    change: float
    residual: float
    converged: bool
    method: str

    def describe(self) -> str:
        """One line: how it was solved and how far it converged."""
        if self.method == "direct":
            return f"factor of K (backward error {self.residual:.2g})"
        state = "converged" if self.converged else "did not converge"
        return (f"iterative refinement with the eigen-solve's factor of K - sigma M {state} "
                f"in {self.steps} steps (last relative correction {self.change:.2g}, "
                f"backward error {self.residual:.2g})")


def _column_ratio(num: np.ndarray, den: np.ndarray) -> float:
    """Largest ``|num_j| / |den_j|`` over the columns with ``den_j != 0``."""
    a, b = np.linalg.norm(num, axis=0), np.linalg.norm(den, axis=0)
    return float(np.max(np.divide(a, b, out=np.zeros_like(a), where=b > 0), initial=0.0))


def _backward(r: np.ndarray, norm: float, x: np.ndarray, B: np.ndarray) -> float:
    num = np.abs(r).max(axis=0, initial=0.0)
    den = norm * np.abs(x).max(axis=0, initial=0.0) + np.abs(B).max(axis=0, initial=0.0)
    return float(np.max(np.divide(num, den, out=np.zeros_like(num), where=den > 0),
                        initial=0.0))


def backward_error(K: sp.spmatrix, x: np.ndarray, B: np.ndarray) -> float:
    """Largest normwise backward error of a column of ``K x = B``:
    ``|B_j - K x_j|_inf / (|K|_inf |x_j|_inf + |B_j|_inf)`` (0 for a zero column).

    A backward-stable solve leaves a few ``eps``, independent of ``cond(K)``; the relative
    residual ``|B_j - K x_j| / |B_j|`` grows with the condition (1e-10 on the BR-400 cab).
    """
    B = np.asarray(B, dtype=float).reshape(K.shape[0], -1)
    x = np.asarray(x).reshape(B.shape)
    norm = float(abs(K).sum(axis=1).max()) if K.nnz else 0.0
    return _backward(B - K @ x, norm, x, B)


def refined_static(K: sp.spmatrix, factor: Factor, sigma: float, lam: np.ndarray,
                   modes: np.ndarray, B: np.ndarray, *, target: float = STATIC_TARGET,
                   max_steps: int = MAX_REFINEMENT_STEPS) -> StaticSolution:
    """``K^-1 B`` by iterative refinement with ``factor`` of ``K - sigma M`` (module
    docstring).

    Parameters
    ----------
    K : (n, n) sparse
    factor : Factor
        Of ``K - sigma M``.
    sigma : float [rad^2/s^2]
    lam : (k,) float [rad^2/s^2]
        Eigenvalues of computed modes (only positive ones are used).
    modes : (n, k) float
        Their shapes, M-orthonormal (as ARPACK returns them).
    B : (n, r) float
    """
    B = np.asarray(B, dtype=float).reshape(K.shape[0], -1)
    use = lam > 0
    lam_u, phi = lam[use], modes[:, use]
    d = 1.0 / lam_u - 1.0 / (lam_u - sigma)

    def precondition(r: np.ndarray) -> np.ndarray:
        return np.asarray(factor(r)).reshape(r.shape) + phi @ (d[:, None] * (phi.T @ r))

    y = precondition(B)
    change, steps = np.inf, 0
    norm = float(abs(K).sum(axis=1).max()) if K.nnz else 0.0
    while True:
        r = B - K @ y
        error = _backward(r, norm, y, B)
        if error <= target or steps >= max_steps:
            break
        dy = precondition(r)
        y += dy
        steps += 1
        last, change = change, _column_ratio(dy, y)
        if change > 0.5 * last:  # no longer contracting: the rounding floor, or too slow
            error = _backward(B - K @ y, norm, y, B)
            break
    return StaticSolution(y, steps, float(change), error, error <= STATIC_BACKWARD, "refined")


@dataclass(frozen=True, eq=False)
class KrylovLoads:
    """Loads ``B`` whose static solution is wanted together with the next blocks of the
    sequence ``Y_1 = K^-1 B``, ``Y_(j+1) = K^-1 M Y_j`` (a block Krylov space of
    ``K^-1 M``), ``depth`` blocks in all, each solved as a static load of its own.

    Given in a modal solve's ``static_rhs`` (:func:`cabdyn.fem.modal.solve_modes`), its
    solution is one :class:`StaticSolution` with the blocks side by side,
    ``x = [Y_1 | ... | Y_depth]``; the stiff-cab limit takes its modes from them
    (:mod:`cabdyn.fem.stiffened`).

    Attributes
    ----------
    loads : (n, r) float
    depth : int
        Blocks wanted (at least 1: ``K^-1 B`` alone).
    """

    loads: np.ndarray
    depth: int = 1

    def __post_init__(self) -> None:
        if int(self.depth) < 1:
            raise ValueError(f"KrylovLoads depth: expected at least 1, found {self.depth}")

    def rows(self, idx: np.ndarray) -> KrylovLoads:
        """The same loads on the unknowns ``idx``."""
        return KrylovLoads(np.asarray(self.loads, dtype=float)[idx], int(self.depth))


#: A load block of a modal solve's ``static_rhs``: an array or :class:`KrylovLoads`.
Loads = np.ndarray | KrylovLoads


def loads_on(block: np.ndarray | KrylovLoads, idx: np.ndarray) -> np.ndarray | KrylovLoads:
    """A load block (an array or :class:`KrylovLoads`) on the unknowns ``idx``."""
    if isinstance(block, KrylovLoads):
        return block.rows(idx)
    return np.asarray(block, dtype=float)[idx]


def static_block(block: np.ndarray | KrylovLoads, M: sp.spmatrix,
                 solve: Callable[[np.ndarray], StaticSolution | None]
                 ) -> StaticSolution | None:
    """The static solution of one load block with ``solve`` (``B -> K^-1 B``).

    An array is solved once; :class:`KrylovLoads` block after block, each with the mass
    times the one before as its load, and returned side by side (the largest backward
    error and correction, the steps added up, converged when every block is).  ``None``
    when ``solve`` answers ``None`` (a singular ``K``).
    """
    if not isinstance(block, KrylovLoads):
        return solve(block)
    parts, B = [], np.asarray(block.loads, dtype=float)
    for _ in range(int(block.depth)):
        part = solve(B)
        if part is None:
            return None
        parts.append(part)
        B = np.asarray(M @ part.x)
    return StaticSolution(np.hstack([p.x for p in parts]), sum(p.steps for p in parts),
                          max(p.change for p in parts), max(p.residual for p in parts),
                          all(p.converged for p in parts), parts[0].method)


def static_direct(K: sp.spmatrix, B: np.ndarray, backend: str | None = None
                  ) -> StaticSolution | None:
    """``K^-1 B`` with a factor of ``K``; ``None`` when ``K`` is singular."""
    B = np.asarray(B, dtype=float).reshape(K.shape[0], -1)
    try:
        with factorize(K, backend=backend) as solve:
            x = np.asarray(solve(B)).reshape(B.shape)
    except FactorizationError:
        return None
    return StaticSolution(x, 0, 0.0, backward_error(K, x, B), True, "direct")
