"""One free-DOF problem (cabdyn.fem.pencil.free_pencil) for a Sturm count and the solve after it."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from cabdyn.fem import pencil as pencil_module
from cabdyn.fem.modal import solve_modes, sturm_count
from cabdyn.fem.pencil import Pencil, free_pencil


def _chain(n: int, k: float = 4.0e5, m: float = 2.0):
    """Fixed-fixed chain of ``n`` equal masses ``m`` on springs ``k``, plus one DOF with
    neither (eliminated) and one fixed: omega_j = 2 sqrt(k / m) sin(j pi / (2 (n + 1)))."""
    lap = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    K = sp.block_diag([k * lap, sp.csr_matrix((1, 1)), sp.eye(1) * k], format="csr")
    M = sp.block_diag([m * sp.eye(n), sp.csr_matrix((1, 1)), sp.eye(1) * m], format="csr")
    j = np.arange(1, n + 1)
    return K, M, np.array([n + 1]), 2 * np.sqrt(k / m) * np.sin(j * np.pi / (2 * (n + 1)))


def test_count_and_solve_share_one_problem_and_give_the_same_results(monkeypatch):
    n = 900  # above the dense limit: factorisations of K - s M on the pencil's pattern
    K, M, fixed, omega = _chain(n)
    f = omega / (2 * np.pi)
    at = 0.5 * (f[13] + f[14])  # in a gap of the closed form: 14 below
    plain_count = sturm_count(K, M, at, fixed)
    plain = solve_modes(K, M, 12, fixed, known_below=plain_count)
    built = []
    real = Pencil._build
    monkeypatch.setattr(Pencil, "_build", lambda self: (built.append(self), real(self))[1])
    made = free_pencil(K, M, fixed)
    count = sturm_count(K, M, at, fixed, pencil=made)
    res = solve_modes(K, M, 12, fixed, known_below=count, pencil=made)
    assert count == plain_count and count[1] == 14
    assert built == [made.pencil]  # one upper-triangular pattern, built by the count
    # the same matrices and the same arithmetic: bitwise the same modes
    np.testing.assert_array_equal(res.eigenvalues, plain.eigenvalues)
    np.testing.assert_array_equal(res.shapes, plain.shapes)
    assert res.sturm == plain.sturm
    # and they are the chain's (both solvers backward stable: 1e-8 is the solve's tolerance)
    np.testing.assert_allclose(res.frequencies_hz, f[:12], rtol=1e-8)
    assert made.free.sum() == n  # the empty DOF and the fixed one are not kept
    assert not made.free[n] and not made.free[n + 1]


def test_a_pencil_of_other_matrices_is_refused():
    K, M, fixed, _ = _chain(50)
    made = free_pencil(K, M, fixed)
    with pytest.raises(ValueError, match="made of other matrices"):
        solve_modes(K.copy(), M, 4, fixed, pencil=made)  # equal values, another matrix
    with pytest.raises(ValueError, match="made of other matrices"):
        sturm_count(K, M, 1.0, np.array([0]), pencil=made)
    # fixed given another way (a mask of the same DOFs) is the same problem
    mask = np.zeros(K.shape[0], dtype=bool)
    mask[fixed] = True
    made.check(K, M, mask)


def test_free_pencil_equals_the_submatrices_by_indexing():
    K, M, fixed, _ = _chain(30)
    made = free_pencil(K, M, fixed)
    keep = np.flatnonzero(made.free)
    for got, full in ((made.kf, K), (made.mf, M)):
        expected = sp.csr_matrix(full)[keep][:, keep]
        expected.eliminate_zeros()
        np.testing.assert_array_equal(got.toarray(), expected.toarray())
    assert made.K is K and made.M is M and made.fixed is fixed and made.source is None
    assert pencil_module.fixed_mask(fixed, K.shape[0]).sum() == 1
