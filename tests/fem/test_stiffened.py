"""Modes of a stiffened pencil from the original modes and mount flexibility
(fem.stiffened), and the static Krylov blocks they are made from (fem.static.KrylovLoads).

The references are independent: dense solves and the dense eigenpairs of the stiffened
pencil itself (numpy / scipy.linalg), on the mounted spring chain of ``conftest.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from cabdyn.core.zero_modes import mode_scales
from cabdyn.fem.modal import solve_modes
from cabdyn.fem.static import KrylovLoads
from cabdyn.fem.stiffened import KRYLOV_DEPTH, RITZ_RTOL, stiffened_modes
from cabdyn.fem.sturm import stiffened_count

EPS = np.finfo(float).eps


def _original(mounted_chain, seed: int, depth: int = KRYLOV_DEPTH, count: int = 40):
    """The chain's structure and mounts, and the original solve with the Krylov blocks of
    the mount unit loads from its factor."""
    K_str, K_m, M, dofs, k = mounted_chain(seed=seed)
    K = K_str + K_m
    loads = np.zeros((K.shape[0], dofs.size))
    loads[dofs, np.arange(dofs.size)] = 1.0
    res = solve_modes(K, M, count, static_rhs=(KrylovLoads(loads, depth),))
    return K_str, K_m, M, dofs, k, loads, res


def _stiffened(mounted_chain, seed: int, scale: float, depth: int = KRYLOV_DEPTH,
               drop: int | None = None, count=None):
    K_str, K_m, M, dofs, k, _, res = _original(mounted_chain, seed, depth)
    krylov = res.static[0].x
    r = dofs.size
    use = np.flatnonzero(res.eigenvalues < res.sturm.checkpoint)
    counter = stiffened_count(scale, res.sturm.checkpoint, res.eigenvalues, res.shapes[dofs],
                              krylov[dofs, :r], k)
    if drop is not None:  # a basis without one of the modes (the count still knows it)
        use = np.delete(use, drop)
    K_s = sp.csr_matrix(scale * K_str + K_m)
    found, why = stiffened_modes(scale, K_s, M, res.eigenvalues[use], res.shapes[:, use],
                                 dofs, k, krylov, count or counter, 12)
    return found, why, K_s, M


def test_krylov_blocks_are_the_static_sequence(mounted_chain) -> None:
    K_str, K_m, M, dofs, _, loads, res = _original(mounted_chain, seed=1)
    K = (K_str + K_m).toarray()
    r = dofs.size
    x = res.static[0].x
    assert x.shape == (K.shape[0], KRYLOV_DEPTH * r) and res.static[0].converged
    # Y_1 = K^-1 E, Y_(j+1) = K^-1 M Y_j by dense solves: backward errors ~1e-16 and K's
    # condition ~1e6 here, so 1e-8 leaves room (as for K^-1 E alone)
    y = np.linalg.solve(K, loads)
    for j in range(KRYLOV_DEPTH):
        block = x[:, j * r:(j + 1) * r]
        np.testing.assert_allclose(block, y, rtol=1e-8, atol=1e-8 * np.abs(y).max())
        y = np.linalg.solve(K, M @ y)
    with pytest.raises(ValueError, match="depth"):
        KrylovLoads(loads, 0)


@pytest.mark.parametrize("scale", [1e2, 1e3, 1e4])
def test_mount_modes_lie_within_their_bounds(mounted_chain, scale) -> None:
    found, why, K_s, M = _stiffened(mounted_chain, seed=3, scale=scale)
    assert found is not None, why
    assert found.eigenvalues.size >= 6  # the six mount modes at least
    lam, X = sla.eigh(K_s.toarray(), M.toarray())
    m = found.eigenvalues.size
    ref, Xr = lam[:m], X[:, :m]
    # The dense eigenvalues carry their own rounding, a few eps |x|^T |K_s| |x| (the
    # bound's rounding term is eps times that scale): 100 of it is allowed beside the bound.
    slack = 100 * EPS * mode_scales(K_s, M, Xr) / ref
    theta = found.eigenvalues
    assert np.all(np.abs(theta / ref - 1.0) <= found.bounds + slack)
    assert np.all(theta >= ref * (1.0 - slack))  # Ritz values are upper bounds
    # the bounds are useful: at most the larger of RITZ_RTOL and 1e4 eps times the scale
    # (the mount modes' rounding level grows as S; at S = 1e4 it is ~1e-8 here)
    assert np.all(found.bounds <= np.maximum(RITZ_RTOL, 1e4 * EPS * found.scales / theta))
    mac = (np.einsum("ij,ij->j", found.shapes, M @ Xr)) ** 2
    assert np.all(mac >= 1.0 - 1e-6)  # sin^2 of the angle, below the eigenvalue bounds' root
    np.testing.assert_allclose(np.einsum("ij,ij->j", found.shapes, M @ found.shapes), 1.0,
                               rtol=1e-12)
    assert found.sturm.passed and found.sturm.below_checkpoint == m
    assert int(np.sum(lam < found.sturm.checkpoint)) == m  # the count is the dense one


def test_the_bound_is_the_true_residual_of_the_stiffened_operator(mounted_chain) -> None:
    # eta = |x - theta K_s^-1 M x|_M from a dense solve with K_s, against the Woodbury
    # evaluation from K^-1 (module docstring). On this chain both are at their rounding
    # floor, the data's relative accuracy (~1e-11) times S (measured: 1e-9..6e-9 at S = 1e2,
    # 8e-9..6e-8 at 1e3, the two within a factor 4 of each other), so what can be asserted
    # is that floor for both and the bound covering the dense residual.
    for scale in (1e2, 1e3):
        found, why, K_s, M = _stiffened(mounted_chain, seed=2, scale=scale)
        assert found is not None, why
        X, theta = found.shapes, found.eigenvalues
        e = X - theta * np.linalg.solve(K_s.toarray(), M @ X)
        eta = np.sqrt(np.einsum("ij,ij->j", e, M @ e))
        assert np.all(found.residuals <= 1e-10 * scale) and np.all(eta <= 1e-10 * scale)
        assert np.all(found.bounds >= np.maximum(found.residuals, eta))
        np.testing.assert_array_equal(
            found.bounds, np.maximum(found.residuals, EPS * found.scales / theta))


def _within_bounds(found, K_s, M) -> None:
    lam = sla.eigh(K_s.toarray(), M.toarray(), eigvals_only=True)[:found.eigenvalues.size]
    slack = 100 * EPS * found.scales / found.eigenvalues  # the dense solve's rounding
    assert np.all(np.abs(found.eigenvalues / lam - 1.0) <= found.bounds + slack)


def test_a_mode_the_basis_misses_is_caught_by_the_count(mounted_chain) -> None:
    # A count one above the Ritz values (as when a stiffened mode lies outside the basis):
    # no modes, the reason said.
    _, _, _, dofs, k, _, res = _original(mounted_chain, seed=3)
    counter = stiffened_count(1e3, res.sturm.checkpoint, res.eigenvalues, res.shapes[dofs],
                              res.static[0].x[dofs, :dofs.size], k)

    def one_more(tau):
        found = counter(tau)
        return None if found is None else found + 1

    found, why, *_ = _stiffened(mounted_chain, seed=3, scale=1e3, count=one_more)
    assert found is None and "misses a mode" in why
    # A basis without some of the original modes still gives modes within their bounds:
    # the flexibility blocks span what the stiffened mount modes need of them.
    for drop in (0, 2, 5):
        found, why, K_s, M = _stiffened(mounted_chain, seed=3, scale=1e3, drop=drop)
        assert found is not None, why
        _within_bounds(found, K_s, M)


def test_no_count_no_modes(mounted_chain) -> None:
    found, why, *_ = _stiffened(mounted_chain, seed=3, scale=1e3, count=lambda tau: None)
    assert found is None and "could not be decided" in why


def test_a_shorter_sequence_keeps_modes_within_their_bounds(mounted_chain) -> None:
    # depth 2: the basis is the modes and K^-1 E alone, K^-1 M K^-1 E gives the bound
    given = 0
    for scale in (1e1, 1e2, 1e3):
        found, why, K_s, M = _stiffened(mounted_chain, seed=3, scale=scale, depth=2)
        if found is None:
            assert "bound" in why or "count" in why
        else:
            _within_bounds(found, K_s, M)
            given += 1
    assert given >= 2  # measured: modes at all three scales (1 mode at S = 10, 6 above)
