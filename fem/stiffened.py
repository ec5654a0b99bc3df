"""The lowest modes of a stiffened cab from the modes and mount flexibility of the cab
as built, without a factorisation.

The stiff-cab limit multiplies the structure's stiffness by ``S`` and keeps the mounts:
``K_s = S (K - K_m) + K_m``, ``K_m = E k E^T`` acting on ``r`` unknowns.  Its mount modes
tend to rigid motions on the mounts, and a rigid motion ``R`` lies in the span of the
cab's own lowest modes ``Phi`` and of ``Y_1 = K^-1 E`` up to a remainder of relative size
``t / lambda_(k+1)`` (``t`` the eigenvalue over ``S``, ``lambda_(k+1)`` the first mode not
computed): ``K R = K_m R`` since the structure does not resist a rigid motion, and on
every mode ``j`` not computed ``phi_j^T M R = phi_j^T K_m R / lambda_j``, the same as
``phi_j^T M Y_1 k E^T R`` to that order.  The next block ``Y_2 = K^-1 M Y_1`` takes the
remainder one order further.  :func:`stiffened_modes` makes the Rayleigh-Ritz
approximation on ``V = [Phi, Y_1, Y_2]``: ``V^T K_s V`` from the modes' eigenvalues and
the mount rows (``Phi^T K Phi = Lambda``, ``K_m`` on ``r`` rows) and ``K_s`` times the
``2 r`` flexibility vectors, ``V^T M V = I`` after ``M``-orthonormalising them.

Each Ritz pair ``(theta, x)``, ``x^T M x = 1``, is then bounded without a factorisation.
With ``A = K_s`` and the ``M``-self-adjoint operator ``A^-1 M`` (eigenvalues
``1 / lambda``), some eigenvalue satisfies ``|theta / lambda - 1| <= eta``,

    eta = | x - theta A^-1 M x |_M,

and ``A^-1 M x`` is known exactly on ``V``: ``K^-1 M x`` is ``Phi Lambda^-1`` on the modes,
``Y_2`` on ``Y_1`` and ``Y_3 = K^-1 M Y_2`` on ``Y_2``, and ``A^-1 = (K - c E k E^T)^-1 / S``
(``c = 1 - 1 / S``) follows from ``K^-1`` by the Woodbury identity with ``K^-1 E = Y_1`` and
``E^T K^-1 E`` (the flexibility at the mounts).  A pair is kept when ``eta`` is at most
:data:`RITZ_RTOL` (the true residual the block Lanczos solver accepts,
:data:`cabdyn.fem.block_lanczos.TRUE_RTOL`, which is the same quantity for its operator)
or at most the pencil's own rounding level ``eps |x|^T |K_s| |x| / theta``: with the
structure ``S`` times stiffer a mount mode's eigenvalue is a small difference of large
element energies, so the assembled ``K_s`` fixes it only to that level (the
reason :func:`cabdyn.pipeline.stiff_limit_scale` lowers ``S`` on fine meshes), a
factorisation's solve included, and the bound, computed from data of relative accuracy
1e-11 through a Woodbury correction that grows as ``S``, is no better there either;
the kept pairs must have disjoint intervals, and the Sturm count of the stiffened pencil
at a checkpoint above them (:class:`cabdyn.fem.sturm.StiffenedCount`, no factorisation
either) must equal their number.  Then each interval holds one of the lowest eigenvalues
and none is missed; Ritz values are also upper bounds, eigenvalue by eigenvalue.  The
bound rests on ``Phi`` being eigenvectors and ``Y_j`` static solutions, each to its own
accuracy: the modes' Sturm-checked solve and the refinement's backward error (at most
:data:`cabdyn.fem.static.STATIC_BACKWARD`).

References
----------
.. [1] Parlett, B. N., *The Symmetric Eigenvalue Problem*, SIAM, 1998, ch. 11 (Rayleigh-
   Ritz approximations and their residual bounds) and sec. 15.9 (the generalised problem).
.. [2] Craig, R. R., Kurdila, A. J., *Fundamentals of Structural Dynamics*, 2nd ed., Wiley,
   2006, sec. 17.3 (residual flexibility: static modes beside normal modes in a basis).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from threadpoolctl import threadpool_limits

from cabdyn.core.zero_modes import mode_scales
from cabdyn.fem.sturm import GAP_RTOL, SturmCheck, stiffness_range

__all__ = ["KRYLOV_DEPTH", "RITZ_RTOL", "StiffenedModes", "stiffened_modes"]

#: Blocks of the static Krylov sequence the first solve makes for a stiff-cab limit:
#: ``Y_1`` and ``Y_2`` span the basis beside the modes, ``Y_3`` gives the bound.
KRYLOV_DEPTH = 3
#: Largest bound ``eta`` (module docstring) of a kept Ritz pair: the relative distance of
#: ``1 / theta`` to an eigenvalue's inverse, scaled by ``theta``.
RITZ_RTOL = 1e-9
#: Least ``M``-norm squared of a flexibility direction, relative to its vector's, once the
#: modes are taken out of it, for it to join the basis: a remainder of 1e-8 of the vector
#: after two Gram-Schmidt passes against the modes (which leave ~1e-15) is known to 1e-7
#: relative; ``V^T M V`` is formed as it is, not taken to be ``I``, so what rounding left
#: between the weak directions and the modes does not bias the Ritz values.
BASIS_RTOL = 1e-16
#: Candidate checkpoints tried above the kept pairs (geometric, up to the next Ritz value).
CHECKPOINTS = 12


@dataclass(frozen=True, eq=False)
class StiffenedModes:
    """Modes of the stiffened pencil from the reduced basis (module docstring).

    Attributes
    ----------
    eigenvalues : (m,) float [rad^2/s^2]
        Ascending Ritz values (upper bounds, eigenvalue by eigenvalue).
    shapes : (n, m) float
        ``M``-normalised, on the numbering of the modes given.
    bounds : (m,) float
        ``max(eta, eps s / theta)``: some eigenvalue lies in ``theta / (1 +- bound)``,
        ``s`` the mode's rounding scale ``|x|^T |K_s| |x|`` (the rounding level of the
        stiffened pencil itself, which limits a factorisation's solve as well).
    residuals : (m,) float
        ``eta`` itself, before the rounding level is taken into the bound.
    scales : (m,) float [rad^2/s^2]
        That rounding scale (:func:`cabdyn.core.zero_modes.mode_scales`).
    sturm : SturmCheck
        The count of the stiffened pencil at the checkpoint above them.
    basis : int
        Vectors of the Rayleigh-Ritz basis (modes plus flexibility vectors kept).
    """

    eigenvalues: np.ndarray
    shapes: np.ndarray
    bounds: np.ndarray
    residuals: np.ndarray
    scales: np.ndarray
    sturm: SturmCheck
    basis: int


def _orthonormal(Z0: np.ndarray, Phi: np.ndarray, M: sp.spmatrix
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Q = Z0 C + Phi D``, ``M``-orthonormal and ``M``-orthogonal to ``Phi``: ``(Q, C, D)``.

    Two passes of Gram-Schmidt against ``Phi`` (the second takes out what rounding left),
    then the symmetric orthonormalisation of the rest, dropping directions whose
    ``M``-norm squared is below :data:`BASIS_RTOL` of their vectors' (already in the span).
    """
    norms = np.sqrt(np.einsum("ij,ij->j", Z0, np.asarray(M @ Z0)))
    unit = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 0.0)
    Z = Z0 * unit  # each column of unit M-norm: the cut-off below is relative to it
    D = np.zeros((Phi.shape[1], Z0.shape[1]))
    for _ in range(2):
        H = Phi.T @ np.asarray(M @ Z)
        Z -= Phi @ H
        D -= H
    G = Z.T @ np.asarray(M @ Z)
    w, U = np.linalg.eigh(0.5 * (G + G.T))
    keep = w > BASIS_RTOL
    C = U[:, keep] / np.sqrt(w[keep])
    return Z @ C, unit[:, None] * C, D @ C


