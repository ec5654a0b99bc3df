"""Block shift-invert Lanczos (fem/block_lanczos.py) against closed forms and dense LAPACK."""

from __future__ import annotations

import time

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

import cabdyn.fem.block_lanczos as bl
import cabdyn.fem.shift_invert as si
from cabdyn.core.errors import ModelError
from cabdyn.fem.lanczos import NoConvergence, SolveLimits, lanczos_modes
from cabdyn.fem.linalg import factorize
from cabdyn.fem.modal import solve_modes


def _laplacian(m: int) -> sp.csr_matrix:
    """Fixed-fixed chain of ``m`` unit springs between ``m`` unit masses."""
    return sp.diags([-np.ones(m - 1), 2 * np.ones(m), -np.ones(m - 1)], [-1, 0, 1],
                    format="csr")


def _chain_eigenvalues(m: int) -> np.ndarray:
    """``4 sin^2(j pi / (2 (m + 1)))``, j = 1..m: the fixed-fixed chain's eigenvalues."""
    return 4 * np.sin(np.arange(1, m + 1) * np.pi / (2 * (m + 1))) ** 2


def _membrane(m: int, k: float = 1e4) -> tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray]:
    """Square ``m x m`` grid of masses and springs, fixed edges: ``K = k (L x I + I x L)``.

    Its eigenvalues ``k (mu_i + mu_j)`` (``mu`` of the chain) come in equal pairs for
    ``i != j``: a clustered spectrum with exactly repeated eigenvalues.
    """
    L = _laplacian(m)
    eye = sp.identity(m, format="csr")
    K = k * (sp.kron(L, eye) + sp.kron(eye, L)).tocsr()
    mu = _chain_eigenvalues(m)
    exact = np.sort((k * (mu[:, None] + mu[None, :])).ravel())
    return K, sp.identity(m * m, format="csr"), exact


def _gap_after(exact: np.ndarray, count: int) -> int:
    """The least ``c >= count`` with ``exact[c]`` clear of ``exact[c - 1]`` (a whole cluster)."""
    while exact[count] <= exact[count - 1] * (1 + 1e-6):
        count += 1
    return count


def _run(K, M, count, sigma=-1.0, block=4, basis=None, limits=None, seed=0):
    with factorize((K - sigma * M).tocsc()) as factor:
        lam, x = bl.block_modes(K, M, count, factor, sigma, limits=limits or SolveLimits(),
                                start=time.monotonic(), block=block, basis=basis, seed=seed)
    order = np.argsort(lam)
    return lam[order], x[:, order]


def _residuals(K, M, lam, x) -> np.ndarray:
    Kx, Mx = K @ x, M @ x
    return (np.linalg.norm(Kx - Mx * lam, axis=0)
            / (np.linalg.norm(Kx, axis=0) + np.abs(lam) * np.linalg.norm(Mx, axis=0)))


def _subspace_distance(x: np.ndarray, y: np.ndarray, M: sp.spmatrix) -> float:
    """Sine of the largest principal angle between span(x) and span(y) in the M inner
    product: the M-norm of the part of span(x) outside span(y) (accurate for small
    angles, unlike ``sqrt(1 - cos^2)``)."""
    def orth(a):
        c = np.linalg.cholesky(a.T @ (M @ a))
        return np.linalg.solve(c, a.T).T

    qx, qy = orth(x), orth(y)
    r = qx - qy @ (qy.T @ (M @ qx))
    return float(np.sqrt(np.linalg.eigvalsh(r.T @ (M @ r)).max()))


@pytest.mark.parametrize("block", [1, 4, 8])
def test_clustered_membrane_matches_closed_form(block: int) -> None:
    K, M, exact = _membrane(24)
    count = _gap_after(exact, 40)
    lam, x = _run(K, M, count, block=block)
    # both are double-precision solves of a problem with cond(K - sigma M) ~ 1e3:
    # the eigenvalues agree with the closed form to ~1e-13; 1e-10 leaves room
    np.testing.assert_allclose(lam, exact[:count], rtol=1e-10)
    assert _residuals(K, M, lam, x).max() < 1e-12  # a few hundred eps
    np.testing.assert_allclose(x.T @ (M @ x), np.eye(count), atol=1e-10)
    # each repeated pair: the computed vectors span the eigenspace of the dense solve
    _, dense_x = sla.eigh(K.toarray(), subset_by_index=[0, count - 1])
    start = 0
    while start < count:
        stop = start + 1
        while stop < count and exact[stop] - exact[start] < 1e-9 * exact[start]:
            stop += 1
        assert _subspace_distance(x[:, start:stop], dense_x[:, start:stop], M) < 1e-8
        start = stop


