"""Block shift-invert Lanczos with thick restart, for many modes of large pencils.

The operator is ``OP = (K - sigma M)^-1 M``, self-adjoint in the ``M`` inner product;
its eigenvalues ``theta = 1 / (lam - sigma)`` of largest magnitude are the
eigenvalues ``lam`` of ``K x = lam M x`` nearest the shift.  Each step applies
``OP`` to a block of ``b`` vectors with one multi-right-hand-side solve (BLAS-3 in
the factor's triangular solves) and orthogonalises the new block against the whole
basis with matrix-matrix products, where ARPACK (:mod:`cabdyn.fem.lanczos`) makes one
single-vector solve and matrix-vector products per step.

Iteration
---------
The basis ``V`` (``n x m``, ``V^T M V = I``) satisfies the Krylov-Schur relation
``OP V = V H + Q E`` with ``H`` symmetric, ``Q`` the next block (``M``-orthonormal,
``M``-orthogonal to ``V``) and ``E`` its ``b x m`` coupling.  A block step takes
``W = OP Q``, subtracts the couplings known by symmetry (``V E^T``) and ``Q (M Q)^T W``
(the Lanczos step), then orthogonalises against the whole basis by block classical
Gram-Schmidt, one pass and more while a pass shrinks a column by more than the DGKS
factor 0.717 (:func:`orthonormalise`; with ``FULL_PASSES = 2`` two full passes
replace the Lanczos step: twice the cost, the same results), and orthonormalises the
block in itself (SVQB).  Once the basis holds more vectors than modes are wanted, the
Ritz pairs of ``H`` are computed after every block; a Ritz pair ``(theta, V s)`` is
converged when its Ritz estimate ``|E s|`` is at most ``eps * max(eps^(2/3), |theta|)``
(``eps`` the double-precision rounding unit): the test ARPACK applies with ``tol = 0``
(``dsconv``), here on the ``M``-norm of the block residual.  When the basis is full,
converged wanted pairs are locked (their coupling, at most that bound, is set to zero:
they stay in the basis, fixed, and new vectors are still orthogonalised against them);
the other wanted ones and as many more are kept (thick restart) and the iteration goes
on from ``Q``.

The returned vectors get one step of inverse iteration, ``x <- OP x / theta`` (block
solves of :data:`REFINE_BLOCK` vectors): it removes the rounding the basis leaves in
them (measured: residuals of the original pencil 3-4 times ARPACK's without it, at
its level or below with it), and ``|x - OP x / theta|_M`` is the operator's true
residual, checked against :data:`TRUE_RTOL` (the Ritz estimate only predicts it).
This takes the place of ARPACK's purification (``dseupd``, shift-invert mode), which
adds the last Lanczos block instead of solving.

A block that loses rank (an invariant subspace reached, repeated eigenvalues with
more copies than the block has vectors) is completed with random vectors
orthogonalised against the basis; their coupling is zero, so the Krylov relation
holds to rounding and the iteration goes on in the rest of the space.

References
----------
Grimes, R. G., Lewis, J. G., Simon, H. D., "A shifted block Lanczos algorithm for
solving sparse symmetric generalized eigenproblems", SIAM J. Matrix Anal. Appl. 15
(1994) 228-272.
Stewart, G. W., "A Krylov-Schur algorithm for large eigenproblems", SIAM J. Matrix
Anal. Appl. 23 (2001) 601-614.
Stathopoulos, A., Wu, K., "A block orthogonalization procedure with constant
synchronization requirements", SIAM J. Sci. Comput. 23 (2002) 2165-2182 (SVQB).
Ericsson, T., Ruhe, A., "The spectral transformation Lanczos method for the numerical
solution of large sparse generalized symmetric eigenproblems", Math. Comp. 35 (1980)
1251-1268 (purification).
Daniel, J. W., Gragg, W. B., Kaufman, L., Stewart, G. W., "Reorthogonalization and stable
algorithms for updating the Gram-Schmidt QR factorization", Math. Comp. 30 (1976)
772-795.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from cabdyn.core.progress import Progress
from cabdyn.fem.lanczos import (
    Monitor,
    NoConvergence,
    SolveLimits,
    Steps,
    Stop,
    no_convergence_message,
    time_limit_error,
)
from cabdyn.fem.linalg import Solve

#: Vectors per block (right-hand sides of one solve).
BLOCK_SIZE = 8
#: The block method is used for at least this many modes (else ARPACK).
MIN_MODES = 80
#: ... and at least this many unknowns.
MIN_UNKNOWNS = 100_000
#: ``True``/``False`` forces the block method on/off whatever the size (tests); ``None``
#: uses :data:`MIN_MODES` and :data:`MIN_UNKNOWNS`.
FORCE: bool | None = None

EPS = float(np.finfo(float).eps)
#: A column of a block whose contribution to the block being orthonormalised is below
#: this fraction of the block's largest column is dropped (replaced by a random one):
#: that is a perturbation of the Krylov relation of at most this relative size.
RANK_RTOL = 1e-13
#: The scaled Gram matrix of an orthonormalised block must have its least eigenvalue at
#: least this, else the block is orthonormalised once more (the SVQB step amplified
#: its remaining components along the basis by up to ``1 / sqrt`` of it).
GRAM_MIN = 1e-2
#: Another Gram-Schmidt pass follows one that shrank a column below this fraction of
#: its norm (DGKS; ARPACK's ``dgetv0``/``dsaitr`` use the same 0.717).
DGKS = 0.717
#: Passes of Gram-Schmidt against the whole basis after the Lanczos step (which takes
#: out the known couplings, :func:`block_modes`); :data:`DGKS` may add more.
FULL_PASSES = 1
#: Orthonormalisation rounds at most (projections and SVQB); beyond: a breakdown.
MAX_ROUNDS = 8
#: Right-hand sides per solve of the final refinement step.
REFINE_BLOCK = 32
#: Largest true residual ``|OP x / theta - x|_M`` (``|x|_M = 1``) of a returned Ritz
#: vector before the refinement: ARPACK's test bounds its Ritz estimate by ``eps``; the
#: true one adds the rounding of the basis (measured 1e-14 .. 1e-12).
TRUE_RTOL = 1e-9
#: Rows of the basis rotated at a time by a restart (bounds the temporary array).
ROW_CHUNK = 1 << 15


STATS: dict = {}
"""Counters of the last :func:`block_modes` run (solves, restarts, orthonormalisation
rounds, lost columns), for benchmarks."""


class Breakdown(RuntimeError):
    """The block could not be orthonormalised (the caller falls back to ARPACK)."""


def use_block(n: int, count: int) -> bool:
    """Whether :func:`cabdyn.fem.shift_invert` takes the block method for ``count`` modes of
    ``n`` unknowns (:data:`FORCE`, else :data:`MIN_MODES` and :data:`MIN_UNKNOWNS`)."""
    if n < count + 4 * BLOCK_SIZE:
        return False  # too little room for the basis
    if FORCE is not None:
        return FORCE
    return count >= MIN_MODES and n >= MIN_UNKNOWNS


def _gram(Q: np.ndarray, MQ: np.ndarray) -> np.ndarray:
    G = Q.T @ MQ
    return 0.5 * (G + G.T)


def orthonormalise(W: np.ndarray, V: np.ndarray, M: sp.spmatrix,
                   rng: np.random.Generator, min_passes: int = 2, scale: float | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``W = V C + Q B``: ``Q`` ``M``-orthonormal and ``M``-orthogonal to ``V``.

    Block classical Gram-Schmidt against ``V`` (``min_passes`` passes, then more while
    a pass shrinks a column by more than :data:`DGKS`: the criterion of Daniel, Gragg,
    Kaufman and Stewart), then SVQB within the block; a block whose scaled Gram matrix
    had an eigenvalue below :data:`GRAM_MIN` goes through one more pass and SVQB.  A
    column whose part of ``W`` is at most :data:`RANK_RTOL` times ``scale`` is lost:
    replaced by a random vector, with a zero row in ``B``.

    Parameters
    ----------
    W : (n, b) float
        Overwritten (it becomes ``Q``).
    V : (n, j) float
        ``M``-orthonormal basis (``j`` may be 0).
    M : (n, n) sparse
    rng : Generator
        For the random columns that replace lost ones.
    min_passes : int
        Projections against ``V`` before the first SVQB.
    scale : float, optional
        The size of the block the lost columns are measured against (default: the
        largest ``M``-norm of a column of ``W``).

    Returns
    -------
    C : (j, b), B : (b, b), Q : (n, b), MQ : (n, b)
        ``B`` has a zero row for each column that replaced a lost one.

    Raises
    ------
    Breakdown
        No orthonormal block within :data:`MAX_ROUNDS` rounds.
    """
    n, b = W.shape
    j = V.shape[1]
    Q = W
    MQ = np.asarray(M @ Q)
    norm = np.sqrt(np.clip(np.einsum("ij,ij->j", Q, MQ), 0.0, None))
    if scale is None:
        scale = float(norm.max(initial=0.0))
    C = np.zeros((j, b))
    B = np.eye(b)
    passes = min_passes if j else 0
    fresh = np.zeros(b, dtype=bool)  # random columns that replaced lost ones
    for _ in range(MAX_ROUNDS):
        STATS["rounds"] = STATS.get("rounds", 0) + 1
        done, shrunk = 0, False
        while j and (done < passes or (done < passes + 2 and shrunk)):
            Ck = V.T @ MQ
            Q -= V @ Ck
            C += Ck @ B
            MQ = np.asarray(M @ Q)
            new = np.sqrt(np.clip(np.einsum("ij,ij->j", Q, MQ), 0.0, None))
            shrunk = bool(np.any(new < DGKS * norm))
            norm, done = new, done + 1
        STATS["passes"] = STATS.get("passes", 0) + done
        lost = ~fresh & (norm * np.linalg.norm(B, axis=1) <= RANK_RTOL * scale)
        if lost.any():
            STATS["lost"] = STATS.get("lost", 0) + int(lost.sum())
            B[lost] = 0.0
            fresh |= lost
            Q[:, lost] = rng.standard_normal((n, int(lost.sum())))
            MQ[:, lost] = M @ Q[:, lost]
            norm[lost] = np.sqrt(np.einsum("ij,ij->j", Q[:, lost], MQ[:, lost]))
            passes = 2
            continue
        if not np.all(norm > 0.0):
            break
        G = _gram(Q, MQ)
        theta, U = np.linalg.eigh(G / np.outer(norm, norm))
        floor = max(float(theta[-1]) * EPS * EPS, np.finfo(float).tiny)
        theta = np.maximum(theta, floor)
        T = (U / np.sqrt(theta)) / norm[:, None]  # Q T is M-orthonormal
        Q = Q @ T
        MQ = MQ @ T
        B = (np.sqrt(theta)[:, None] * U.T * norm[None, :]) @ B  # T^-1 B
        if theta[0] >= GRAM_MIN:
            return C, B, Q, MQ
        norm = np.ones(b)
        passes = 1  # the SVQB step amplified what was left along V
    raise Breakdown(f"a block of {b} vectors could not be orthonormalised against {j}")


