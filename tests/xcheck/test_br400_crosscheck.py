"""The cross-check on the built-in BR-400 cab (slow: a 10 000-DOF modal analysis each)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cabdyn.cli import main
from cabdyn.pipeline import analyse, builtin_fe_model_path

pytestmark = pytest.mark.slow


def test_br400_stiff_cab_limit():
    # Issue requirement: E x 1e5 -> paired FE frequencies within 0.1 % of the lumped
    # ones and MAC diagonal >= 0.999 (rigid-body limit of the FE model on its mounts).
    c = analyse(builtin_fe_model_path(), stiffness_scale=1e5).comparison
    assert [p.fe for p in c.pairs] == list(range(6))
    assert max(abs(p.frequency_error_pct) for p in c.pairs) < 0.1
    assert min(p.mac for p in c.pairs) >= 0.999


def test_br400_flexible_cab_pairs_all_mount_modes_below_the_rigid_bound():
    result = analyse(builtin_fe_model_path())
    c = result.comparison
    assert sorted(p.lumped for p in c.pairs) == list(range(6))
    # the pairing criterion, the mass-weighted MAC (independent of units), measured
    # 0.87-1.00; the plain MAC on [m, rad] 6-vectors of the longitudinal pair is 0.80
    assert min(p.weighted_mac for p in c.pairs) > 0.8
    # Rayleigh-Ritz: the k-th FE frequency never exceeds the k-th rigid-cab one.
    fe = np.sort(c.fe_frequencies_hz)[:6]
    assert np.all(fe <= c.lumped_frequencies_hz * (1 + 1e-9))
    # Thesis Table 3.3: FE mass 623.18 kg; the model is built to match it within 1 %.
    assert result.mass.mass_kg == pytest.approx(623.18, rel=0.01)
    # the bounce/roll/yaw group (lumped 8.3-9.4 Hz; in the FE roll comes first, 7.3 Hz,
    # so the pairing by shape swaps the first two) spans the same subspace in both
    # models: principal angles of a few degrees (measured 1.0, 2.4 and 3.0 deg); roll and
    # yaw pair with single-mode MACs of 0.96-0.97, the deficit being a rotation inside
    # the subspace (cross-orthogonality 0.18 between lumped roll and FE yaw: 1 - 0.18^2)
    group = c.subspaces[0]
    assert group.lumped == (1, 2, 3) and group.fe == (2, 1, 3)
    assert group.angles_deg.max() < 5.0
    assert abs(group.cross_orthogonality[1, 2]) > 0.1


def test_br400_run_writes_the_full_report(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--out", str(out)]) == 0
    data = json.loads((out / "results.json").read_text())
    assert len(data["pairs"]) == 6
    # the built-in cab's response is on the resolved grid of its resonances, whose own
    # error estimate is below its limit: no note (on the thesis grid the run noted that
    # the grid did not resolve the peaks); the response's notes are on the terminal too
    # (test_flexresponse.py::test_run_prints_the_response_notes)
    err = capsys.readouterr().err
    assert data["response"]["grid"] == "resolved" and data["response"]["frequencies"] > 4000
    assert data["response"]["notes"] == [] and "cabdyn: note: response:" not in err
    md = (out / "report.md").read_text()
    # The report's Table 4.4 rows carry this run's computed pairing (results.json), with
    # the rounding the report uses, not fixed text.
    for p in data["pairs"]:
        i, j = p["lumped"], p["fe"]
        row = (f"| {i + 1} | {data['lumped_dominant'][i]} | "
               f"{data['lumped_frequencies_hz'][i]:.3f} | {j + 1} | "
               f"{data['fe_frequencies_hz'][j]:.3f} | {p['frequency_error_pct']:.1f} | "
               f"{p['mac']:.3f} | {p['weighted_mac']:.3f} |")
        assert row in md
    # Thesis Table 3.3: FE mass 623.18 kg; the cab is built to match it within 1 %.
    assert data["mass_properties"]["mass_kg"] == pytest.approx(623.18, rel=0.01)
    assert data["pairing_criterion"] == "weighted_mac"
    assert len(list((out / "modes").glob("*_sheet.png"))) >= 6