def test_plate_like_pencil_matches_dense_and_arpack() -> None:
    rng = np.random.default_rng(4)
    m = 20
    K, _, _ = _membrane(m)
    K = (K + sp.diags(rng.uniform(0, 50, m * m))).tocsr()  # split the pairs
    M = sp.diags(rng.uniform(0.5, 2.0, m * m), format="csr")
    count = 30
    lam, x = _run(K, M, count, block=4)
    ref = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)[:count]
    np.testing.assert_allclose(lam, ref, rtol=1e-10)
    with factorize((K + M).tocsc()) as factor:
        la, xa = lanczos_modes(K, M, count, factor, -1.0, limits=SolveLimits(),
                               start=time.monotonic())
    order = np.argsort(la)
    la, xa = la[order], xa[:, order]
    np.testing.assert_allclose(lam, la, rtol=1e-10)
    gaps = np.diff(ref) / ref[1:]
    assert gaps.min() > 1e-4  # well separated: the MAC compares single modes
    mac = (np.einsum("ij,ij->j", x, M @ xa) ** 2
           / np.einsum("ij,ij->j", x, M @ x) / np.einsum("ij,ij->j", xa, M @ xa))
    assert mac.min() > 1 - 1e-8
    # the refined Ritz vectors are no worse than ARPACK's (same rounding floor; 2x slack)
    assert _residuals(K, M, lam, x).max() <= 2 * _residuals(K, M, la, xa).max()


def test_block_losing_rank_completes_with_random_vectors() -> None:
    # 30 identical uncoupled chains of 8 masses: every eigenvalue 30 times.  A block of
    # 4 vectors spans a Krylov space of at most 4 x 8 vectors, which holds only 4 copies
    # of each eigenvalue: the block loses rank there and the lost columns are replaced
    chains, m = 30, 8
    K = sp.kron(sp.identity(chains), 1e3 * _laplacian(m), format="csr")
    M = sp.identity(chains * m, format="csr")
    exact = np.repeat(1e3 * _chain_eigenvalues(m), chains)
    count = 2 * chains  # the two lowest eigenvalues, 30 copies each
    lam, x = _run(K, M, count, block=4, basis=120)
    assert bl.STATS["lost"] > 0
    np.testing.assert_allclose(lam, exact[:count], rtol=1e-10)
    np.testing.assert_allclose(x.T @ (M @ x), np.eye(count), atol=1e-10)
    assert _residuals(K, M, lam, x).max() < 1e-12


def test_orthonormalise_rank_deficient_block() -> None:
    rng = np.random.default_rng(5)
    n = 300
    M = sp.diags(rng.uniform(0.5, 2.0, n), format="csr")
    V0 = rng.standard_normal((n, 10))
    _, _, V, _ = bl.orthonormalise(V0.copy(), V0[:, :0], M, rng)
    a = rng.standard_normal((n, 2))
    W = np.column_stack([a[:, 0], a[:, 0], V @ rng.standard_normal(10), np.zeros(n),
                         a[:, 1]])  # a repeated column, one in span(V), a zero one
    C, B, Q, MQ = bl.orthonormalise(W.copy(), V, M, rng)
    np.testing.assert_allclose(V @ C + Q @ B, W, atol=1e-12 * np.abs(W).max())
    np.testing.assert_allclose(Q.T @ (M @ Q), np.eye(5), atol=1e-13)
    assert np.abs(V.T @ (M @ Q)).max() < 1e-13
    np.testing.assert_allclose(MQ, M @ Q, atol=1e-13)
    assert np.linalg.matrix_rank(B, tol=1e-10) == 2  # the two independent directions


