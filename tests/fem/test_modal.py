"""Shift-invert modal solver against dense LAPACK, zero modes, normalisation."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from cabdyn.core.errors import ModelError
from cabdyn.fem.linalg import available_backends
from cabdyn.fem.modal import mechanism_report, solve_modes
from cabdyn.fem.rigid import rigid_body_vectors


def _chain(n_nodes: int, seed: int = 0) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Free chain of 6-DOF nodes joined by diagonal springs, random lumped masses.

    Each DOF component is an independent spring chain, so the free system has
    exactly 6 zero modes (uniform motion of each component).
    """
    rng = np.random.default_rng(seed)
    lap = sp.diags([-np.ones(n_nodes - 1), np.r_[1.0, 2 * np.ones(n_nodes - 2), 1.0],
                    -np.ones(n_nodes - 1)], [-1, 0, 1])
    springs = sp.diags(rng.uniform(1e5, 1e7, 6))
    K = sp.kron(lap, springs, format="csr")
    M = sp.diags(rng.uniform(0.5, 2.0, 6 * n_nodes), format="csr")
    return K, M


def _dense_freqs(K: sp.spmatrix, M: sp.spmatrix) -> np.ndarray:
    lam = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)
    return np.sqrt(np.clip(lam, 0, None)) / (2 * np.pi)


@pytest.mark.parametrize("n_nodes", [20, 120])  # dense path (120 DOF) and Lanczos (720 DOF)
def test_free_chain_matches_dense(n_nodes: int) -> None:
    K, M = _chain(n_nodes)
    res = solve_modes(K, M, 16)
    ref = _dense_freqs(K, M)[:16]
    assert res.zero_modes == 6
    assert np.all(res.frequencies_hz[:6] == 0.0)  # zero modes are reported as 0 Hz
    # computed zero eigenvalues are at rounding level relative to the spectrum
    assert np.all(np.abs(res.eigenvalues[:6]) < 1e-9 * res.eigenvalues[6])
    # both are backward-stable double-precision solvers: agreement to ~1e-10 relative
    np.testing.assert_allclose(res.frequencies_hz[6:], ref[6:], rtol=1e-8)
    np.testing.assert_allclose(res.shapes.T @ M @ res.shapes, np.eye(16), atol=1e-8)
    assert np.all(np.diff(res.frequencies_hz) >= 0)
    # 120 DOF take the dense path, 720 Lanczos (DENSE_LIMIT = 400 free DOFs)
    assert res.method == ("dense shift-invert (LAPACK)" if n_nodes == 20
                          else "shift-invert Lanczos (ARPACK)")


@pytest.mark.parametrize("n_nodes", [20, 120])
def test_constrained_dofs_are_eliminated(n_nodes: int) -> None:
    K, M = _chain(n_nodes, seed=1)
    fixed = np.zeros(6 * n_nodes, dtype=bool)
    fixed[:6] = True  # clamp node 0
    fixed[6 * (n_nodes - 1) + 2] = True  # and uz of the last node
    res = solve_modes(K, M, 10, fixed=np.flatnonzero(fixed))
    free = ~fixed
    ref = _dense_freqs(K[free][:, free], M[free][:, free])[:10]
    np.testing.assert_allclose(res.frequencies_hz, ref, rtol=1e-8)
    assert res.zero_modes == 0
    assert np.all(res.shapes[fixed] == 0.0)
    np.testing.assert_allclose(res.shapes.T @ M @ res.shapes, np.eye(10), atol=1e-8)
    # mode shapes satisfy the equations of motion on the free DOFs
    resid = (K @ res.shapes - M @ res.shapes * res.eigenvalues)[free]
    assert np.abs(resid).max() < 1e-6 * np.abs(K @ res.shapes).max()


def test_boolean_and_index_fixed_agree() -> None:
    K, M = _chain(10, seed=2)
    mask = np.zeros(60, dtype=bool)
    mask[[0, 7, 33]] = True
    a = solve_modes(K, M, 5, fixed=mask)
    b = solve_modes(K, M, 5, fixed=np.array([0, 7, 33]))
    np.testing.assert_array_equal(a.frequencies_hz, b.frequencies_hz)