def stiffened_modes(scale: float, K_stiffened: sp.spmatrix, M: sp.spmatrix,
                    lam: np.ndarray, Phi: np.ndarray, dofs: np.ndarray, k: np.ndarray,
                    krylov: np.ndarray, count: Callable[[float], int | None], wanted: int
                    ) -> tuple[StiffenedModes | None, str]:
    """The lowest modes of the stiffened pencil ``(K_stiffened, M)`` (module docstring).

    Parameters
    ----------
    scale : float
        ``S`` (> 1).
    K_stiffened : (n, n) sparse
        ``S (K - K_m) + K_m``.
    M : (n, n) sparse
    lam : (p,) float [rad^2/s^2]
        The original pencil's eigenvalues, all of them below its Sturm checkpoint
        (positive: a cab on its mounts).
    Phi : (n, p) float
        Their ``M``-normalised modes.
    dofs : (r,) int
        The unknowns ``K_m`` acts on (``E``).
    k : (r, r) float
        ``K_m`` there.
    krylov : (n, d r) float
        ``[Y_1 | ... | Y_d]``, ``d >= 2`` (:data:`KRYLOV_DEPTH`), ``Y_1 = K^-1 E``,
        ``Y_(j+1) = K^-1 M Y_j``: the first ``d - 1`` blocks join the basis, the last
        gives the bound.
    count : callable
        ``count(tau)``: eigenvalues of the stiffened pencil below ``tau``, or ``None``
        when it cannot tell (:class:`cabdyn.fem.sturm.StiffenedCount`).
    wanted : int
        Modes wanted; fewer are returned when the rest do not meet :data:`RITZ_RTOL`.

    Returns
    -------
    (StiffenedModes or None, str)
        The modes, or ``None`` and why they could not be given (the caller then solves
        the stiffened pencil itself).
    """
    # The products are thin (n x ~100 by ~100 x 2 r): on one BLAS thread, since with two
    # on a loaded 2-core machine every call waits for the second one (178 908 DOF at load
    # 3.3: 11.6 s against 0.56 s).
    with threadpool_limits(1, user_api="blas"):
        return _stiffened_modes(scale, K_stiffened, M, lam, Phi, dofs, k, krylov, count,
                                wanted)


