"""Probes of the eigen-solver shared by the solver tests of several folders."""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import numpy as np
import pytest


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
