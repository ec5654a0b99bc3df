"""Sparse factorisation backends for shift-invert eigensolvers.

:func:`factorize` returns a solver for ``A x = b`` with ``A`` sparse symmetric;
the backend is chosen once: MKL PARDISO (``pypardiso``) when importable, else
scipy's SuperLU.  Set ``CABDYN_SOLVER=superlu`` to force the pure-scipy path.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

Solve = Callable[[np.ndarray], np.ndarray]


def available_backends() -> tuple[str, ...]:
    """Names of the factorisation backends usable here, preferred first."""
    names = []
    try:
        import pypardiso  # noqa: F401

        names.append("pardiso")
    except ImportError:  # pragma: no cover - depends on the platform
        pass
    names.append("superlu")
    return tuple(names)


def default_backend() -> str:
    """The backend :func:`factorize` uses when none is named."""
    forced = os.environ.get("CABDYN_SOLVER", "").strip().lower()
    backends = available_backends()
    if forced:
        if forced not in backends:
            raise ValueError(f"CABDYN_SOLVER={forced!r} is not available; have {backends}")
        return forced
    return backends[0]


def factorize(a: sp.spmatrix | sp.sparray, backend: str | None = None) -> Solve:
    """Factorise sparse ``a`` once and return ``solve(b)``.

    Parameters
    ----------
    a : (n, n) sparse matrix
        Square, nonsingular (symmetric in every use within cabdyn).
    backend : {"pardiso", "superlu"}, optional
        Defaults to :func:`default_backend`.

    Returns
    -------
    solve : callable
        ``solve(b)`` for ``b`` of shape ``(n,)`` or ``(n, k)``.
    """
    backend = backend or default_backend()
    a = sp.csr_matrix(a)
    if backend == "pardiso":
        import pypardiso

        solver = pypardiso.PyPardisoSolver()
        solver.set_matrix_type(11)  # real nonsymmetric storage: robust for indefinite shifts
        solver.factorize(a)

        def solve(b: np.ndarray) -> np.ndarray:
            return solver.solve(a, np.ascontiguousarray(b, dtype=float))

        return solve
    if backend == "superlu":
        lu = spla.splu(sp.csc_matrix(a))
        return lu.solve
    raise ValueError(f"unknown factorisation backend {backend!r}")
