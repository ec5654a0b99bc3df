"""The whole run: files produced, report content, all-or-nothing writing."""

from __future__ import annotations

import json

import meshio
import numpy as np
import pytest

from cabdyn import pipeline, report
from cabdyn.core.errors import ModelError
from cabdyn.core.zero_modes import ZERO_RTOL


def _analysed(box_model):
    return pipeline.analyse(box_model)


def test_write_outputs_produces_the_report_set(box_model, tmp_path):
    result = _analysed(box_model)
    out = tmp_path / "out"
    written = pipeline.write_outputs(result, out, thesis=True, render_indices=np.array([0, 2]))
    names = {p.as_posix() for p in written.files}
    assert {"results.json", "report.html", "report.md", "mac.png", "weighted_mac.png",
            "energy_share.png", "frequencies.png", "paraview/modes.xdmf", "paraview/modes.vtu",
            "modes/mode_01_sheet.png", "modes/mode_03_iso.png",
            "modes/lumped_modes_iso.png"} <= names
    assert all((out / n).is_file() for n in names)
    page = (out / "report.html").read_text()
    # Self-contained: every image inline, no link to a file beside it.
    assert page.count('src="data:image/png;base64,') == 4 + 2 + 1
    assert ".png\"" not in page
    md = (out / "report.md").read_text()
    assert "![MAC (lumped x FE)](mac.png)" in md
    # Mode sheets are captioned with the mode's number, frequency and motion.
    f1 = result.fe_modes.frequencies_hz[0]
    assert f"![Mode 1: {f1:.2f} Hz, {result.fe_labels[0]}" in md
    # The box is not the BR-400: thesis columns as asked, but no comparison of this cab
    # with the 1985 study.
    assert "## Differences from the thesis" not in md
    assert "this model is not the BR-400 model" in md
    # The thesis columns of Tables 3.3, 4.1 and 4.4 appear with the published values.
    for value in ("623.18", "719.00", "8.32", "26.62", "7.00", "20.17"):
        assert value in md
    data = json.loads((out / "results.json").read_text())
    assert len(data["pairs"]) == 6
    assert np.asarray(data["mac"]).shape == (6, len(data["fe_frequencies_hz"]))
    vtu = meshio.read(out / "paraview" / "modes.vtu")
    assert len(vtu.point_data) == 2 * len(data["fe_frequencies_hz"])


def test_report_tables_carry_the_computed_numbers(box_model):
    result = _analysed(box_model)
    blocks = report.build_blocks(result, {}, [], thesis=False)
    md = report.to_markdown(blocks)
    p = result.comparison.pairs[0]
    assert f"{result.comparison.fe_frequencies_hz[p.fe]:.3f}" in md
    assert f"{p.frequency_error_pct:.1f}" in md
    assert f"{result.mass.mass_kg:.2f}" in md
    assert "623.18" not in md  # no thesis values for a model that is not the BR-400
    assert "Differences from the thesis" not in md


def test_failed_run_leaves_nothing_behind(box_model, tmp_path, monkeypatch):
    result = _analysed(box_model)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("old")

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(report, "write_reports", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        pipeline.write_outputs(result, out, render_indices=np.array([0]))
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]  # no staging left


def test_missing_model_file_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        pipeline.analyse(tmp_path / "none.toml")


def test_builtin_model_path_is_in_the_meshes_package():
    path = pipeline.builtin_fe_model_path()
    assert path.name == "cab.toml"
    assert path.parent.name == "br400"
    assert path.parent.parent.name == "meshes"


def test_thesis_lumped_model_matches_the_thesis_modes_in_order():
    # The lumped BR-400 model (parameters recovered by fitting thesis Table 4.1) has its
    # modes in the thesis's order: lateral, pitch+bounce, roll, yaw, longitudinal,
    # pitch+longitudinal, so the match must be the identity.
    from cabdyn.lumped.loader import builtin_lumped_model_path, load_model
    from cabdyn.lumped.modes import undamped_modes

    model = load_model(builtin_lumped_model_path())
    match = report.match_to_thesis(undamped_modes(model).shapes, model.body)
    assert list(match) == [0, 1, 2, 3, 4, 5]
    # Swapping two modes swaps the match.
    shapes = undamped_modes(model).shapes[:, [0, 2, 1, 3, 4, 5]]
    assert list(report.match_to_thesis(shapes, model.body)) == [0, 2, 1, 3, 4, 5]


