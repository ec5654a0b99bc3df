"""The stiff-cab limit from the first analysis: its Sturm count (pipeline.limit_count) and
its modes from the reduced basis (fem.stiffened), against the stiffened pencil solved."""

from __future__ import annotations

import numpy as np
import pytest

import cabdyn.fem.modal
from cabdyn import pipeline
from cabdyn.core.zero_modes import mode_scales
from cabdyn.fem.linalg import inertia
from cabdyn.fem.modal import _reduced
from cabdyn.fem.static import backward_error
from cabdyn.fem.system import stiffened_system
from cabdyn.flexresponse import fe_excitation, static_loads
from cabdyn.outputs import dump_json


@pytest.fixture(params=["box", "br400"])
def cab(request, box_model):
    if request.param == "box":
        return box_model
    return pipeline.load_model(pipeline.builtin_fe_model_path())


def test_limit_from_the_reduced_basis_within_its_bounds(cab, counting_factorisations,
                                                       monkeypatch):
    with_flex = pipeline.analyse(cab, response=True, flexibility=True)
    plain = pipeline.analyse(cab, response=True)
    assert plain.mount_flexibility is None
    if with_flex.mount_flexibility is None:
        # the steel box: the refinement of its static solution from the 24 modes' factor
        # stops at a backward error of 5e-10, not converged (1e-14): no flexibility, and
        # the limit factorises to count, as before
        assert cab.name == "box.toml" and pipeline.limit_count(with_flex, 1e5) is None
        taus = counting_factorisations()
        limit, before = (pipeline.stiff_limit(r, 1e5) for r in (with_flex, plain))
        assert len(taus) == 2
        np.testing.assert_array_equal(limit.fe_modes.frequencies_hz,
                                      before.fe_modes.frequencies_hz)
        return
    # The response's loads act on mount unknowns only, so its static solution is K^-1 E
    # times E^T B (one block solved less): the same solution to the solves' forward error,
    # both with backward errors below 1e-15 and K's condition ~1e6 here (measured 5e-11 of
    # the largest entry; 1e-8 leaves room), and a residual as small.
    s, s0 = with_flex.solved_modes or with_flex.fe_modes, plain.solved_modes or plain.fe_modes
    if s0.static is not None:
        np.testing.assert_allclose(s.static.x, s0.static.x, rtol=0,
                                   atol=1e-8 * np.abs(s0.static.x).max())
        system = with_flex.system
        K, _, _ = system.reduced()
        B = static_loads(with_flex.model, system, fe_excitation(with_flex.model))
        x_r = s.static.x[system.reduction.kept]
        assert backward_error(K, x_r, B) <= 1e-14  # STATIC_BACKWARD, as a converged solve
    np.testing.assert_array_equal(s.frequencies_hz, s0.frequencies_hz)
    scale = pipeline.stiff_limit_scale(with_flex)
    taus = counting_factorisations()
    solves = []
    real = cabdyn.fem.modal.solve_free
    monkeypatch.setattr(cabdyn.fem.modal, "solve_free",
                        lambda *a, **k: (solves.append(1), real(*a, **k))[1])
    limit = pipeline.stiff_limit(with_flex, scale)
    # from the reduced basis: neither a counting factorisation nor an eigen-solve
    assert taus == [] and solves == [] and limit.fe_modes.bounds is not None
    before = pipeline.stiff_limit(plain, scale)
    assert len(taus) == 1 and len(solves) == 1  # the path before: a solve and its count
    assert before.fe_modes.bounds is None
    # The same mount modes, within the bounds: the eigen-solve's own rounding on this
    # pencil is at most a few eps times the mode's scale, below the bound's rounding term
    # (eps times it) by the factor 100 allowed.
    fe, ref = limit.fe_modes, before.fe_modes
    m = fe.eigenvalues.size
    assert m == 6  # the mount modes (the stiffened structure's own are left out)
    slack = 100 * np.finfo(float).eps * mode_scales(limit.system.K, limit.system.M,
                                                   ref.shapes[:, :m]) / ref.eigenvalues[:m]
    assert np.all(np.abs(fe.eigenvalues / ref.eigenvalues[:m] - 1.0) <= fe.bounds + slack)
    assert [(p.lumped, p.fe) for p in limit.comparison.pairs] == [
        (p.lumped, p.fe) for p in before.comparison.pairs]
    np.testing.assert_allclose([p.mac for p in limit.comparison.pairs],
                               [p.mac for p in before.comparison.pairs], atol=1e-6)
    assert fe.sturm.passed and fe.sturm.below_checkpoint == m
    # the path before (analyse of the scaled model on the stiffened matrices, mass
    # properties and lumped modes computed again) gives what stiff_limit solves, bitwise
    again = pipeline.analyse(cab, stiffness_scale=scale, count=pipeline.LIMIT_MODES,
                             system=stiffened_system(plain.system, scale))
    np.testing.assert_array_equal(again.fe_modes.frequencies_hz, ref.frequencies_hz)
    assert dump_json(again.as_dict()) == dump_json(before.as_dict())  # as results.json has it
    assert again.fe_labels == before.fe_labels
    # and the count equals an independent inertia of the stiffened K - tau M, at the
    # limit's checkpoint and at points in the gaps above the 7th to the 12th mode
    K, M, fixed = limit.system.reduced()
    _, _, _, pencil = _reduced(K, M, fixed)
    count = pipeline.limit_count(with_flex, scale)
    lam = ref.eigenvalues
    for tau in [fe.sturm.checkpoint, *(0.5 * (lam[j] + lam[j + 1]) for j in range(6, 11))]:
        found = count(tau)
        assert found is not None and found == inertia(pencil.at(tau)).negative


def test_loads_on_mount_unknowns_are_told_apart():
    # E selects unknowns 1 and 3 of 5; B on them is E (E^T B), exactly; one entry
    # elsewhere and it is not.
    E = np.zeros((5, 2))
    E[1, 0] = E[3, 1] = 1.0
    B = np.array([[0.0, 0.0], [2.0, -1.0], [0.0, 0.0], [0.5, 3.0], [0.0, 0.0]])
    c = pipeline._on_mounts(B, E)
    np.testing.assert_array_equal(E @ c, B)
    B[4, 1] = 1e-300
    assert pipeline._on_mounts(B, E) is None