def test_time_limit_is_a_model_error() -> None:
    K, M, _ = _membrane(20)
    limits = SolveLimits(time_limit_s=0.0)  # passed before the first block solve
    with pytest.raises(ModelError, match="time limit of 0 s"):
        _run(K, M, 20, limits=limits)


def test_restart_limit_is_no_convergence() -> None:
    K, M, _ = _membrane(20)
    # a basis of 48 vectors cannot hold 36 converged pairs without restarting
    with pytest.raises(NoConvergence, match=r"block Lanczos found .* of 36 modes within 0"):
        _run(K, M, 36, block=4, basis=48, limits=SolveLimits(max_iterations=0))


def _forced(monkeypatch) -> None:
    monkeypatch.setattr(bl, "FORCE", True)
    monkeypatch.setattr(bl, "BLOCK_SIZE", 4)


def test_solve_modes_with_the_block_method_matches_arpack(monkeypatch) -> None:
    rng = np.random.default_rng(6)
    K, _, _ = _membrane(24)
    K = (K + sp.diags(rng.uniform(0, 20, 24 * 24))).tocsr()
    M = sp.diags(rng.uniform(0.5, 2.0, 24 * 24), format="csr")
    arpack = solve_modes(K, M, 25)
    calls = []
    real = si.block_modes
    monkeypatch.setattr(si, "block_modes", lambda *a, **k: calls.append(1) or real(*a, **k))
    _forced(monkeypatch)
    block = solve_modes(K, M, 25)
    assert calls  # the block method did run
    # both solve at the same shift to ~1e-13; 1e-10 relative leaves room
    np.testing.assert_allclose(block.frequencies_hz, arpack.frequencies_hz, rtol=1e-10)
    mac = np.einsum("ij,ij->j", block.shapes, M @ arpack.shapes) ** 2
    assert mac.min() > 1 - 1e-8  # mass-normalised shapes
    assert block.sturm.passed and block.sturm.below_checkpoint == arpack.sturm.below_checkpoint
    assert block.method == si.BLOCK and arpack.method == si.ARPACK  # each says how it was made


def test_sturm_check_catches_a_mode_the_block_method_missed(monkeypatch) -> None:
    K, M, exact = _membrane(22)
    real = si.block_modes
    made = []

    def lossy(*args, **kwargs):  # loses the lowest pair, as a solve that missed it would
        lam, x = real(*args, **kwargs)
        made.append(lam.size)
        keep = np.argsort(lam)[1:]
        return lam[keep], x[:, keep]

    monkeypatch.setattr(si, "block_modes", lossy)
    _forced(monkeypatch)
    count = _gap_after(exact, 20)
    res = solve_modes(K, M, count)
    assert made and res.sturm.passed and res.sturm.solves > len(made)  # repaired
    assert res.method.startswith(si.BLOCK) and "deflated run(s) of ARPACK" in res.method
    np.testing.assert_allclose(res.eigenvalues, exact[:count], rtol=1e-10)


def test_breakdown_falls_back_to_arpack(monkeypatch) -> None:
    K, M, exact = _membrane(22)

    def broken(*args, **kwargs):
        raise bl.Breakdown("test")

    monkeypatch.setattr(si, "block_modes", broken)
    _forced(monkeypatch)
    res = solve_modes(K, M, 20)
    np.testing.assert_allclose(res.eigenvalues, exact[:20], rtol=1e-10)
    # the fallback is said, with the block method's reason
    assert res.method == f"{si.ARPACK}, after the block method broke down (test)"


def test_use_block_thresholds(monkeypatch) -> None:
    monkeypatch.setattr(bl, "FORCE", None)
    assert bl.use_block(bl.MIN_UNKNOWNS, bl.MIN_MODES)
    assert not bl.use_block(bl.MIN_UNKNOWNS, bl.MIN_MODES - 1)
    assert not bl.use_block(bl.MIN_UNKNOWNS - 1, bl.MIN_MODES)
    monkeypatch.setattr(bl, "FORCE", True)
    assert not bl.use_block(50, 40)  # no room for a basis: ARPACK even when forced