def test_mode_set_is_sign_normalised(box_model):
    # A flipped eigenvector must draw the same picture: the largest translation is > 0.
    import dataclasses

    result = _analysed(box_model)
    flipped_modes = dataclasses.replace(result.fe_modes, shapes=-result.fe_modes.shapes)
    flipped = dataclasses.replace(result, fe_modes=flipped_modes)
    a, b = result.mode_set(), flipped.mode_set()
    np.testing.assert_array_equal(a.displacements, b.displacements)
    flat = a.displacements.reshape(a.count, -1)
    assert np.all(flat[np.arange(a.count), np.argmax(np.abs(flat), axis=1)] > 0)


def test_lumped_mode_set_is_the_rigid_motion_of_each_lumped_mode(box_model):
    from cabdyn.crosscheck import rigid_projection
    from cabdyn.fem.rigid import rigid_body_vectors

    result = _analysed(box_model)
    ms = result.lumped_mode_set()
    assert ms.count == 6 and ms.stem(0) == "lumped_mode_01"
    assert ms.title(0).startswith("Lumped mode 1: ")
    dofs = np.concatenate([ms.displacements, ms.rotations], axis=2).reshape(6, -1).T
    R = rigid_body_vectors(result.system.coords, result.mass.centroid_m)
    proj = rigid_projection(dofs, result.system.M, R)
    np.testing.assert_allclose(proj.rigid_fraction, 1.0, rtol=1e-12)
    np.testing.assert_allclose(proj.q, result.lumped_modes.shapes, atol=1e-12)


def test_lumped_modes_are_handed_on_before_the_fe_eigen_solve(box_model, monkeypatch):
    # A run draws the lumped overview while the FE modes are solved: the callback gets
    # the same mode set as the finished cross-check (bitwise: the same computation),
    # and it comes before the first FE eigen-solve.
    events = []
    solve = pipeline.fe_modes
    monkeypatch.setattr(pipeline, "fe_modes",
                        lambda *a, **k: (events.append("fe"), solve(*a, **k))[1])
    result = pipeline.analyse(box_model,
                              lumped_ready=lambda ms: events.append(("lumped", ms)))
    assert [e if e == "fe" else e[0] for e in events][:2] == ["lumped", "fe"]
    early, late = events[0][1], result.lumped_mode_set()
    np.testing.assert_array_equal(early.displacements, late.displacements)
    np.testing.assert_array_equal(early.frequencies_hz, late.frequencies_hz)
    assert early.labels == late.labels


def test_mode_search_doubles_until_every_lumped_mode_is_paired(make_box, monkeypatch):
    # The box's sixth mount mode is FE mode 18 (panel modes come first): starting from 4
    # modes the search must double 4 -> 8 -> 16 -> 32 and then stop.
    monkeypatch.setattr(pipeline, "DEFAULT_FE_MODES", 4)
    result = pipeline.analyse(make_box(modes=4))
    c = result.comparison
    assert len(c.fe_frequencies_hz) == 32
    assert len(c.pairs) == 6
    assert max(p.fe for p in c.pairs) >= 16
    assert min(p.mac for p in c.pairs) > 0.9


def test_thesis_differences_are_computed_from_the_result(box_model):
    # The paragraph quotes this model's numbers: mass offset from 623.18 kg (thesis
    # Table 3.3) and the range of the paired frequency errors.
    result = _analysed(box_model)
    text = report.to_markdown(report.thesis_differences(result))
    offset = 100 * (result.mass.mass_kg / 623.18 - 1)
    assert f"Mass {offset:.2f} %" in text
    errors = [p.frequency_error_pct for p in result.comparison.pairs]
    assert f"by {min(errors):.1f} to {max(errors):.1f} % here" in text
    # Thesis Tables 4.3/4.4 against 4.1: 100 (7.00 / 8.32 - 1) = -15.9 ... 12.20 / 15.02: -18.8,
    # 20.17 / 26.62: -24.2 (lowest), 2.50 / 2.50: 0.0 (highest).
    assert "by -24.2 to 0.0 % in the thesis" in text
    # the inertia against the values recovered by fitting Table 4.1 (not printed in the
    # thesis): Ixx 269.9, Iyy 349.6, Izz 415.6 kg m^2
    dev = 100 * (np.diag(result.mass.inertia_kgm2) / [269.9, 349.6, 415.6] - 1)
    assert "differs by " + ", ".join(f"{v:.1f}" for v in dev) + " % from the values" in text


