"""The main analysis of a run reduces its matrices and makes its free-DOF problem once,
for the response's Sturm count and the eigen-solve (FESystem.free_pencil)."""

from __future__ import annotations

import numpy as np
import pytest

from cabdyn import pipeline
from cabdyn.fem import pencil as pencil_module
from cabdyn.fem.analysis import modal_analysis
from cabdyn.fem.constraints import Reduction
from cabdyn.fem.system import FESystem, build_system, stiffened_system
from cabdyn.outputs import dump_json


@pytest.fixture(scope="module")
def cab():
    return pipeline.load_model(pipeline.builtin_fe_model_path())


def _counting(monkeypatch, module, name) -> list[int]:
    calls: list[int] = []
    real = getattr(module, name)
    monkeypatch.setattr(module, name, lambda *a, **k: (calls.append(1), real(*a, **k))[1])
    return calls


def test_analyse_makes_the_free_problem_once_with_the_results_of_two(cab, monkeypatch):
    system = build_system(cab)
    reductions = _counting(monkeypatch, Reduction, "reduce")
    submatrices = _counting(monkeypatch, pencil_module, "principal_submatrix")
    once = pipeline.analyse(cab, system=system, response=True)
    assert once.response_modes is not None  # the built-in cab has a response: a count
    assert len(reductions) == 2 and len(submatrices) == 2  # K and M, once each
    # the path before: the count and the solve each make their own
    monkeypatch.setattr(FESystem, "free_pencil", lambda self: None)
    del reductions[:], submatrices[:]
    twice = pipeline.analyse(cab, system=system, response=True)
    assert len(reductions) == 4 and len(submatrices) == 4
    assert dump_json(once.as_dict()) == dump_json(twice.as_dict())  # as results.json has it
    a, b = once.solved_modes or once.fe_modes, twice.solved_modes or twice.fe_modes
    np.testing.assert_array_equal(a.shapes, b.shapes)
    np.testing.assert_array_equal(a.static.x, b.static.x)
    assert a.sturm == b.sturm


def test_a_stiffened_copy_has_its_own_problem(cab):
    system = build_system(cab)
    stiff = stiffened_system(system, 10.0)
    mine, its = system.free_pencil(), stiff.free_pencil()
    assert mine.source is system and its.source is stiff
    assert system.reduced(mine)[0] is mine.K and stiff.reduced(its)[0] is its.K
    # the copy's stiffness is 10 x the structure's plus the mounts': not the first's
    assert abs(its.kf - mine.kf).max() > 0
    np.testing.assert_array_equal(its.mf.toarray(), mine.mf.toarray())  # the mass is shared
    with pytest.raises(ValueError, match="another system"):
        stiff.reduced(mine)
    with pytest.raises(ValueError, match="another system"):
        modal_analysis(cab, 6, system=stiff, pencil=mine)
    with pytest.raises(ValueError, match="another system"):
        pipeline.response_modes(cab, system, its)
