"""K^-1 B from the eigen-solve's factor of K - sigma M (iterative refinement)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from cabdyn.fem.linalg import factorize
from cabdyn.fem.modal import solve_modes
from cabdyn.fem.static import STATIC_BACKWARD, backward_error, refined_static


def _clamped_chain(n: int = 600, seed: int = 0) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Chain of n masses (more than the dense limit) on n + 1 springs of random
    stiffness, both ends clamped."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(1e5, 1e6, n + 1)
    K = sp.diags([-k[1:-1], k[:-1] + k[1:], -k[1:-1]], [-1, 0, 1], format="csr")
    M = sp.diags(rng.uniform(0.5, 2.0, n), format="csr")
    return K, M


def test_solve_modes_returns_the_static_solution_of_its_factor() -> None:
    # The solve's K^-1 B (refined with its own factor of K - sigma M and its modes) against
    # a dense solve of K: both backward stable, cond(K) ~ 1e5 here, so 1e-9 relative bounds
    # the forward error of either.
    K, M = _clamped_chain()
    B = np.random.default_rng(1).standard_normal((600, 4))
    res = solve_modes(K, M, 20, static_rhs=B)
    ref = np.linalg.solve(K.toarray(), B)
    st = res.static
    assert st.method == "refined" and st.converged and 1 <= st.steps <= 6
    assert st.residual <= STATIC_BACKWARD
    np.testing.assert_allclose(st.x, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_static_solution_is_zero_on_fixed_dofs_and_solves_the_rest() -> None:
    K, M = _clamped_chain(seed=2)
    fixed = np.array([0, 300, 599])
    free = np.setdiff1d(np.arange(600), fixed)
    B = np.random.default_rng(3).standard_normal((600, 2))
    res = solve_modes(K, M, 10, fixed=fixed, static_rhs=B)
    ref = np.linalg.solve(K[free][:, free].toarray(), B[free])
    assert np.all(res.static.x[fixed] == 0.0)
    np.testing.assert_allclose(res.static.x[free], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_refinement_without_the_modes_contracts_by_sigma_over_lambda_and_says_so() -> None:
    # Without the modal term each step multiplies the error along mode j by
    # -sigma / (lambda_j - sigma): at sigma = -100 lambda_1 that is 0.99 for the lowest
    # modes, so the refinement stalls and reports itself not converged.
    K, M = _clamped_chain(seed=4)
    lam1 = np.linalg.eigvalsh(np.linalg.solve(np.sqrt(M.toarray()),
                                              np.linalg.solve(np.sqrt(M.toarray()),
                                                              K.toarray()).T))[0]
    sigma = -100.0 * lam1
    B = np.random.default_rng(5).standard_normal((600, 1))
    with factorize(K - sigma * M) as factor:
        stalled = refined_static(K, factor, sigma, np.zeros(0), np.zeros((600, 0)), B)
        assert not stalled.converged and stalled.residual > STATIC_BACKWARD
        assert "did not converge" in stalled.describe()
        # the same factor with the 20 lowest modes: the slow directions are exact
        res = solve_modes(K, M, 20)
        phi = res.shapes
        good = refined_static(K, factor, sigma, res.eigenvalues, phi, B)
    assert good.converged
    np.testing.assert_allclose(good.x, np.linalg.solve(K.toarray(), B), rtol=1e-9)


def test_backward_error_is_that_of_the_definition() -> None:
    K = sp.csr_matrix(np.array([[2.0, -1.0], [-1.0, 2.0]]))
    x = np.array([[1.0], [1.0 + 1e-3]])
    B = np.array([[1.0], [1.0]])
    # r = B - K x = (1e-3, -2e-3); |K|_inf = 3, |x|_inf = 1.001, |B|_inf = 1
    assert backward_error(K, x, B) == pytest.approx(2e-3 / (3 * 1.001 + 1), rel=1e-12)