def test_stiff_limit_factor_is_lowered_where_the_mount_modes_would_reach_rounding(make_box):
    # A box with moduli 1e4 x steel stands for a fine mesh: the mount modes sit at
    # lambda / (|x|^T |K| |x| / x^T M x) = 4e-10 (the shipped BR-400 cab: 3.3e-8; the
    # same cab refined to 0.5 M DOF about 1e-9), so with E x 1e5 they reach 4e-15, below
    # the zero-mode tolerance 1e-14 (cabdyn.core.zero_modes), and the stiffened cab is
    # refused as a mechanism.
    result = pipeline.analyse(make_box(youngs_modulus=2.1e15))
    with pytest.raises(ModelError, match="zero-frequency modes"):
        pipeline.stiff_limit(result, 1e5)
    scale = pipeline.stiff_limit_scale(result)
    assert scale == 1e3  # the bound is 4e-10 / 1e-13 = 4e3: its power of ten below
    limit = pipeline.stiff_limit(result, scale)
    fe = limit.fe_modes
    mount = [p.fe for p in limit.comparison.pairs]
    assert len(mount) == 6
    ratio = fe.eigenvalues[mount] / (fe.zero_thresholds[mount] / ZERO_RTOL)
    # the predicted bound holds: every stiffened mount mode stays at or above 1e-13
    assert ratio.min() >= pipeline.LIMIT_ROUNDING
    # The stiffened mount modes match the rigid (lumped) ones: the structure's share of
    # the gap falls as 1 / scale, and rounding moves a frequency by at most
    # eps / (2 ratio) = 2.8e-4 (0.028 %) at the ratio 4e-13 reached here (the componentwise
    # worst case; measured 0.003 %, against 0.02 % of scatter at E x 1e5 on the box with
    # E x 1e3 steel, where the ratio is 4e-14).
    errors = np.array([p.frequency_error_pct for p in limit.comparison.pairs])
    assert np.abs(errors).max() < 0.028
    assert min(p.mac for p in limit.comparison.pairs) > 0.9999


def test_stiff_limit_keeps_the_factor_asked_for_on_the_shipped_cab_and_the_box(box_model):
    # The steel box: mount modes at 2.1e-6 of their rounding scale, so the bound
    # 2.1e-6 / 1e-13 = 2e7 leaves 1e5; a factor asked for above the bound is lowered to
    # the power of ten below it.
    result = pipeline.analyse(box_model)
    assert pipeline.stiff_limit_scale(result) == pipeline.LIMIT_SCALE
    assert pipeline.stiff_limit_scale(result, 1e9) == 1e7


def test_run_reports_a_lowered_stiff_limit_factor(make_box, tmp_path, monkeypatch):
    from cabdyn import runfiles

    def one_picture(result, stage, **options):  # the run's flow, one mode drawn (fast)
        return runfiles.submit_images(result, stage, render_indices=np.array([0]), **options)

    monkeypatch.setattr(pipeline, "submit_images", one_picture)
    out = tmp_path / "out"
    pipeline.run(make_box(youngs_modulus=2.1e15), out, workers=0)
    data = json.loads((out / "results.json").read_text())["stiff_limit"]
    assert (data["stiffness_scale"], data["requested_scale"]) == (1e3, 1e5)
    md = (out / "report.md").read_text()
    assert "The factor is 1000 rather than 100000" in md


def test_stiff_limit_from_the_assembled_matrices_matches_a_fresh_assembly(box_model):
    # The limit scales the structure's assembled stiffness instead of assembling the scaled
    # model again; the matrices differ by rounding (3.8e-16 of the largest entry), which
    # moves an eigenvalue by at most about eps / ratio, ratio = lambda over its rounding
    # scale: 2.1e-9 for the box's lowest mount mode with E x 1e3, so 1e-7 (measured 9e-9).
    result = pipeline.analyse(box_model)
    limit = pipeline.stiff_limit(result, 1e3)
    fresh = pipeline.analyse(box_model, stiffness_scale=1e3, count=pipeline.LIMIT_MODES)
    np.testing.assert_allclose(limit.fe_modes.frequencies_hz, fresh.fe_modes.frequencies_hz,
                               rtol=1e-7)
    assert limit.stiffness_scale == fresh.stiffness_scale == 1e3
    assert [(p.lumped, p.fe) for p in limit.comparison.pairs] == [
        (p.lumped, p.fe) for p in fresh.comparison.pairs]
