"""The stiff-cab limit's Sturm count from the first analysis (pipeline.limit_count)."""

from __future__ import annotations

import numpy as np
import pytest

from cabdyn import pipeline
from cabdyn.fem.linalg import inertia
from cabdyn.fem.modal import _reduced
from cabdyn.fem.system import stiffened_system
from cabdyn.outputs import dump_json


@pytest.fixture(params=["box", "br400"])
def cab(request, box_model):
    if request.param == "box":
        return box_model
    return pipeline.load_model(pipeline.builtin_fe_model_path())


def test_limit_counts_without_a_factorisation_and_keeps_its_results(cab, counting_factorisations):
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
    # the mount block is solved apart: the response's static solution is unchanged
    s, s0 = with_flex.solved_modes or with_flex.fe_modes, plain.solved_modes or plain.fe_modes
    if s0.static is not None:
        np.testing.assert_array_equal(s.static.x, s0.static.x)
    np.testing.assert_array_equal(s.frequencies_hz, s0.frequencies_hz)
    scale = pipeline.stiff_limit_scale(with_flex)
    taus = counting_factorisations()
    limit = pipeline.stiff_limit(with_flex, scale)
    assert taus == []  # no factorisation of K - tau M for the limit's check
    before = pipeline.stiff_limit(plain, scale)
    assert len(taus) == 1  # the previous path: one counting factorisation
    # the same solve (shift, factor, Lanczos run): the same modes and the same check
    np.testing.assert_array_equal(limit.fe_modes.frequencies_hz, before.fe_modes.frequencies_hz)
    a, b = limit.fe_modes.sturm, before.fe_modes.sturm
    assert (a.checkpoint, a.below_checkpoint, a.computed_below_checkpoint) == (
        b.checkpoint, b.below_checkpoint, b.computed_below_checkpoint)
    assert dump_json(limit.comparison.as_dict()) == dump_json(before.comparison.as_dict())
    # the path before (analyse of the scaled model on the stiffened matrices, mass
    # properties and lumped modes computed again) gives the same, bitwise
    again = pipeline.analyse(cab, stiffness_scale=scale, count=pipeline.LIMIT_MODES,
                             system=stiffened_system(plain.system, scale))
    np.testing.assert_array_equal(again.fe_modes.frequencies_hz, limit.fe_modes.frequencies_hz)
    assert dump_json(again.as_dict()) == dump_json(limit.as_dict())  # as results.json has it
    assert again.fe_labels == limit.fe_labels
    # and the count equals an independent inertia of the stiffened K - tau M, at the
    # checkpoint and at points in the gaps above the 7th to the 12th mode
    K, M, fixed = limit.system.reduced()
    _, _, _, pencil = _reduced(K, M, fixed)
    count = pipeline.limit_count(with_flex, scale)
    lam = limit.fe_modes.eigenvalues
    for tau in [a.checkpoint, *(0.5 * (lam[j] + lam[j + 1]) for j in range(6, 11))]:
        found = count(tau)
        assert found is not None and found == inertia(pencil.at(tau)).negative