def _stiffened_modes(scale: float, K_stiffened: sp.spmatrix, M: sp.spmatrix,
                     lam: np.ndarray, Phi: np.ndarray, dofs: np.ndarray, k: np.ndarray,
                     krylov: np.ndarray, count: Callable[[float], int | None], wanted: int
                     ) -> tuple[StiffenedModes | None, str]:
    S = float(scale)
    r = len(dofs)
    lam = np.asarray(lam, dtype=float)
    depth = krylov.shape[1] // r if r else 0
    if not (S > 1.0 and r > 0 and depth >= 2 and np.all(lam > 0)):
        return None, "no stiffening, no mounts, fewer than two flexibility blocks or a zero mode"
    inner = krylov[:, :(depth - 1) * r]  # the basis' blocks; the last one gives the bound
    Y1 = krylov[:, :r]
    k = 0.5 * (np.asarray(k, dtype=float) + np.asarray(k, dtype=float).T)
    Q, C, D = _orthonormal(inner, Phi, M)
    # V^T K_s V with V = [Phi, Q]: K_s = S K - (S - 1) E k E^T and Phi^T K Phi = Lambda.
    Pd = Phi[dofs]
    KQ = np.asarray(K_stiffened @ Q)
    A = np.block([[S * np.diag(lam) - (S - 1.0) * (Pd.T @ k @ Pd), Phi.T @ KQ],
                  [KQ.T @ Phi, Q.T @ KQ]])
    # V^T M V: I but for what rounding left between the weakest directions and the modes
    MQ = np.asarray(M @ Q)
    B = np.block([[np.eye(Phi.shape[1]), Phi.T @ MQ], [MQ.T @ Phi, Q.T @ MQ]])
    theta, Z = sla.eigh(0.5 * (A + A.T), 0.5 * (B + B.T))
    basis = A.shape[0]
    m = min(int(wanted) + 1, basis)
    theta, Z = theta[:m], Z[:, :m]
    if not theta[0] > 0:
        return None, f"a Ritz value {theta[0]:.3g} is not positive"
    p = Phi.shape[1]
    a, b = Z[:p], Z[p:]
    # x = Phi a + Q b = Phi (a + D b) + [Y_1 ... Y_(d-1)] C b, and K^-1 M maps Y_j to Y_(j+1)
    a_full, cb = a + D @ b, C @ b
    X = Phi @ a + Q @ b
    W, d = stiffness_range(k)
    G = np.diag(1.0 / ((1.0 - 1.0 / S) * d)) - W.T @ Y1[dofs] @ W
    G = 0.5 * (G + G.T)
    if not np.all(np.linalg.eigvalsh(G) > 0):
        return None, "the flexibility at the mounts does not give a definite stiffened pencil"
    # K^-1 M x, then A^-1 M x by Woodbury, then eta = |x - theta A^-1 M x|_M.
    w = Phi @ (a_full / lam[:, None]) + krylov[:, r:depth * r] @ cb
    w += Y1 @ (W @ np.linalg.solve(G, W.T @ w[dofs]))
    e = X - (theta / S) * w
    eta = np.sqrt(np.abs(np.einsum("ij,ij->j", e, np.asarray(M @ e))))
    scales = mode_scales(K_stiffened, M, X)
    rounding = np.finfo(float).eps * scales / theta
    bound = np.maximum(eta, rounding)
    ok = (eta <= np.maximum(RITZ_RTOL, rounding)) & (bound < 0.5)  # 0.5: an interval
    kept = int(np.argmin(ok)) if not ok.all() else m
    kept = min(kept, int(wanted))
    if kept == 0:
        return None, (f"the lowest Ritz pair's bound is {eta[0]:.3g}, above {RITZ_RTOL:g} "
                      f"and its rounding level {rounding[0]:.3g}")
    lo, hi = theta[:kept] / (1.0 + bound[:kept]), theta[:kept] / (1.0 - bound[:kept])
    if np.any(lo[1:] <= hi[:-1]):
        return None, "the intervals of two Ritz values overlap (a cluster)"
    tau, below = _checkpoint(theta, hi[-1], kept, count)
    if tau is None:
        return None, "the stiffened pencil's count could not be decided above the Ritz values"
    check = SturmCheck(tau, below, kept, 0, 1)
    if not check.passed:
        return None, (f"{below} eigenvalues below {tau:.6g} rad^2/s^2 by the count, "
                      f"{kept} Ritz values: the basis misses a mode")
    found = StiffenedModes(theta[:kept], X[:, :kept], bound[:kept], eta[:kept],
                           scales[:kept], check, basis)
    return found, (f"{kept} modes from a basis of {basis} vectors, bounds up to "
                   f"{bound[:kept].max():.2g}")


def _checkpoint(theta: np.ndarray, top: float, kept: int,
                count: Callable[[float], int | None]) -> tuple[float | None, int]:
    """The lowest point above ``top`` (the highest kept pair's interval) and below the
    next Ritz value at which ``count`` decides, and its count."""
    start = top * (1.0 + 2.0 * GAP_RTOL)
    end = theta[kept] * (1.0 - GAP_RTOL) if theta.size > kept else 4.0 * start
    if not end > start:
        return None, 0
    for tau in np.geomspace(start, end, CHECKPOINTS):
        below = count(float(tau))
        if below is not None:
            return float(tau), int(below)
    return None, 0
