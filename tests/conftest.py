"""Probes of the eigen-solver and a model shared by the solver tests of several folders."""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import numpy as np
import pytest
import scipy.sparse as sp


@pytest.fixture
def counting_factorisations(monkeypatch) -> Callable[[], list[float]]:
    """``counting_factorisations()``: from then on, the checkpoints at which
    ``solve_modes`` factorises ``K - tau M`` to count, in order (the returned list)."""

    def start() -> list[float]:
        import cabdyn.fem.modal as modal

        taus: list[float] = []
        real = modal.eigenvalues_below
        monkeypatch.setattr(modal, "eigenvalues_below",
                            lambda p, tau: (taus.append(tau), real(p, tau))[1])
        return taus

    return start


@pytest.fixture
def lose_lowest(monkeypatch) -> Callable[..., list[int]]:
    """``lose_lowest(module, ..., calls=None)``: make ``lanczos_modes`` of each module lose
    its lowest eigenpair (the first ``calls`` runs over all of them, or always), as a
    Lanczos run that missed a mode would; returns the list of the runs' mode counts."""

    def patch(*modules: ModuleType, calls: int | None = None) -> list[int]:
        made: list[int] = []
        for module in modules:
            def lossy(*args, _real=module.lanczos_modes, **kwargs):
                lam, x = _real(*args, **kwargs)
                made.append(lam.size)
                if calls is None or len(made) <= calls:
                    keep = np.argsort(lam)[1:]
                    return lam[keep], x[:, keep]
                return lam, x

            monkeypatch.setattr(module, "lanczos_modes", lossy)
        return made

    return patch


@pytest.fixture
def mounted_chain() -> Callable[..., tuple]:
    """``mounted_chain(n_nodes=120, seed=0)``: a free spring chain of 6-DOF nodes (the
    structure; its null space the six constant vectors, as a free cab's rigid motions) on
    grounded springs at three nodes (the mounts, rank 14 of 720), random lumped masses:
    ``K_str, K_m, M, dofs, k`` (``K_m = E k E^T`` on the unknowns ``dofs``)."""

    def build(n_nodes: int = 120, seed: int = 0) -> tuple:
        rng = np.random.default_rng(seed)
        lap = sp.diags([-np.ones(n_nodes - 1), np.r_[1.0, 2 * np.ones(n_nodes - 2), 1.0],
                        -np.ones(n_nodes - 1)], [-1, 0, 1])
        K_str = sp.kron(lap, sp.diags(rng.uniform(1e5, 1e7, 6)), format="csr")
        dofs = np.r_[6 * 0 + np.arange(6), 6 * (n_nodes // 2) + np.arange(3),
                     6 * (n_nodes - 1) + np.arange(5)]
        a = rng.standard_normal((dofs.size, dofs.size))
        k = a @ a.T * 1e3 / dofs.size + np.diag(rng.uniform(1e2, 1e3, dofs.size))
        n = K_str.shape[0]
        E = sp.csr_matrix((np.ones(dofs.size), (dofs, np.arange(dofs.size))),
                          shape=(n, dofs.size))
        K_m = sp.csr_matrix(E @ sp.csr_matrix(k) @ E.T)
        M = sp.diags(rng.uniform(0.5, 2.0, n), format="csr")
        return K_str, K_m, M, dofs, k

    return build
