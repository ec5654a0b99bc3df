"""``cabdyn lumped select`` end to end: the JSON contract, exit statuses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cabdyn.cli import main

MODEL = """
[body]
mass = 100.0
centroid = [0.0, 0.0, 0.0]
inertia = [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]]
[[mounts]]
name = "a"
position = [0.0, 0.0, 0.0]
stiffness = [4.0e5, 1.0e5, 4.0e5]
damping = [1500.0, 1500.0, 1500.0]
rotational_stiffness = [1.0e5, 1.0e5, 1.0e5]
[[points]]
name = "seat"
position = [0.0, 0.5, 0.0]
[excitation]
frequencies = { start = 0.1, stop = 40.0, step = 0.1 }
[[excitation.inputs]]
mount = "a"
direction = "y"
psd = 1.0
[selection]
objective = "a_v"
point = "seat"
[[selection.variables]]
key = "mounts.a.stiffness_scale"
bounds = [0.1, 10.0]
[[selection.variables]]
key = "mounts.a.damping_scale"
values = [0.5, 1.0, 2.0]
[[selection.constraints]]
kind = "static_deflection"
max = LIMIT
[[selection.constraints]]
kind = "frequency_min"
min = 1.0
"""


def _write(tmp_path: Path, limit: str = "0.02") -> Path:
    path = tmp_path / "m.toml"
    path.write_text(MODEL.replace("LIMIT", limit))
    return path


def test_json_contract(tmp_path, capsys) -> None:
    assert main(["lumped", "select", str(_write(tmp_path)), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("variables", "objective", "baseline_objective", "constraints",
                "evaluations", "sensitivity", "feasible"):
        assert key in data
    assert set(data["variables"]) == {"mounts.a.stiffness_scale", "mounts.a.damping_scale"}
    assert data["variables"]["mounts.a.damping_scale"] in (0.5, 1.0, 2.0)
    assert data["feasible"] is True
    assert [c["kind"] for c in data["constraints"]] == ["static_deflection", "frequency_min"]
    for c in data["constraints"]:
        assert set(c) >= {"kind", "value", "limit", "satisfied"}
        assert c["satisfied"] is True
    # s >= m g / (0.02 k) = 0.4903 and softer is better: the deflection is active
    assert data["constraints"][0]["value"] == pytest.approx(0.02, rel=1e-6)
    assert data["active"] == ["static_deflection"]
    assert data["objective"] < data["baseline_objective"]
    assert data["evaluations"] > 100
    assert set(data["sensitivity"]) == set(data["variables"])


def test_infeasible_exits_0_with_feasible_false(tmp_path, capsys) -> None:
    assert main(["lumped", "select", str(_write(tmp_path, "1e-5")), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["feasible"] is False
    assert [c["satisfied"] for c in data["constraints"]] == [False, True]
    assert "static_deflection" in data["message"]


def test_text_output(tmp_path, capsys) -> None:
    assert main(["lumped", "select", str(_write(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "feasible design found" in out
    assert "static_deflection" in out and "active" in out


@pytest.mark.parametrize(("old", "new", "match"), [
    ('kind = "frequency_min"', 'kind = "frequency_max"', "selection.constraints[1].kind"),
    ('key = "mounts.a.damping_scale"', 'key = "mounts.b.damping_scale"',
     "selection.variables[1].key"),
    ("bounds = [0.1, 10.0]", "bounds = [10.0, 0.1]", "selection.variables[0].bounds"),
    ("max = 0.02", "max = -1.0", "selection.constraints[0].max"),
])
def test_bad_selection_exits_2_naming_the_key(tmp_path, capsys, old, new, match) -> None:
    path = _write(tmp_path)
    path.write_text(path.read_text().replace(old, new))
    assert main(["lumped", "select", str(path)]) == 2
    assert match in capsys.readouterr().err


def test_model_without_selection_exits_2(capsys) -> None:
    from cabdyn.lumped.loader import builtin_lumped_model_path

    assert main(["lumped", "select", str(builtin_lumped_model_path())]) == 2
    assert "no [selection] table" in capsys.readouterr().err


def test_plot_writes_both_figures(tmp_path, capsys) -> None:
    out = tmp_path / "plots"
    assert main(["lumped", "select", str(_write(tmp_path)), "--plot", str(out)]) == 0
    assert (out / "psd_before_after.png").stat().st_size > 0
    assert (out / "trade_off.png").stat().st_size > 0


def test_a_resolved_excitation_grid_is_said_to_be_the_responses_only(tmp_path, capsys) -> None:
    # [excitation] grid = "resolved" is the random response's; the selection and the sweep
    # evaluate on the excitation's grid unless selection.grid says otherwise, and say so
    path = _write(tmp_path)
    path.write_text(path.read_text().replace("[excitation]\n", '[excitation]\ngrid = "resolved"\n'))
    assert main(["lumped", "select", str(path), "--json"]) == 0
    assert "selection.grid = \"resolved\"" in capsys.readouterr().err
    assert main(["lumped", "sweep", str(path), "--set", "mounts.a.stiffness_scale=2"]) == 0
    assert "the sweep evaluates every design on the excitation's own grid" in \
        capsys.readouterr().err
    # on resolved grids: some of this population's designs have an overdamped mode (fewer
    # poles with Im > 0), which the per-design grids pad (they crashed before)
    resolved = path.read_text().replace('[selection]\n', '[selection]\ngrid = "resolved"\n')
    path.write_text(resolved)
    assert main(["lumped", "select", str(path), "--json"]) == 0
    assert "note" not in capsys.readouterr().err