def _rotate(V: np.ndarray, lo: int, hi: int, S: np.ndarray) -> None:
    """``V[:, lo:lo+p] = V[:, lo:hi] @ S`` in place, by row chunks."""
    p = S.shape[1]
    for r in range(0, V.shape[0], ROW_CHUNK):
        rows = slice(r, r + ROW_CHUNK)
        V[rows, lo:lo + p] = V[rows, lo:hi] @ S


def basis_size(count: int, block: int) -> int:
    """Basis vectors before a restart: 2.5 times the modes (ARPACK's ``ncv`` is twice), a
    whole number of blocks, at least four blocks beyond the modes."""
    m = max(-(-5 * count // 2), count + 4 * block)
    return -(-m // block) * block


def block_modes(
    K: sp.csr_matrix, M: sp.csr_matrix, count: int, solve: Solve, sigma: float, *,
    limits: SolveLimits, start: float, progress: Progress | None = None, seed: int = 0,
    steps: Steps | None = None, block: int | None = None, basis: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` eigenpairs of ``K x = lam M x`` nearest ``sigma`` (module docstring).

    Parameters and errors as :func:`cabdyn.fem.lanczos.lanczos_modes`; ``solve`` must
    accept ``(n, b)`` right-hand sides.  ``block`` (default :data:`BLOCK_SIZE`) and
    ``basis`` (default :func:`basis_size`) set the block and the basis size.
    ``limits.max_iterations`` bounds the restarts.

    Raises
    ------
    NoConvergence
        Not converged within ``limits.max_iterations`` restarts.
    ModelError
        The time limit was reached.
    Breakdown
        A block could not be orthonormalised (rounding gone wrong: fall back to ARPACK).
    """
    n = K.shape[0]
    b = int(block or BLOCK_SIZE)
    m_max = int(basis or basis_size(count, b))
    if m_max + b > n or count + b > m_max:
        raise ValueError(f"basis of {m_max} + {b} vectors for {count} modes of {n} unknowns")
    keep_max = min(m_max - b, count + max(b, (m_max - count) // 2))
    monitor = Monitor(solve, limits, start, progress, limits.max_iterations * m_max,
                      steps or Steps())
    rng = np.random.default_rng(seed)
    STATS.clear()
    V = np.empty((n, m_max + b), order="F")
    H = np.zeros((m_max + b, m_max + b))
    _, _, Q, MQ = orthonormalise(rng.standard_normal((n, b)), V[:, :0], M, rng)
    V[:, :b] = Q
    MQ_last = MQ  # M times the last block of the basis (the next solve's right-hand sides)
    j, locked, restarts = 0, 0, 0  # basis V[:, :j], next block V[:, j:j+b]
    op_norm = 0.0  # largest Rayleigh quotient met: a lower bound of |OP|_M
    try:
        while True:
            while True:
                W = monitor(MQ_last)
                C, Bk, Q, MQ_last, op_norm = _lanczos_step(W, V, H, j, b, M, MQ_last, rng,
                                                           op_norm)
                H[:j + b, j:j + b] = C
                j += b
                H[j:j + b, :j] = 0.0
                H[j:j + b, j - b:j] = Bk
                V[:, j:j + b] = Q
                if j < count + b and j + b <= m_max:
                    continue  # too few vectors for the wanted pairs yet
                theta, S, est = _ritz(H, locked, j, b)
                lock_theta = np.diag(H)[:locked]
                done = _converged(theta, est)
                wanted = _wanted(lock_theta, theta, count)
                STATS.setdefault("history", []).append(
                    (monitor.calls, locked + int(done[wanted].sum())))
                if np.all(done[wanted]):
                    STATS["restarts"], STATS["solves"] = restarts, monitor.calls
                    mu, x = _ritz_vectors(V, locked, j, theta, S, lock_theta, count)
                    del V, H
                    return sigma + 1.0 / mu, _refine(x, mu, monitor, M)
                if j + b > m_max:
                    break
            restarts += 1
            STATS["restarts"], STATS["solves"] = restarts, monitor.calls
            if restarts > limits.max_iterations:
                found = np.concatenate([lock_theta, theta[done]])
                raise NoConvergence(
                    no_convergence_message(int(min(found.size, count)), count, limits,
                                           monitor, n, sigma, "block Lanczos"),
                    sigma + 1.0 / found)
            j, locked = _restart(V, H, locked, j, b, theta, S, done, wanted, keep_max)
    except Stop:
        raise time_limit_error(limits, monitor.calls, count, n, sigma) from None


def _lanczos_step(W: np.ndarray, V: np.ndarray, H: np.ndarray, j: int, b: int,
                  M: sp.spmatrix, MQ: np.ndarray, rng: np.random.Generator, scale: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """``W = OP Q`` (``Q = V[:, j:j+b]``) orthonormalised against ``V[:, :j+b]``.

    The Lanczos step first: ``V[:, :j]^T M W = E^T`` by symmetry (``E = H[j:j+b, :j]``,
    nonzero on the last block, or on the kept Ritz vectors after a restart) and
    ``A = (M Q)^T W``; then :data:`FULL_PASSES` of Gram-Schmidt against the whole basis
    take out what rounding left (:func:`orthonormalise`).
    """
    # the size lost columns are measured against: |OP|_M, bounded from below by the
    # largest Rayleigh quotient |q^T M OP q| met so far
    scale = max(scale, float(np.max(np.abs(np.einsum("ij,ij->j", W, MQ)))))
    E = H[j:j + b, :j]
    nz = np.flatnonzero(np.any(E != 0.0, axis=0))
    lo = int(nz[0]) if nz.size else j
    C0 = np.zeros((j + b, b))
    if FULL_PASSES < 2:
        C0[lo:j] = E[:, lo:j].T
        W -= V[:, lo:j] @ C0[lo:j]
        C0[j:] = MQ.T @ W
        W -= V[:, j:j + b] @ C0[j:]
    C, Bk, Q, MQn = orthonormalise(W, V[:, :j + b], M, rng, max(FULL_PASSES, 1),
                                   scale=max(scale, np.finfo(float).tiny))
    return C + C0, Bk, Q, MQn, scale


def _ritz(H: np.ndarray, locked: int, j: int, b: int
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ritz values, vectors and estimates ``|E s|`` of the active part ``H[locked:j]``."""
    A = H[locked:j, locked:j]
    theta, S = sla.eigh(0.5 * (A + A.T))
    est = np.linalg.norm(H[j:j + b, locked:j] @ S, axis=0)
    return theta, S, est


def _converged(theta: np.ndarray, est: np.ndarray) -> np.ndarray:
    """ARPACK's test (``dsconv`` with ``tol = eps``)."""
    return est <= EPS * np.maximum(EPS ** (2 / 3), np.abs(theta))


def _wanted(lock_theta: np.ndarray, theta: np.ndarray, count: int) -> np.ndarray:
    """Indices into the active ``theta`` that are among the ``count`` largest
    magnitudes of all (locked and active)."""
    allt = np.concatenate([np.abs(lock_theta), np.abs(theta)])
    top = np.argsort(-allt, kind="stable")[:count]
    return np.sort(top[top >= lock_theta.size] - lock_theta.size)


def _restart(V: np.ndarray, H: np.ndarray, locked: int, j: int, b: int, theta: np.ndarray,
             S: np.ndarray, done: np.ndarray, wanted: np.ndarray, keep_max: int
             ) -> tuple[int, int]:
    """Thick restart: lock the converged wanted pairs, keep the largest others."""
    by_size = np.argsort(-np.abs(theta), kind="stable")
    is_wanted = np.zeros(theta.size, dtype=bool)
    is_wanted[wanted] = True
    new_lock = by_size[done[by_size] & is_wanted[by_size]]
    rest = by_size[~(done[by_size] & is_wanted[by_size])]
    room = max(keep_max - locked - new_lock.size, b)
    keep = np.concatenate([new_lock, rest[:room]])
    p = keep.size
    if locked + p + b > V.shape[1] - b:
        raise Breakdown(f"no room left in a basis of {V.shape[1] - b} vectors after locking "
                        f"{locked + new_lock.size}")
    _rotate(V, locked, j, S[:, keep])
    E = H[j:j + b, locked:j] @ S[:, keep]
    E[:, :new_lock.size] = 0.0  # converged: coupling at most eps |theta|
    V[:, locked + p:locked + p + b] = V[:, j:j + b]
    size = locked + p
    H[locked:, :] = 0.0
    H[:, locked:] = 0.0
    H[np.arange(locked, size), np.arange(locked, size)] = theta[keep]
    H[size:size + b, locked:size] = E
    H[locked:size, size:size + b] = E.T
    return size, locked + new_lock.size


def _ritz_vectors(V: np.ndarray, locked: int, j: int, theta: np.ndarray, S: np.ndarray,
                  lock_theta: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` Ritz pairs of largest ``|theta|``: ``(theta, V s)``."""
    allt = np.concatenate([lock_theta, theta])
    top = np.argsort(-np.abs(allt), kind="stable")[:count]
    x = np.empty((V.shape[0], top.size))
    lk = top[top < locked]
    act = top[top >= locked] - locked
    x[:, :lk.size] = V[:, lk]
    Sa = S[:, act]
    for r in range(0, V.shape[0], ROW_CHUNK):
        rows = slice(r, r + ROW_CHUNK)
        x[rows, lk.size:] = V[rows, locked:j] @ Sa
    return np.concatenate([lock_theta[lk], theta[act]]), x


def _refine(x: np.ndarray, theta: np.ndarray, op: Monitor, M: sp.spmatrix) -> np.ndarray:
    """``x <- OP x / theta`` in place, checking the true residual of each pair.

    With ``x_hat = OP x / theta``, ``K x_hat - lam M x_hat = (lam - sigma) M (x - x_hat)``
    exactly (up to the solve's rounding): the step is one inverse iteration that removes
    the rounding the basis left in ``x`` (a ``K``-amplified residual) and ``|x - x_hat|_M``
    is the operator's true residual, which the Ritz estimate only predicts.

    Raises
    ------
    Breakdown
        A residual above :data:`TRUE_RTOL` (the Ritz estimate was wrong).
    """
    worst = 0.0
    for c in range(0, x.shape[1], REFINE_BLOCK):
        cols = slice(c, c + REFINE_BLOCK)
        mx = np.asarray(M @ x[:, cols])
        xh = op(mx) / theta[cols]
        mxh = np.asarray(M @ xh)
        dx = x[:, cols] - xh
        eta = np.sqrt(np.abs(np.einsum("ij,ij->j", dx, mx - mxh))
                      / np.einsum("ij,ij->j", xh, mxh))
        worst = max(worst, float(eta.max(initial=0.0)))
        x[:, cols] = xh
    STATS["true_residual"] = worst
    if not worst <= TRUE_RTOL:
        raise Breakdown(f"a Ritz vector's true residual is {worst:.3g} (M-norm, relative), "
                        f"above {TRUE_RTOL:g}")
    return x
