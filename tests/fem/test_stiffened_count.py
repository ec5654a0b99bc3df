"""The Sturm count of a stiffened pencil from the original solve (fem.sturm.StiffenedCount).

The reference is independent: the dense eigenvalues of the stiffened pencil itself
(scipy.linalg.eigh), counted below each point.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

import cabdyn.fem.modal
import cabdyn.fem.shift_invert
from cabdyn.core.errors import ModelError
from cabdyn.core.zero_modes import mode_scales
from cabdyn.fem.modal import solve_modes
from cabdyn.fem.sturm import stiffened_count

SCALE = 1e3


def _original(K, M, dofs, count=40):
    """The original solve: modes Sturm-checked below their checkpoint and, from the same
    factor, the flexibility at the mount DOFs (a block of its own)."""
    loads = np.zeros((K.shape[0], dofs.size))
    loads[dofs, np.arange(dofs.size)] = 1.0
    res = solve_modes(K, M, count, static_rhs=(loads,))
    flex = res.static[0].x[dofs]
    return res, flex


def _dense(K, M) -> np.ndarray:
    return sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)


def _assert_frequencies(res, K_s, M) -> None:
    """Against the dense eigenvalues, to each mode's rounding level: the stiffened mount
    modes sit at lambda / s ~ 1e-11 of their rounding scale s = |x|^T |K| |x| / x^T M x,
    where a perturbation of a few eps |K| (either solver's backward error) moves lambda
    by a few eps s; 100 eps s / lambda is allowed (frequency: half that)."""
    ref = np.sqrt(_dense(K_s, M)[:res.frequencies_hz.size]) / (2 * np.pi)
    rtol = 100 * np.finfo(float).eps * mode_scales(K_s, M, res.shapes) / res.eigenvalues
    assert np.all(np.abs(res.frequencies_hz - ref) <= rtol * ref)
    assert rtol[6:].max() < 1e-9  # the structural modes are held tight


def test_count_equals_the_dense_inertia_of_the_stiffened_pencil(mounted_chain) -> None:
    K_str, K_m, M, dofs, k = mounted_chain()
    res, flex = _original(K_str + K_m, M, dofs)
    count = stiffened_count(SCALE, res.sturm.checkpoint, res.eigenvalues,
                            res.shapes[dofs], flex, k)
    lam_s = _dense(SCALE * K_str + K_m, M)
    decided = 0
    for j in range(30):  # a point in each gap above the 1st to the 30th eigenvalue
        tau = 0.5 * (lam_s[j] + lam_s[j + 1])
        found = count(tau)
        if found is not None:
            decided += 1
            assert found == j + 1  # exact: an integer count, never off
    # Every gap above the six mount modes is decided (a stiff-cab limit's checkpoint lies
    # above them); between two mount modes the small matrix has an eigenvalue within the
    # margin (1e-4 of the softest mount's compliance) of zero and the caller factorises.
    assert all(count(0.5 * (lam_s[j] + lam_s[j + 1])) is not None for j in range(5, 30))
    assert decided >= 25
    # a point beyond reach (tau / S above 0.9 of the original checkpoint): no answer
    assert count(SCALE * res.sturm.checkpoint) is None


def test_static_blocks_are_solved_as_if_alone(mounted_chain) -> None:
    # The mount block beside the response's loads leaves the latter's solution bitwise as
    # it was (its refinement stops on its own columns).
    K_str, K_m, M, dofs, _ = mounted_chain(seed=1)
    K = K_str + K_m
    B = np.random.default_rng(2).standard_normal((K.shape[0], 3))
    loads = np.zeros((K.shape[0], dofs.size))
    loads[dofs, np.arange(dofs.size)] = 1.0
    both = solve_modes(K, M, 20, static_rhs=(B, loads))
    alone = solve_modes(K, M, 20, static_rhs=B)
    np.testing.assert_array_equal(both.static[0].x, alone.static.x)
    assert both.static[0].steps == alone.static.steps
    # the mount block is K^-1 E (a direct solve to compare: backward errors ~1e-16, K's
    # condition here ~1e6, so 1e-8 leaves room)
    direct = np.linalg.solve(K.toarray(), loads)
    np.testing.assert_allclose(both.static[1].x, direct, rtol=1e-8,
                               atol=1e-8 * np.abs(direct).max())



def _stiffened_setup(mounted_chain, seed: int):
    K_str, K_m, M, dofs, k = mounted_chain(seed=seed)
    res, flex = _original(K_str + K_m, M, dofs)
    count = stiffened_count(SCALE, res.sturm.checkpoint, res.eigenvalues,
                            res.shapes[dofs], flex, k)
    K_s = sp.csr_matrix(SCALE * K_str + K_m)
    return K_s, M, count


def test_the_stiffened_solve_is_checked_without_a_factorisation(counting_factorisations,
                                                                mounted_chain) -> None:
    K_s, M, count = _stiffened_setup(mounted_chain, seed=3)
    taus = counting_factorisations()
    res = solve_modes(K_s, M, 12, count_below=count)
    assert taus == [] and res.sturm.passed
    _assert_frequencies(res, K_s, M)
    plain = solve_modes(K_s, M, 12)
    assert len(taus) == 1 and plain.sturm.checkpoint == res.sturm.checkpoint
    assert plain.sturm.below_checkpoint == res.sturm.below_checkpoint
    np.testing.assert_array_equal(plain.frequencies_hz, res.frequencies_hz)  # same solve



def test_a_missed_mode_is_caught_and_repaired(counting_factorisations, lose_lowest,
                                              mounted_chain) -> None:
    # The Lanczos run loses its lowest mode: the count (no factorisation) says one more
    # eigenvalue lies below the checkpoint than computed, and a deflated run finds it.
    K_s, M, count = _stiffened_setup(mounted_chain, seed=4)
    taus = counting_factorisations()
    made = lose_lowest(cabdyn.fem.shift_invert, cabdyn.fem.modal, calls=1)
    res = solve_modes(K_s, M, 12, count_below=count)
    assert len(made) == 2 and taus == [] and res.sturm.passed and res.sturm.solves == 2
    _assert_frequencies(res, K_s, M)


def test_a_mode_missed_every_time_is_an_error(lose_lowest, mounted_chain) -> None:
    K_s, M, count = _stiffened_setup(mounted_chain, seed=5)
    lose_lowest(cabdyn.fem.shift_invert, cabdyn.fem.modal, calls=None)
    with pytest.raises(ModelError, match=r"Sturm check failed .* without a factorisation"):
        solve_modes(K_s, M, 12, count_below=count)