def test_massless_dofs() -> None:
    # dof 2: mass, no stiffness -> zero mode; dofs 0-1: a spring whose dof 1 is
    # massless -> static condensation leaves 1 - 1 = 0 stiffness -> zero mode.
    K = sp.csr_matrix(np.array([[1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [0.0, 0.0, 0.0]]))
    M = sp.csr_matrix(np.diag([1.0, 0.0, 1.0]))
    res = solve_modes(K, M, 3)
    assert res.eigenvalues.size == 2 and res.zero_modes == 2
    # dof 1 has neither stiffness nor mass: eliminated; one mode, omega^2 = k/m = 1
    K2 = sp.csr_matrix(np.diag([1.0, 0.0]))
    M2 = sp.csr_matrix(np.diag([1.0, 0.0]))
    res2 = solve_modes(K2, M2, 2)
    np.testing.assert_allclose(res2.eigenvalues, [1.0], rtol=1e-12)
    assert np.all(res2.shapes[1] == 0.0)


def test_massless_mechanism_raises() -> None:
    # dofs 1-2 can move together with neither stiffness nor mass: K - sigma M singular
    K = sp.csr_matrix(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.0, -1.0, 1.0]]))
    M = sp.csr_matrix(np.diag([1.0, 0.0, 0.0]))
    with pytest.raises(ModelError, match="massless mechanism"):
        solve_modes(K, M, 1)


def _projector_stiffness(null: np.ndarray) -> sp.csr_matrix:
    """PSD stiffness whose null space is exactly span(null)."""
    q, _ = np.linalg.qr(null)
    p = np.eye(null.shape[0]) - q @ q.T
    return sp.csr_matrix(p.T @ p)


def test_mechanism_report_names_the_loose_node() -> None:
    rng = np.random.default_rng(3)
    coords = rng.uniform(-1, 1, (12, 3))
    R = rigid_body_vectors(coords, coords.mean(axis=0))
    loose = np.zeros((72, 1))
    loose[6 * 7 + 4] = 1.0  # ry of node 7 is a mechanism
    K = _projector_stiffness(np.hstack([R, loose]))
    M = sp.diags(rng.uniform(1.0, 2.0, 72), format="csr")
    res = solve_modes(K, M, 10)
    assert res.zero_modes == 7
    report = mechanism_report(res.shapes[:, : res.zero_modes], M, R,
                              node_ids=np.arange(100, 112))
    assert report.extra_modes == 1
    assert report.nodes[0] == 107
    # the M-orthogonal remainder of a one-DOF mechanism stays mostly on its node
    assert report.participation[0] > 0.5


def test_mechanism_report_free_rigid_only() -> None:
    rng = np.random.default_rng(4)
    coords = rng.uniform(-1, 1, (10, 3))
    R = rigid_body_vectors(coords, np.zeros(3))
    K = _projector_stiffness(R)
    M = sp.diags(rng.uniform(1.0, 2.0, 60), format="csr")
    res = solve_modes(K, M, 8)
    assert res.zero_modes == 6
    assert mechanism_report(res.shapes[:, :6], M, R).extra_modes == 0


@pytest.mark.parametrize("backend", available_backends())
def test_shift_is_placed_at_the_lowest_elastic_mode(backend: str) -> None:
    K, M = _chain(120, seed=5)  # 720 DOF: sparse path, 6 zero modes
    res = solve_modes(K, M, 12, backend=backend)
    lam7 = res.eigenvalues[6]
    # default: with zero modes present the solve is repeated at sigma = -(lowest
    # elastic eigenvalue of the first solve), which that solve gives to ~1e-7
    assert 1 / 3 < -res.sigma / lam7 < 3
    ref = _dense_freqs(K, M)[6:12]
    np.testing.assert_allclose(res.frequencies_hz[6:], ref, rtol=1e-8)
    given = solve_modes(K, M, 12, sigma=-5.0, backend=backend)
    assert given.sigma == -5.0
    np.testing.assert_allclose(given.frequencies_hz[6:], ref, rtol=1e-8)


def test_everything_fixed_gives_no_modes() -> None:
    K, M = _chain(3)
    res = solve_modes(K, M, 4, fixed=np.ones(18, dtype=bool))
    assert res.frequencies_hz.size == 0 and res.shapes.shape == (18, 0)


@pytest.mark.parametrize("factor", [1e-2, 1e-12])
def test_shift_recovers_from_a_poor_first_shift(factor: float, monkeypatch) -> None:
    # a first shift far above lam_1 (zero modes unresolved by inverse iteration)
    # or far below it: the repeated solve still ends near -lam_1 with accurate modes
    import cabdyn.fem.modal
    import cabdyn.fem.shift_invert

    monkeypatch.setattr(cabdyn.fem.shift_invert, "SHIFT_FACTOR", factor)
    K, M = _chain(120, seed=6)
    res = solve_modes(K, M, 12)
    ref = _dense_freqs(K, M)[:12]
    assert res.zero_modes == 6
    assert 1 / 3 < -res.sigma / res.eigenvalues[6] < 3
    np.testing.assert_allclose(res.frequencies_hz[6:], ref[6:], rtol=1e-8)


def test_supported_model_is_solved_once_at_the_default_shift(monkeypatch) -> None:
    # No zero modes: the first solve is already accurate, so no second
    # factorisation is made and the shift stays the conditioning-safe default.
    import cabdyn.fem.modal
    import cabdyn.fem.shift_invert

    K, M = _chain(120, seed=8)
    fixed = np.arange(6)  # clamp the first node: no rigid-body motion left
    calls = []
    real = cabdyn.fem.shift_invert.factorize
    monkeypatch.setattr(cabdyn.fem.shift_invert, "factorize",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    res = solve_modes(K, M, 10, fixed=fixed)
    assert len(calls) == 1 and res.zero_modes == 0
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    assert res.sigma == cabdyn.fem.modal.default_shift(K[free][:, free], M[free][:, free])
    ref = _dense_freqs(K[free][:, free], M[free][:, free])[:10]
    np.testing.assert_allclose(res.frequencies_hz, ref, rtol=1e-8)


# ------------------------------------------------ checks of the solver's assumptions


def _with_negative_link(K: sp.csr_matrix, node: int, k_neg: float) -> sp.csr_matrix:
    """The chain's ux link between ``node`` and ``node + 1`` replaced by ``-k_neg`` [N/m]."""
    n = K.shape[0]
    e = sp.csr_matrix(([1.0, -1.0], ([6 * node, 6 * node + 6], [0, 0])), shape=(n, 1))
    k_link = -K[6 * node, 6 * node + 6]  # the chain's ux spring stiffness
    return (K - (k_link + k_neg) * (e @ e.T)).tocsr()


@pytest.mark.parametrize("n_nodes", [20, 120])  # dense path and Lanczos
@pytest.mark.parametrize("backend", available_backends())
def test_negative_spring_is_reported_with_its_eigenvalue(n_nodes, backend) -> None:
    K, M = _chain(n_nodes, seed=9)
    K = _with_negative_link(K, n_nodes // 2, 2e5)
    lam = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)
    assert lam[0] < -1e3 and lam[1] > -1e-6 * lam[-1]  # one negative eigenvalue, dense
    with pytest.raises(ModelError, match="not positive semi-definite") as info:
        solve_modes(K, M, 12, backend=backend)
    named = float(re.search(r"lambda = (\S+) rad", str(info.value)).group(1))
    # the message names the negative eigenvalue (6 significant digits)
    assert named == pytest.approx(lam[0], rel=1e-5)
    assert "1 eigenvalue(s) below the shift" in str(info.value)


def _identical_chains(copies: int, nodes: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``copies`` identical, uncoupled spring-mass chains (fixed at one end): every
    eigenvalue is exactly ``copies``-fold, ``4 k/m sin^2((2i-1) pi / (2(2 nodes + 1)))``."""
    t = sp.diags([-np.ones(nodes - 1), np.r_[2 * np.ones(nodes - 1), 1.0],
                  -np.ones(nodes - 1)], [-1, 0, 1]) * 1e4
    return sp.kron(sp.eye(copies), t, format="csr"), sp.eye(copies * nodes, format="csr")


@pytest.mark.parametrize("backend", available_backends())
def test_repeated_eigenvalue_cluster_is_found_whole(backend) -> None:
    # 16 identical chains: single-vector Lanczos sees one copy of an eigenvalue per Krylov
    # space and finds the others only through rounding (measured: one ARPACK run for 36
    # modes at the default shift, start vector seed 0, returns a wrong set).
    K, M = _identical_chains(16, 60)
    res = solve_modes(K, M, 36, backend=backend)
    i = np.arange(1, 4)
    closed = 4e4 * np.sin((2 * i - 1) * np.pi / (2 * (2 * 60 + 1))) ** 2
    # the closed form to 1e-10 (shift-invert Lanczos, double precision)
    np.testing.assert_allclose(res.eigenvalues, np.repeat(closed, 16)[:36], rtol=1e-10)
    assert res.sturm.passed
    # the checkpoint lies above the whole third cluster: 48 eigenvalues below it
    assert res.sturm.below_checkpoint == res.sturm.computed_below_checkpoint == 48
    assert closed[2] < res.sturm.checkpoint < 4e4 * np.sin(7 * np.pi / 242) ** 2
    np.testing.assert_allclose(res.shapes.T @ M @ res.shapes, np.eye(36), atol=1e-8)


def test_square_plate_pair_counted_whole() -> None:
    # Simply supported square plate: modes (1,2) and (2,1) share one eigenvalue.  Asking
    # for 2 modes ends inside the pair; the Sturm checkpoint moves above it.
    from cabdyn.fem.assembly import Assembler
    from cabdyn.fem.dofs import element_dofs
    from cabdyn.fem.elements.shell import quad_mass, quad_stiffness
    from cabdyn.fem.structured import rectangle_mesh

    coords, conn = rectangle_mesh(1.0, 1.0, 12, 12, "quad")
    asm = Assembler(element_dofs(conn), 6 * len(coords))
    K = asm.matrix(quad_stiffness(coords[conn], 0.01, 2e11, 0.3))
    M = asm.matrix(quad_mass(coords[conn], 0.01, 7800.0, False))
    x, y = coords[:, 0], coords[:, 1]
    edge = np.isclose(x, 0) | np.isclose(x, 1) | np.isclose(y, 0) | np.isclose(y, 1)
    fixed = np.zeros((len(coords), 6), dtype=bool)
    fixed[:, [0, 1, 5]] = True
    fixed[edge, 2] = True
    res = solve_modes(K, M, 2, fixed.ravel())
    lam = res.eigenvalues
    assert lam[1] > 2 * lam[0]
    assert res.sturm.below_checkpoint == res.sturm.computed_below_checkpoint == 3
    assert res.sturm.checkpoint > lam[1] * (1 + 1e-6)



def test_sturm_mismatch_is_detected_and_repaired(lose_lowest) -> None:
    import cabdyn.fem.shift_invert

    K, M = _chain(120, seed=10)
    fixed = np.arange(6)  # no zero modes: one Lanczos run, then the check
    made = lose_lowest(cabdyn.fem.shift_invert, calls=1)
    res = solve_modes(K, M, 10, fixed=fixed)
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    ref = _dense_freqs(K[free][:, free], M[free][:, free])[:10]
    np.testing.assert_allclose(res.frequencies_hz, ref, rtol=1e-8)
    assert len(made) == 1 and res.sturm.passed and res.sturm.solves == 2  # one deflated run
    assert res.method == ("shift-invert Lanczos (ARPACK), with 1 deflated run(s) of ARPACK for "
                          "the modes the Sturm count showed missing")


def test_persistent_sturm_mismatch_is_an_error(lose_lowest) -> None:
    import cabdyn.fem.modal
    import cabdyn.fem.shift_invert

    K, M = _chain(120, seed=11)
    lose_lowest(cabdyn.fem.shift_invert, cabdyn.fem.modal, calls=None)
    with pytest.raises(ModelError, match=r"Sturm check failed .* by the inertia of K - tau M"):
        solve_modes(K, M, 10, fixed=np.arange(6))


@pytest.mark.parametrize("n_nodes", [20, 120])
def test_shift_inside_the_spectrum_is_replaced(n_nodes) -> None:
    # A given shift between the 8th and 9th eigenvalues: the modes nearest it are not the
    # lowest.  The count below the checkpoint exposes it and the default shift repairs it.
    K, M = _chain(n_nodes, seed=12)
    fixed = np.arange(6)
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    lam = sla.eigh(K[free][:, free].toarray(), M[free][:, free].toarray(), eigvals_only=True)
    res = solve_modes(K, M, 6, fixed=fixed, sigma=0.5 * (lam[7] + lam[8]))
    np.testing.assert_allclose(res.eigenvalues, lam[:6], rtol=1e-8)
    assert res.sturm.passed and res.sigma < 0


def test_arpack_non_convergence_is_a_model_error() -> None:
    from cabdyn.fem.lanczos import SolveLimits

    K, M = _identical_chains(16, 60)  # clusters: ARPACK needs many restarts
    with pytest.raises(ModelError, match=r"did not converge: ARPACK found \d+ of 43 modes "
                                         r"within 1 restarts \(\[modes\] max_iterations"):
        solve_modes(K, M, 40, limits=SolveLimits(max_iterations=1))


def test_time_limit_is_a_model_error() -> None:
    from cabdyn.fem.lanczos import SolveLimits

    K, M = _chain(120, seed=13)
    with pytest.raises(ModelError, match=r"time limit of 1e-09 s \(\[modes\] time_limit_s\)"):
        solve_modes(K, M, 12, limits=SolveLimits(time_limit_s=1e-9))


def test_long_solves_report_progress(monkeypatch) -> None:
    import cabdyn.fem.lanczos

    monkeypatch.setattr(cabdyn.fem.lanczos, "PROGRESS_AFTER_S", 0.0)  # every solve is "long"
    reports: list[tuple[int, int, str]] = []
    K, M = _chain(120, seed=14)
    solve_modes(K, M, 8, progress=lambda done, total, label: reports.append((done, total,
                                                                             label)))
    done = [r[0] for r in reports]
    assert len(done) > 10 and done == list(range(1, len(done) + 1))  # every step, in turn
    assert all(r[0] < r[1] for r in reports)  # within the iteration limit's bound
    assert all(r[2] == "eigen-solve: Lanczos steps" for r in reports)


def test_zero_modes_by_their_rounding_scale() -> None:
    from cabdyn.core.zero_modes import ZERO_RTOL, mode_scales

    K, M = _chain(120, seed=15)
    res = solve_modes(K, M, 8)
    scales = mode_scales(K, M, res.shapes)
    # the 6 rigid modes are at rounding level, far below ZERO_RTOL of their scale
    assert res.zero_modes == 6
    assert np.all(np.abs(res.eigenvalues[:6]) < 1e-2 * ZERO_RTOL * scales[:6])
    np.testing.assert_allclose(res.zero_thresholds, ZERO_RTOL * scales, rtol=1e-12)
    # a user tolerance above the first elastic frequency makes it a zero mode too
    f7 = res.frequencies_hz[6]
    raised = solve_modes(K, M, 8, zero_tol_hz=1.01 * f7)
    assert raised.zero_modes == 7 and raised.frequencies_hz[6] == 0.0
    assert raised.zero_tol_hz == pytest.approx(1.01 * f7)


@pytest.mark.parametrize("n", [40, 900])  # the dense path (<= 400 unknowns) and a factor
@pytest.mark.parametrize("backend", available_backends())
def test_count_modes_below_matches_the_closed_form_chain(n, backend) -> None:
    # Fixed-fixed chain of n equal masses m on n + 1 springs k (plus one DOF with neither,
    # which is eliminated, and one fixed): omega_j = 2 sqrt(k / m) sin(j pi / (2 (n + 1))).
    from cabdyn.fem.modal import count_modes_below

    k, m = 4.0e5, 2.0
    lap = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    K = sp.block_diag([k * lap, sp.csr_matrix((1, 1)), sp.eye(1) * k], format="csr")
    M = sp.block_diag([m * sp.eye(n), sp.csr_matrix((1, 1)), sp.eye(1) * m], format="csr")
    j = np.arange(1, n + 1)
    f = 2 * np.sqrt(k / m) * np.sin(j * np.pi / (2 * (n + 1))) / (2 * np.pi)
    for q in (0.0, 0.1, 0.37, 0.5, 0.93):
        # a frequency in the middle of a gap between closed-form values, so the rounding
        # of the assembled matrices (relative 1e-15) cannot move an eigenvalue across it
        i = int(q * (n - 1))
        at = 0.5 * (f[i] + f[i + 1])
        assert count_modes_below(K, M, at, fixed=np.array([n + 1]), backend=backend) == i + 1
    assert count_modes_below(K, M, 0.5 * f[0], fixed=[n + 1], backend=backend) == 0


def test_count_modes_below_counts_a_free_chain_zero_modes_and_agrees_with_the_solve() -> None:
    # The free chain's 6 zero modes lie below any positive frequency; above, the count is
    # the number of solved frequencies below the point.
    from cabdyn.fem.modal import count_modes_below

    K, M = _chain(80)
    res = solve_modes(K, M, 30)
    f = res.frequencies_hz
    assert count_modes_below(K, M, 1e-3 * f[6]) == 6
    assert f[21] - f[20] > 1e-6 * f[21]  # a clear gap (the solve's accuracy is ~1e-10)
    assert count_modes_below(K, M, 0.5 * (f[20] + f[21])) == 21


@pytest.mark.skipif("pardiso" not in available_backends(), reason="needs MKL PARDISO")
def test_plate_modes_with_the_grouped_ordering_match_lapack(monkeypatch) -> None:
    # Clamped flat plate (membrane and bending uncoupled): the factor's ordering comes from
    # the graph of (node, field) groups; the modes must be those of the dense problem.
    import cabdyn.fem.pardiso as pardiso
    from cabdyn.fem.assembly import Assembler
    from cabdyn.fem.dofs import element_dofs
    from cabdyn.fem.elements.shell import quad_mass, quad_stiffness
    from cabdyn.fem.structured import rectangle_mesh

    coords, conn = rectangle_mesh(1.0, 1.0, 10, 10, "quad")
    asm = Assembler(element_dofs(conn), 6 * len(coords))
    K = asm.matrix(quad_stiffness(coords[conn], 0.01, 2e11, 0.3))
    M = asm.matrix(quad_mass(coords[conn], 0.01, 7800.0, False))
    fixed = (6 * np.flatnonzero(np.isclose(coords[:, 0], 0))[:, None] + np.arange(6)).ravel()
    orderings = []
    real = pardiso.group_ordering
    monkeypatch.setattr(pardiso, "group_ordering",
                        lambda q, g: orderings.append(q.shape[0]) or real(q, g))
    res = solve_modes(K, M, 8, fixed)
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    Kd, Md = K[free][:, free].toarray(), M[free][:, free].toarray()
    _, X = sla.eigh(Kd, Md, subset_by_index=(0, 7))
    # 11 x 10 free nodes, each split into membrane and bending groups
    assert orderings == [2 * 110]
    # LAPACK's dense generalized eigenvalues are only good to a few 1e-8 here (cond K
    # ~3e7, cond M ~2e6: relative residual of its first pair 2.8e-7); the Rayleigh
    # quotients of its vectors are accurate to the square of the vectors' error, and
    # the sparse solve agrees with them to 1e-10 (measured 8e-11).
    lam = np.einsum("ik,ij,jk->k", X, Kd, X) / np.einsum("ik,ij,jk->k", X, Md, X)
    np.testing.assert_allclose(res.eigenvalues, lam, rtol=1e-9)
    assert res.sturm.passed
    import cabdyn.fem.modal
    import cabdyn.fem.pencil

    monkeypatch.setattr(cabdyn.fem.modal, "Pencil",
                        lambda kf, mf, nodes=None: cabdyn.fem.pencil.Pencil(kf, mf))
    plain = solve_modes(K, M, 8, fixed)  # METIS on the DOF graph, the ordering before
    assert orderings == [2 * 110]
    # two orderings of one backward-stable Cholesky: rounding-level differences only
    np.testing.assert_allclose(res.eigenvalues, plain.eigenvalues, rtol=1e-10)


def test_mode_signs_do_not_depend_on_the_solve() -> None:
    # A clamped chain (no repeated eigenvalues among the lowest 10: the six components have
    # different spring constants and random masses): the lowest 10 shapes of a 10-mode
    # and a 25-mode solve at another shift agree entry by entry, not just up to sign;
    # the largest-magnitude entry of every shape is positive.
    K, M = _chain(120, seed=3)
    fixed = np.arange(6)
    a = solve_modes(K, M, 10, fixed)
    b = solve_modes(K, M, 25, fixed, sigma=-0.5 * a.eigenvalues[0])
    assert np.all(np.diff(a.frequencies_hz) > 1e-6 * a.frequencies_hz[1:])  # simple modes
    # eigenvector accuracy ~ eps / relative gap: 1e-7 of the unit-mass shape is ample
    np.testing.assert_allclose(b.shapes[:, :10], a.shapes, atol=1e-7 * np.abs(a.shapes).max())
    for shapes in (a.shapes, b.shapes):
        big = np.argmax(np.abs(shapes), axis=0)
        assert np.all(shapes[big, np.arange(shapes.shape[1])] > 0)



def test_known_count_is_the_sturm_check_and_saves_the_counting_factorisation(
        counting_factorisations):
    # A count made before the solve (sturm_count at a point in a gap above the 12th of the
    # dense eigenvalues) checks the solve of 12 modes: no factorisation of K - tau M of the
    # solve's own; without it the solve counts at its own checkpoint (one factorisation).
    from cabdyn.fem.modal import sturm_count

    K, M = _chain(120, seed=20)
    fixed = np.arange(6)
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    ref = _dense_freqs(K[free][:, free], M[free][:, free])
    f = 0.5 * (ref[11] + ref[12])
    known = sturm_count(K, M, f, fixed)
    assert known[1] == 12 and known[0] == pytest.approx((2 * np.pi * f) ** 2)
    taus = counting_factorisations()
    res = solve_modes(K, M, 12, fixed=fixed, known_below=known)
    assert taus == []
    assert res.sturm.passed and res.sturm.checkpoint == known[0]
    assert res.sturm.below_checkpoint == res.sturm.computed_below_checkpoint == 12
    np.testing.assert_allclose(res.frequencies_hz, ref[:12], rtol=1e-8)
    plain = solve_modes(K, M, 12, fixed=fixed)
    assert len(taus) == 1 and plain.sturm.checkpoint != known[0]
    np.testing.assert_allclose(plain.frequencies_hz, res.frequencies_hz, rtol=1e-10)


def test_known_count_that_does_not_cover_the_modes_is_not_used(counting_factorisations):
    # A count below fewer modes than wanted (8 below the point, 12 wanted) cannot check
    # the 9th to 12th: the solve makes its own checkpoint above the 12th.
    from cabdyn.fem.modal import sturm_count

    K, M = _chain(120, seed=21)
    fixed = np.arange(6)
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    ref = _dense_freqs(K[free][:, free], M[free][:, free])
    known = sturm_count(K, M, 0.5 * (ref[7] + ref[8]), fixed)
    assert known[1] == 8
    taus = counting_factorisations()
    res = solve_modes(K, M, 12, fixed=fixed, known_below=known)
    assert len(taus) == 1 and res.sturm.passed and res.sturm.checkpoint > ref[11]


def test_known_count_that_disagrees_is_an_error() -> None:
    # A count claiming one eigenvalue more below the point than there are (13 for 12): the
    # repairs find none, and the check fails saying what was counted.
    from cabdyn.fem.modal import sturm_count

    K, M = _chain(120, seed=22)
    fixed = np.arange(6)
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    ref = _dense_freqs(K[free][:, free], M[free][:, free])
    tau, below = sturm_count(K, M, 0.5 * (ref[11] + ref[12]), fixed)
    with pytest.raises(ModelError, match=r"Sturm check failed .*13 eigenvalues below .* "
                                         r"\(counted before the solve\), 12 computed"):
        solve_modes(K, M, 12, fixed=fixed, known_below=(tau, below + 1))
