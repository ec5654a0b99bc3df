"""The FE cab's base-excited response against the lumped model and against itself.

Independent references: the lumped model's own assembly (rigid-body kinematics) for the
input and output maps; the direct sparse solve for modal superposition; the lumped
random response for the stiff-cab limit.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from boxes import write_box_model

from cabdyn.cli import main
from cabdyn.core.errors import ModelError
from cabdyn.fe_to_lumped import lumped_from_fe, scale_stiffness
from cabdyn.fem.loader import load_fe_model
from cabdyn.fem.points import point_output_matrix
from cabdyn.fem.response import base_input_matrices
from cabdyn.fem.rigid import rigid_body_vectors
from cabdyn.fem.system import build_system
from cabdyn.flexresponse import departure, fe_excitation, fe_response, frac
from cabdyn.lumped.assembly import BaseInput, base_matrices
from cabdyn.lumped.frf import location_transform

BR400 = Path(__file__).resolve().parents[2] / "meshes" / "br400"

POINTS = """
[[points]]
name = "seat"
position = [0.8, 0.5, 1.0]

[[points]]
name = "floor"
position = [0.8, 0.0, 1.4]
set = "skin"
"""

EXCITATION = """
[excitation]
frequencies = {{ start = {start}, stop = {stop}, step = {step} }}

[[excitation.inputs]]
mount = "m1"
direction = "y"
psd = 1.0

[[excitation.inputs]]
mount = "m2"
direction = "y"
psd = 1.0

[[excitation.inputs]]
mount = "m3"
direction = "x"
psd = 0.5
"""


def excited_box(folder: Path, start=0.5, stop=30.0, step=0.5, points=POINTS, **options) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = write_box_model(folder, **options)
    path.write_text(path.read_text() + points
                    + EXCITATION.format(start=start, stop=stop, step=step))
    return path


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    return load_fe_model(excited_box(tmp_path_factory.mktemp("box")))


@pytest.fixture(scope="module")
def direct(box):
    return fe_response(box, method="direct")


def test_fe_file_reads_points_and_excitation(box):
    seat, floor = box.point_attachments
    assert seat.how == "nearest" and len(seat.nodes) == 1
    np.testing.assert_allclose(box.coords[seat.nodes[0]], [0.8, 0.0, 1.0])  # floor centre
    assert floor.how == "set" and floor.set == "skin" and len(floor.nodes) == box.n_nodes
    exc = fe_excitation(box)
    assert [i.mount for i in exc.inputs] == ["m1", "m2", "m3"]
    assert exc.frequencies[0] == 0.5 and exc.frequencies[-1] == 30.0


def test_output_map_moves_points_with_a_rigid_motion(box):
    # a rigid motion q about the centroid moves point p by location_transform(p) q
    # (the lumped model's kinematics), whichever nodes the point follows
    c = np.array([0.7, 0.4, 0.9])
    q = np.array([1e-3, -2e-3, 3e-3, 0.01, -0.02, 0.015])
    P = point_output_matrix(box.coords, box.point_attachments)
    got = (P @ (rigid_body_vectors(box.coords, c) @ q)).reshape(-1, 6)
    want = location_transform(np.array([p.position for p in box.points]), c) @ q
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_base_inputs_project_to_the_lumped_input_matrices(box):
    # the rigid-body work of the FE nodal forces is the lumped model's generalised force
    pairs = [("m1", "y"), ("m2", "z"), ("m3", "x")]
    system = build_system(box)
    lumped = lumped_from_fe(box, system)
    R = rigid_body_vectors(box.coords, lumped.body.centroid)
    fe = [R.T @ B.toarray() for B in base_input_matrices(box, pairs)]
    ref = base_matrices(lumped, [BaseInput(*p) for p in pairs])
    for a, b in zip(fe, ref):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9 * np.abs(b).max())


def test_unknown_mount_and_missing_excitation_are_errors(tmp_path):
    path = excited_box(tmp_path)
    path.write_text(path.read_text().replace('mount = "m3"', 'mount = "m9"'))
    with pytest.raises(ModelError, match=r"excitation.inputs\[2\].mount: unknown mount 'm9'"):
        fe_excitation(load_fe_model(path))
    (tmp_path / "plain").mkdir()
    plain = write_box_model(tmp_path / "plain")
    with pytest.raises(ModelError, match=r"no \[excitation\] in .*box.toml"):
        fe_response(load_fe_model(plain))


@pytest.mark.parametrize("damping", ["coupled", "modal"])
def test_modal_with_residual_equals_the_direct_solve(box, direct, damping):
    # 30 modes reach 56 Hz, twice the band's top (30 Hz): the criterion is 1 % RMS;
    # measured 0.002 % (coupled) and 0.01 % (diagonal damping; the mounts' damping is light)
    res = fe_response(box, modes=30, damping=damping)
    for pc, ref in zip(res.points, direct.points):
        np.testing.assert_allclose(pc.fe.rms, ref.fe.rms, rtol=1e-2 if damping == "modal"
                                   else 5e-4)


def test_truncation_converges_without_the_residual(box, direct):
    # each band mode left out costs its resonance: the error falls as modes are added
    # (measured 86 %, 60 %, 26 %, 1.8 %, 0.008 %, 0.001 % for 8 ... 40 modes)
    ref = direct.points[0].fe.rms
    errors = [np.abs(fe_response(box, modes=n, residual=False).points[0].fe.rms / ref - 1).max()
              for n in (8, 12, 16, 20, 30, 40)]
    assert all(b <= a for a, b in itertools.pairwise(errors)), errors
    assert errors[0] > 0.5 and errors[-1] < 1e-4


def test_a_truncation_below_the_band_top_is_said(box, direct):
    # the modes kept must pass the top of the band: the residual correction is static, and
    # a truncated mode inside the band resonates.  8 modes of the box stop below 30 Hz, 40
    # pass it; the note says so only for the first, and the error it warns of is real
    few, many = fe_response(box, modes=8), fe_response(box, modes=40)
    assert few.fe.mode_frequencies_hz[-1] < 30.0 < many.fe.mode_frequencies_hz[-1]
    assert any("below the top of the excitation band" in n for n in few.notes)
    assert not any("below the top of the excitation band" in n for n in many.notes)
    assert not any("below the top of the excitation band" in n for n in direct.notes)
    ref = direct.points[0].fe.rms[:3]
    assert np.abs(few.points[0].fe.rms[:3] / ref - 1).max() > 10 * np.abs(
        many.points[0].fe.rms[:3] / ref - 1).max()


def test_residual_correction_is_exact_at_low_frequency(tmp_path):
    # as w -> 0 the response tends to the static K^-1 Kp, which the residual term supplies
    # in full whatever the number of modes kept: what is left is the damping of the
    # truncated modes, O(w); without the residual the static error of the 8-mode
    # truncation stays
    errors = []
    for start in (0.001, 0.01):
        model = load_fe_model(excited_box(tmp_path / str(start), start=start,
                                          stop=2 * start, step=start))
        ref = fe_response(model, method="direct").points[0].H_fe[0]
        with_res = fe_response(model, modes=8).points[0].H_fe[0]
        without = fe_response(model, modes=8, residual=False).points[0].H_fe[0]
        scale = np.abs(ref).max()
        errors.append((np.abs(with_res - ref).max() / scale,
                       np.abs(without - ref).max() / scale))
    (fine, fine_without), (coarse, coarse_without) = errors
    assert fine < 1e-5 and fine < 0.2 * coarse       # first order in w
    assert min(fine_without, coarse_without) > 1e-3


@pytest.fixture(scope="module")
def br400_excited():
    # the built-in cab as shipped: driver-seat point and the thesis's four inputs
    return load_fe_model(BR400 / "cab.toml")


def test_builtin_cab_carries_the_lumped_models_excitation_and_a_seat_point(br400_excited):
    # the built-in lumped BR-400 file is the independent source of the thesis inputs
    from cabdyn.lumped.loader import builtin_lumped_model_path, load_model

    lumped = load_model(builtin_lumped_model_path()).excitation
    exc = fe_excitation(br400_excited)
    assert [(i.mount, i.direction) for i in exc.inputs] == \
        [(i.mount, i.direction) for i in lumped.inputs]
    assert [i.psd for i in exc.inputs] == [i.psd for i in lumped.inputs] == [1.0] * 4
    # the thesis's 0.25 Hz grid, carried past the first structural modes to 80 Hz, and
    # the response on the resolved grid of the cab's resonances (docs/flexible-cab.md)
    np.testing.assert_allclose(exc.frequencies, np.arange(1, 321) * 0.25)
    assert exc.grid == "resolved" and lumped.grid == "excitation"
    (seat,) = br400_excited.point_attachments
    assert seat.point.name == "driver-seat" and seat.how == "set"
    nodes = br400_excited.coords[seat.nodes]
    # 0.45 m (cushion height) above the centre of the seat set's four floor nodes
    np.testing.assert_allclose(seat.point.position, nodes.mean(axis=0) + np.array([0.0, 0.45, 0.0]),
                               atol=1e-12)


def test_stiff_br400_seat_response_equals_the_lumped(br400_excited):
    # moduli x 1e5: the first structural mode moves from 31 Hz to ~9.4 kHz, so the FE cab
    # is the rigid cab of the lumped model (same mass matrix, same mounts): the issue asks
    # 0.2 % on the RMS; measured 0.006 % at most on the model's resolved grid (0.06 % on
    # the thesis's 0.25 Hz grid, where the peaks' sampling magnified the difference): the
    # residual of the 6 structural-free modes of a 9708-DOF model against a 6-DOF one
    res = fe_response(scale_stiffness(br400_excited, 1e5), modes=12)
    pc = res.points[0]
    np.testing.assert_allclose(pc.fe.rms, pc.lumped.rms, rtol=2e-3)
    np.testing.assert_allclose(pc.fe.weighted_rms, pc.lumped.weighted_rms, rtol=2e-3)
    assert abs(pc.fe.a_v / pc.lumped.a_v - 1) < 2e-3
    assert res.first_departure_hz() is None
    assert min(v for k, v in res.frac.items() if ":y|" in k) > 0.999


def test_frac_and_departure_of_known_responses():
    f = np.linspace(1.0, 50.0, 500)
    a = 1.0 / (1.0 - (f / 10.0) ** 2 + 0.1j * f / 10.0)
    assert frac(a, 2.0 * a) == pytest.approx(1.0)      # FRAC ignores scale
    assert departure(f, a, a) is None
    b = a * np.where(f > 20.0, 2.0, 1.0)               # doubles above 20 Hz
    # the third-octave band holding 20 Hz starts at 10^(12.5/10) = 17.8 Hz
    assert departure(f, b, a) == pytest.approx(10 ** 1.25)



def test_frac_and_departure_with_weights_are_quadratures_on_a_non_uniform_grid():
    # On a grid 8 times denser in 9-11 Hz (as a resolved grid is about a peak) the
    # trapezoid-weighted FRAC (0.99839) equals the FRAC of a uniform 200 001-point grid
    # (measured 1.6e-7, allowed 1e-5), where the plain sums, weighting the dense part
    # 8-fold, are 1.4e-3 off
    from cabdyn.lumped.resolved_grid import trapezoid_weights

    def pair(f):
        a = 1.0 / (1.0 - (f / 10.0) ** 2 + 0.1j * f / 10.0)
        return a, a * (1.0 + 0.02j * f) / (1.0 + 0.004 * f)

    uniform = np.linspace(1.0, 50.0, 200_001)
    f = np.unique(np.concatenate([np.linspace(1.0, 50.0, 981), np.linspace(9.0, 11.0, 801)]))
    want = frac(*pair(uniform))
    got = frac(*pair(f), weights=trapezoid_weights(f))
    assert got == pytest.approx(want, rel=1e-5)
    assert abs(frac(*pair(f)) / want - 1) > 1e-3
    a = pair(f)[0]
    assert departure(f, a, a, trapezoid_weights(f)) is None
    doubled = a * np.where(f > 20.0, 2.0, 1.0)
    assert departure(f, doubled, a, trapezoid_weights(f)) == pytest.approx(10 ** 1.25)


def test_response_cli_json_contract(tmp_path, capsys):
    path = excited_box(tmp_path, start=1.0, stop=20.0, step=1.0)
    assert main(["response", str(path), "--json", "--modes", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("frequencies_hz", "frac", "departure_hz", "seat", "floor", "points"):
        assert key in out
    for side in ("fe", "lumped"):
        assert set(out["seat"][side]) >= {"psd", "rms", "iso2631"}
        assert "a_v" in out["seat"][side]["iso2631"]
    assert "seat:y|m1:y" in out["frac"] and "seat:y|m1:y" in out["departure_hz"]
    assert len(out["seat"]["fe"]["psd"]["y"]) == len(out["frequencies_hz"]) == 20


def test_response_cli_reserved_point_name(tmp_path, capsys):
    path = excited_box(tmp_path, points=POINTS.replace('"seat"', '"frac"'))
    assert main(["response", str(path)]) == 2
    assert "points[0].name: point name 'frac' is reserved" in capsys.readouterr().err


def test_response_cli_defaults_to_the_builtin_cab(capsys, br400_excited):
    # 'cabdyn response' without FILE runs the built-in cab as shipped, like 'cabdyn run'
    assert main(["response", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert Path(out["model"]) == BR400 / "cab.toml"
    assert out["points"] == ["driver-seat"]
    assert out["inputs"] == ["front-left:y", "front-right:y", "rear:y", "rear:x"]
    ref = fe_response(br400_excited).points[0]
    # Same computation twice in one process; the multi-threaded sparse solver's
    # reductions are not bitwise repeatable, and the cab's lightly damped resonances
    # amplify that rounding to ~2e-12 relative in the RMS (measured): 1e-10.
    np.testing.assert_allclose([out["driver-seat"]["fe"]["rms"][d] for d in "xyz"],
                               ref.fe.rms[:3], rtol=1e-10)


def test_run_reports_the_response_at_the_points(tmp_path):
    # 'cabdyn run' on a model with [excitation] and [[points]]: results.json, the report
    # and a figure per point carry the response; the values are those of fe_response
    # called on the model directly (the box is small enough to be bitwise repeatable).
    from cabdyn import pipeline

    path = excited_box(tmp_path / "model")
    out = tmp_path / "run"
    labels = []
    pipeline.run(path, out, limit_scale=None, workers=0,
                 progress=lambda done, total, label: labels.append(label))
    # the response's step ends with its files (results.json, the point figures): the
    # cross-check charts drawn after them are a step of their own
    steps = [s for s in ("response at the points (FE and lumped)", "cross-check charts",
                         "ParaView files") if s in labels]
    assert [labels.index(s) for s in steps] == sorted(labels.index(s) for s in steps)
    assert len(steps) == 3
    data = json.loads((out / "results.json").read_text())["response"]
    ref = fe_response(load_fe_model(path))
    assert data["inputs"] == list(ref.inputs) and data["method"] == "modal"
    for pc in ref.points:
        got = data["points"][pc.attachment.point.name]
        np.testing.assert_allclose(got["fe"]["a_v"], pc.fe.a_v, rtol=1e-12)
        np.testing.assert_allclose(got["lumped"]["a_v"], pc.lumped.a_v, rtol=1e-12)
        np.testing.assert_allclose([got["fe"]["rms"][d] for d in "xyz"], pc.fe.rms[:3],
                                   rtol=1e-12)
        assert (out / "response" / f"{pc.attachment.point.name}.png").is_file()
    md = (out / "report.md").read_text()
    assert "## Response at the points: flexible against rigid cab" in md
    assert f"a_v = {ref.points[0].fe.a_v:.4g} m/s^2 on the flexible cab" in md


def test_run_without_excitation_has_no_response(tmp_path):
    from cabdyn import pipeline

    (tmp_path / "model").mkdir()
    path = write_box_model(tmp_path / "model")
    out = tmp_path / "run"
    pipeline.run(path, out, limit_scale=None, workers=0)
    assert "response" not in json.loads((out / "results.json").read_text())
    assert "Response at the points" not in (out / "report.md").read_text()
    assert not (out / "response").exists()


def _dense_count_below(model, f_hz: float) -> int:
    """Natural frequencies of ``model`` on its mounts below ``f_hz``, from the dense
    generalized eigenvalues of the reduced matrices (independent of the Sturm count)."""
    import scipy.linalg as sla

    K, M, fixed = build_system(model).reduced()
    keep = ~fixed
    lam = sla.eigh(K[keep][:, keep].toarray(), M[keep][:, keep].toarray(), eigvals_only=True)
    return int(np.sum(lam < (2 * np.pi * f_hz) ** 2))


def test_run_response_superposes_the_modes_below_1_25_times_the_band_top(tmp_path):
    # The run's response superposes every mode below RESPONSE_FACTOR = 1.25 times the band
    # top, at least 30: on 0.5-80 Hz the box (492 unknowns) has 39 below 100 Hz by its
    # dense eigenvalues (next one 104.5 Hz), on 0.5-30 Hz fewer than 30 below 37.5 Hz.
    # It equals fe_response with as many modes (two solves of one pencil: 1e-12).
    from cabdyn import pipeline

    assert pipeline.RESPONSE_FACTOR == 1.25
    for stop in (80.0, 30.0):
        model = load_fe_model(excited_box(tmp_path / f"b{stop:g}", stop=stop))
        below = _dense_count_below(model, 1.25 * stop)
        want = min(max(below, 30), pipeline.MAX_RESPONSE_MODES)
        assert (below, want) == ((39, 39) if stop == 80.0 else (below, 30))
        assert pipeline.response_mode_count(model, build_system(model)) == want
        got = pipeline.point_response(pipeline.analyse(model))
        assert got.fe.modes == want
        if below >= 30:
            assert got.fe.mode_frequencies_hz[-1] < 1.25 * stop
        ref = fe_response(model, modes=want)
        np.testing.assert_allclose(got.points[0].fe.a_v, ref.points[0].fe.a_v, rtol=1e-12)


def test_run_solves_the_response_modes_with_the_cross_check_ones(tmp_path, monkeypatch):
    # analyse(response=True), as a run calls it, asks one eigen-solve for the response's
    # modes (39 on 0.5-80 Hz: those below 100 Hz) and cross-checks the lowest 24 of them;
    # the response then superposes those 39 with no second solve and no factorisation of
    # K (the residual correction's K^-1 B comes from the eigen-solve's factor).  Against
    # separate solves: the same pencil solved twice by Lanczos agrees to rounding
    # (measured 2e-13 on the frequencies, 0 on a_v), so 1e-9 bounds the solver's
    # tolerance, not a missing or different mode.
    from cabdyn import pipeline

    model = load_fe_model(excited_box(tmp_path / "b", stop=80.0))
    plain = pipeline.analyse(model)
    solves = []
    solve = pipeline.fe_modes
    monkeypatch.setattr(pipeline, "fe_modes",
                        lambda m, s, k, **kw: (solves.append(k), solve(m, s, k, **kw))[1])
    merged = pipeline.analyse(model, response=True)
    assert solves == [39] and merged.response_modes == 39
    assert merged.solved_modes.frequencies_hz.size == 39
    # the solve's Sturm check is the count made for the response (100 Hz), not its own
    assert merged.solved_modes.sturm.checkpoint == pytest.approx((2 * np.pi * 100.0) ** 2)
    assert merged.solved_modes.sturm.passed and merged.solved_modes.static.converged
    assert merged.fe_modes.frequencies_hz.size == plain.fe_modes.frequencies_hz.size == 24
    np.testing.assert_allclose(merged.fe_modes.frequencies_hz, plain.fe_modes.frequencies_hz,
                               rtol=1e-9)
    np.testing.assert_allclose(merged.comparison.mac, plain.comparison.mac, atol=1e-9)
    monkeypatch.setattr(pipeline, "fe_modes", solve)
    from cabdyn.fem import response as fem_response

    monkeypatch.setattr(fem_response, "solve_modes", None)  # a second solve would fail
    monkeypatch.setattr(fem_response, "factorize", None)  # and so would a factor of K
    got = pipeline.point_response(merged)
    monkeypatch.undo()
    ref = fe_response(model, modes=39)
    assert got.fe.modes == 39 and got.fe.notes == ()
    np.testing.assert_allclose(got.points[0].fe.a_v, ref.points[0].fe.a_v, rtol=1e-9)
    np.testing.assert_allclose(got.fe.transmissibility, ref.fe.transmissibility, rtol=1e-9,
                               atol=1e-9 * np.abs(ref.fe.transmissibility).max())


def test_run_response_checks_its_modes_against_those_to_the_band_top(tmp_path, monkeypatch):
    # The convergence check: a_v and the RMS with the modes up to the band top (their own
    # residual correction) against all superposed, both from one solve; equal to a separate
    # superposition of the lowest k_top modes (1e-12: the same arithmetic on leading
    # blocks).  An a_v change over CONVERGENCE_RTOL is a note.
    from cabdyn import flexresponse, pipeline

    model = load_fe_model(excited_box(tmp_path / "b", stop=80.0))
    result = pipeline.analyse(model, response=True)
    got = pipeline.point_response(result)
    conv = got.convergence
    modes = result.solved_modes
    k_top = int(np.sum(modes.frequencies_hz <= 80.0))
    assert (conv.modes, conv.modes_to_top, conv.band_top_hz) == (39, k_top, 80.0)
    exc = fe_excitation(model)
    top = flexresponse.response_from_modes(model, result.system, modes.lowest(k_top),
                                           result.lumped, exc)
    for pc, pt in zip(got.points, top.points):
        name = pc.attachment.point.name
        assert conv.a_v_change[name] == pytest.approx(abs(pt.fe.a_v / pc.fe.a_v - 1),
                                                      rel=1e-9, abs=1e-13)
        for d, dof in enumerate(("x", "y", "z")):
            assert conv.rms_change[name][dof] == pytest.approx(
                abs(pt.fe.rms[d] / pc.fe.rms[d] - 1), rel=1e-9, abs=1e-13)
    largest = max([*conv.a_v_change.values(),
                   *(v for d in conv.rms_change.values() for v in d.values())])
    assert conv.largest == largest
    # the check is on a_v (the RMS changes are reported only)
    assert conv.largest_a_v == max(conv.a_v_change.values())
    assert (conv.note() is None) == (conv.largest_a_v <= flexresponse.CONVERGENCE_RTOL)
    # with no solved mode above the top there is nothing to compare: no check, no claim
    below = flexresponse.response_from_modes(model, result.system, modes.lowest(k_top),
                                             result.lumped, exc, check_hz=80.0)
    assert below.convergence is None
    monkeypatch.setattr(flexresponse, "CONVERGENCE_RTOL", 0.5 * conv.largest_a_v)
    noted = pipeline.point_response(result)
    assert any("may not have converged in its modes" in n for n in noted.notes)


def test_run_prints_the_response_notes(tmp_path, monkeypatch, capsys):
    # cabdyn run says on the terminal what its response's notes say in results.json (a
    # tolerance of 0 makes the mode-convergence check note whatever the modes add)
    from cabdyn import flexresponse

    monkeypatch.setattr(flexresponse, "CONVERGENCE_RTOL", 0.0)
    out = tmp_path / "out"
    model = excited_box(tmp_path / "b", stop=80.0)
    assert main(["run", str(model), "--out", str(out), "--workers", "0", "--no-limit"]) == 0
    notes = json.loads((out / "results.json").read_text())["response"]["notes"]
    assert any("may not have converged in its modes" in n for n in notes)
    err = capsys.readouterr().err.splitlines()
    assert all(f"cabdyn: note: response: {n}" in err for n in notes)


def test_point_figure_states_the_rms_weighted_rms_and_a_v(tmp_path):
    # The figure's legend and title carry the response's own numbers (RMS by the
    # trapezoid, ISO 2631-1 weighted RMS, a_v), formatted to 3 significant digits.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    from cabdyn.flexplots import plot_point_comparison, point_figure

    result = fe_response(load_fe_model(excited_box(tmp_path / "model")))
    pc = result.points[0]
    fig = point_figure(result.frequencies, pc, result.lumped.axes.motion_names,
                       weightings=result.weightings)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for k in range(3):
        for side, loc in (("FE", pc.fe), ("lumped", pc.lumped)):
            want = (f"{side}: RMS {loc.rms[k]:.3g}, {result.weightings[k]} "
                    f"{loc.weighted_rms[k]:.3g}")
            assert sum(label.endswith(want) for label in labels) == 1
    assert f"a_v {pc.fe.a_v:.3g} m/s$^2$ flexible, {pc.lumped.a_v:.3g}" in ax.get_title()
    # the legend sits inside the axes, above every curve (the headroom of 30 x the peak)
    top = max(line.get_ydata().max() for line in ax.get_lines())
    assert ax.get_ylim()[1] >= 29.9 * top
    # the fixed layout holds every text: title, axis labels, tick labels and legend lie
    # inside the figure (1 pixel of slack for antialiased edges)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()  # places the axis labels and ticks
    renderer = canvas.get_renderer()
    texts = [ax.title, ax.xaxis.label, ax.yaxis.label, ax.get_legend()]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    xticks = [t for t in ax.get_xticklabels()
              if t.get_visible() and t.get_text() and x0 <= t.get_position()[0] <= x1]
    yticks = [t for t in ax.get_yticklabels()
              if t.get_visible() and t.get_text() and y0 <= t.get_position()[1] <= y1]
    assert len(xticks) >= 4 and len(yticks) >= 3  # the labels the margins must hold
    texts += xticks + yticks
    width, height = canvas.get_width_height()
    for t in texts:
        box = t.get_window_extent(renderer)
        assert box.x0 >= -1 and box.y0 >= -1 and box.x1 <= width + 1 and box.y1 <= height + 1, t
    # the file is that figure's pixels: 8 x 5 in at 120 dpi
    out = plot_point_comparison(result.frequencies, pc, result.lumped.axes.motion_names,
                                tmp_path / "p.png", weightings=result.weightings)
    assert Image.open(out).size == (960, 600)


def test_modal_damping_is_projected_on_the_damped_dofs_only():
    # phi^T C phi from the rows and columns C touches equals the full product (a sum of
    # the same terms, less the zeros: rounding only, 1e-13 relative for O(1) entries).
    import scipy.sparse as sp

    from cabdyn.fem.response import _projected

    rng = np.random.default_rng(3)
    n, k = 400, 7
    rows = rng.choice(n, 12, replace=False)
    dense = np.zeros((n, n))
    block = rng.normal(size=(12, 12))
    dense[np.ix_(rows, rows)] = block + block.T
    phi = rng.normal(size=(n, k))
    got = _projected(sp.csr_matrix(dense), phi)
    np.testing.assert_allclose(got, phi.T @ dense @ phi, rtol=1e-13, atol=1e-12)
    assert _projected(sp.csr_matrix((n, n)), phi).shape == (k, k)


def _sparse_free_system(rng, n=80, m=2, n_out=6):
    """A FreeSystem whose inputs, damping and outputs touch a few of its ``n`` unknowns,
    as the mounts and points of a cab do, and a stiffness with every unknown coupled."""
    import scipy.sparse as sp

    from cabdyn.fem.response import FreeSystem

    A = rng.normal(size=(n, n))
    K = A @ A.T + n * np.eye(n)                  # SPD, full: K^-1 B reaches every unknown
    M = np.diag(rng.uniform(0.5, 2.0, n))
    few = rng.choice(n, 6, replace=False)
    C = np.zeros((n, n))
    block = rng.normal(size=(6, 6))
    C[np.ix_(few, few)] = block @ block.T
    H = np.zeros((n, n))
    H[few[0], few[0]] = 0.3 * K[few[0], few[0]]
    inputs = []
    for scale in (1.0, 0.01, 0.05):
        B = np.zeros((n, m))
        B[rng.choice(n, 3, replace=False)] = scale * rng.normal(size=(3, m))
        inputs.append(B)
    P = np.zeros((n_out, n))
    P[:, rng.choice(n, 4, replace=False)] = rng.normal(size=(n_out, 4))
    fs = FreeSystem(sp.csr_matrix(K), sp.csr_matrix(M), sp.csr_matrix(C), sp.csr_matrix(H),
                    *inputs, sp.csr_matrix(P), np.arange(n))
    return fs, K, M, C, H, inputs, P


@pytest.mark.parametrize("damping", ["coupled", "modal"])
def test_modal_superposition_on_the_touched_rows_equals_the_dense_sum(damping):
    # The superposition reads the modes only at the unknowns its inputs, damping and
    # outputs touch (fem.response._touched). Reference: every product taken in full with
    # dense matrices, per frequency, K^-1 by a dense solve. Both are sums of the same
    # terms (the rows left out hold zeros) solved by the same LU of k x k systems whose
    # condition is at most ~1e3 on this grid: 1e-12 relative leaves room over rounding.
    import scipy.linalg

    from cabdyn.fem.response import _touched, modal_superposition

    rng = np.random.default_rng(11)
    fs, K, M, C, H, (Kp, Cp, Hp), P = _sparse_free_system(rng)
    assert _touched(fs).size < K.shape[0] // 4
    lam_all, vec = scipy.linalg.eigh(K, M)
    k = 12
    phi, lam = vec[:, :k], lam_all[:k]
    f = np.linspace(0.1, 1.2, 23) * np.sqrt(lam[-1]) / (2 * np.pi)
    got = modal_superposition(fs, f, phi, lam, damping=damping)
    Cm, Hm = phi.T @ C @ phi, phi.T @ H @ phi
    if damping == "modal":
        Cm, Hm = np.diag(np.diag(Cm)), np.diag(np.diag(Hm))
    Kinv = np.linalg.inv(K)
    flex = Kinv - phi @ np.diag(1 / lam) @ phi.T
    ref = np.empty_like(got.transmissibility)
    for i, w in enumerate(2 * np.pi * f):
        rhs = Kp + 1j * (w * Cp + Hp)
        Z = np.diag(lam) - w**2 * np.eye(k) + 1j * (w * Cm + Hm)
        ref[i] = P @ phi @ np.linalg.solve(Z, phi.T @ rhs) + P @ flex @ rhs
    scale = np.abs(ref).max()
    np.testing.assert_allclose(got.transmissibility, ref, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("damping", ["coupled", "modal"])
def test_many_frequencies_are_summed_from_poles_and_residues_within_the_check(
        damping, monkeypatch):
    # From POLE_MIN_FREQUENCIES on, the superposition sums the modal system's poles and
    # residues (one eigendecomposition) instead of solving it per frequency. Reference: the
    # dense per-frequency sum of the test above, on 2 401 frequencies through the modes.
    # The sum is kept only within POLE_RTOL (1e-8 of each entry's largest value) of the
    # solve at the checked frequencies (every 32nd and each entry's peak); against the
    # dense sum at every frequency it was measured at 8e-13 and 8e-14 here (3e-10 on the
    # 60-mode BR-400), so 1e-8 holds everywhere.  With the check made impossible
    # (POLE_RTOL = 0) the result is the solve's, to the bit.
    import scipy.linalg

    import cabdyn.fem.response as response

    rng = np.random.default_rng(13)
    fs, K, M, C, H, (Kp, Cp, Hp), P = _sparse_free_system(rng)
    lam_all, vec = scipy.linalg.eigh(K, M)
    k = 12
    phi, lam = vec[:, :k], lam_all[:k]
    f = np.linspace(0.1, 1.2, 2401) * np.sqrt(lam[-1]) / (2 * np.pi)
    assert f.size >= response.POLE_MIN_FREQUENCIES
    calls = []
    real = response._pole_residue
    monkeypatch.setattr(response, "_pole_residue", lambda *a: calls.append(1) or real(*a))
    got = response.modal_superposition(fs, f, phi, lam, damping=damping, truncate=7)
    assert len(calls) == 2  # all modes and the truncated set
    Cm, Hm = phi.T @ C @ phi, phi.T @ H @ phi
    if damping == "modal":
        Cm, Hm = np.diag(np.diag(Cm)), np.diag(np.diag(Hm))
    flex = np.linalg.inv(K) - phi @ np.diag(1 / lam) @ phi.T
    ref = np.empty_like(got.transmissibility)
    for i, w in enumerate(2 * np.pi * f):
        rhs = Kp + 1j * (w * Cp + Hp)
        Z = np.diag(lam) - w**2 * np.eye(k) + 1j * (w * Cm + Hm)
        ref[i] = P @ phi @ np.linalg.solve(Z, phi.T @ rhs) + P @ flex @ rhs
    scale = np.abs(ref).max(axis=0)
    assert np.max(np.abs(got.transmissibility - ref) / scale) < 1e-8
    monkeypatch.setattr(response, "POLE_RTOL", 0.0)
    solved = response.modal_superposition(fs, f, phi, lam, damping=damping, truncate=7)
    monkeypatch.setattr(response, "POLE_MIN_FREQUENCIES", f.size + 1)
    plain = response.modal_superposition(fs, f, phi, lam, damping=damping, truncate=7)
    assert np.array_equal(solved.transmissibility, plain.transmissibility)
    assert np.array_equal(solved.truncated, plain.truncated)


def test_modes_on_another_numbering_are_read_through_shape_rows():
    # shape_rows gives the row of each free unknown in the shapes (FEModes has them on the
    # full numbering): the same numbers as the shapes on the free unknowns, so the same
    # result to the bit; the truncated superposition is that of the lowest modes alone
    # (the leading blocks of the same projections; 1e-13: the projections onto all k modes
    # and onto k_t of them may round apart in the last bit).
    import scipy.linalg

    from cabdyn.fem.response import modal_superposition

    rng = np.random.default_rng(12)
    fs, K, M, *_ = _sparse_free_system(rng)
    n = K.shape[0]
    lam_all, vec = scipy.linalg.eigh(K, M)
    k, k_t = 10, 6
    phi, lam = vec[:, :k], lam_all[:k]
    full = rng.normal(size=(3 * n, k))         # a larger numbering; free unknown i at rows[i]
    rows = rng.choice(3 * n, n, replace=False)
    full[rows] = phi
    f = np.linspace(0.2, 1.1, 17) * np.sqrt(lam[-1]) / (2 * np.pi)
    plain = modal_superposition(fs, f, phi, lam, truncate=k_t)
    read = modal_superposition(fs, f, full, lam, truncate=k_t, shape_rows=rows)
    np.testing.assert_array_equal(read.transmissibility, plain.transmissibility)
    np.testing.assert_array_equal(read.truncated, plain.truncated)
    alone = modal_superposition(fs, f, phi[:, :k_t], lam[:k_t])
    np.testing.assert_allclose(plain.truncated, alone.transmissibility, rtol=1e-13,
                               atol=1e-13 * np.abs(alone.transmissibility).max())
    with pytest.raises(ValueError, match="shape_rows"):
        modal_superposition(fs, f, full, lam, shape_rows=rows[:-1])


def test_dynamic_stiffness_in_place_is_the_expression():
    # The n_f x k x k matrices filled in place hold the numbers of the plain expression.
    from cabdyn.fem.response import _dynamic_stiffness

    rng = np.random.default_rng(13)
    k = 9
    lam = np.sort(rng.uniform(1.0, 100.0, k))
    Cm, Hm = rng.normal(size=(k, k)), rng.normal(size=(k, k))
    w = np.linspace(0.0, 12.0, 7)[:, None, None]
    expected = np.diag(lam) - w**2 * np.eye(k) + 1j * (w * Cm + Hm)
    np.testing.assert_array_equal(_dynamic_stiffness(lam, Cm, Hm, w), expected)


def test_rows_with_entries_are_those_of_nonzero_absolute_sum():
    # Reference: the absolute row sums the free unknowns were found by before (scipy sums
    # duplicates first); stored zeros, a NaN, empty rows (also the last ones) and a row of
    # +x, -x duplicates, which cancel.
    import scipy.sparse as sp

    from cabdyn.fem.response import _rows_with_entries

    # rows: 0 one entry; 1 two stored zeros; 2 empty; 3 NaN; 4 +2, -2 at one column; 5 one
    # entry; 6, 7 empty
    A = sp.csr_matrix((np.array([1.0, 0.0, 0.0, np.nan, 2.0, -2.0, 3.0]),
                       np.array([0, 1, 2, 3, 4, 4, 0]), np.array([0, 1, 3, 3, 4, 6, 7, 7, 7])),
                      shape=(8, 8))
    data = A.data.copy()
    got = _rows_with_entries(A)
    np.testing.assert_array_equal(A.data, data)          # the duplicates summed in a copy
    expected = np.asarray(abs(A.copy()).sum(axis=1)).ravel() != 0
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(expected, [1, 0, 0, 1, 0, 1, 0, 0])
    B = A.copy()
    B.sum_duplicates()
    np.testing.assert_array_equal(_rows_with_entries(B), expected)
    assert not _rows_with_entries(sp.csr_matrix((3, 3))).any()


def test_free_system_shares_a_canonical_matrix_and_copies_one_with_zeros(box):
    # With every unknown free the subset is the matrix itself: shared when it has nothing
    # the copy would change (canonical, no stored zero), else copied without its zeros.
    # Reference: the copy T^T A T [free][:, free] the free system always made.
    from dataclasses import replace

    import scipy.sparse as sp

    from cabdyn.fem.response import free_system

    system = build_system(box)
    exc = fe_excitation(box)
    pairs = [(i.mount, i.direction) for i in exc.inputs]
    Kp, Cp, Hp = base_input_matrices(box, pairs)
    P = point_output_matrix(box.coords, box.point_attachments)
    red = system.reduction
    assert red.identity and not red.fixed.any()

    def expected(A):
        A = sp.csr_matrix(red.reduce(A))[fs.dofs][:, fs.dofs]
        A.eliminate_zeros()
        return A

    fs = free_system(system, Kp, Cp, Hp, P)
    assert fs.dofs.size == system.ndof
    assert np.shares_memory(fs.K.data, system.K.data)
    for got, A in ((fs.K, system.K), (fs.M, system.M), (fs.C, system.C), (fs.H, system.H)):
        ref = expected(A)
        np.testing.assert_array_equal(got.indptr, ref.indptr)
        np.testing.assert_array_equal(got.indices, ref.indices)
        np.testing.assert_array_equal(got.data, ref.data)
    K0 = system.K.copy()
    K0.data[K0.indptr[5]] = 0.0                # a stored zero: the copy drops it
    zeroed = free_system(replace(system, K=K0), Kp, Cp, Hp, P)
    assert not np.shares_memory(zeroed.K.data, K0.data)
    assert zeroed.K.nnz == K0.nnz - 1 and (zeroed.K != K0).nnz == 0


def test_residual_correction_from_the_eigen_solve_factor_equals_a_factor_of_k_on_the_br400():
    # The shipped cab: K^-1 B refined with the run's factor of K - sigma M (and its 63
    # Lanczos modes) against the factorisation of K the residual correction made before.
    # Both are backward stable (backward errors 6e-17 and 4e-17); measured a_v 2.9e-13 and
    # RMS 4.5e-13 apart, so 1e-10 is the bound with room, not the solver's limit.
    from dataclasses import replace

    from cabdyn import pipeline
    from cabdyn.flexresponse import response_from_modes

    model = pipeline.load_model(pipeline.builtin_fe_model_path())
    result = pipeline.analyse(model, response=True)
    solved = result.solved_modes or result.fe_modes
    assert solved.static.method == "refined" and solved.static.converged
    got = pipeline.point_response(result)
    assert got.fe.notes == ()
    ref = response_from_modes(model, result.system,
                              replace(solved, static=None).lowest(result.response_modes),
                              result.lumped, fe_excitation(model))
    for a, b in zip(got.points, ref.points):
        np.testing.assert_allclose(a.fe.a_v, b.fe.a_v, rtol=1e-10)
        np.testing.assert_allclose(a.fe.rms, b.fe.rms, rtol=1e-10)
        np.testing.assert_allclose(a.fe.weighted_rms, b.fe.weighted_rms, rtol=1e-10)


def test_a_static_solution_that_fails_its_check_is_made_afresh_with_a_note(box):
    # A static solution off by 1e-6 relative has a backward error far above STATIC_CHECK:
    # the residual correction factorises K as without one and says so.
    from cabdyn.fem.response import modal_superposition

    system = build_system(box)
    exc = fe_excitation(box)
    from cabdyn.flexresponse import base_excited_system

    fs = base_excited_system(box, system, exc)
    from cabdyn.fem.modal import solve_modes

    res = solve_modes(fs.K, fs.M, 30)
    B = np.hstack([fs.Kp, fs.Cp, fs.Hp])
    exact = np.linalg.solve(fs.K.toarray(), B)
    f = exc.frequencies
    plain = modal_superposition(fs, f, res.shapes, res.eigenvalues)
    good = modal_superposition(fs, f, res.shapes, res.eigenvalues, static=exact)
    bad = modal_superposition(fs, f, res.shapes, res.eigenvalues, static=exact * (1 + 1e-6))
    assert plain.notes == () == good.notes
    assert len(bad.notes) == 1 and "K was factorised afresh" in bad.notes[0]
    np.testing.assert_array_equal(bad.transmissibility, plain.transmissibility)
    np.testing.assert_allclose(good.transmissibility, plain.transmissibility, rtol=1e-9,
                               atol=1e-9 * np.abs(plain.transmissibility).max())


def _resolved_box(tmp_path):
    path = excited_box(tmp_path)
    path.write_text(path.read_text().replace("[excitation]\n", '[excitation]\ngrid = "resolved"\n'))
    return load_fe_model(path)


def test_resolved_grid_converges_where_uniform_grids_do_not(tmp_path, monkeypatch):
    # The box's flexible modes are barely damped by the mounts (damping ratios of 2e-6 to
    # 5e-3 on its superposed modes): their peaks are 1e-5 Hz wide and carry much of the
    # response.  The resolved grid (4 517 points) converges: 481 instead of 121 points per
    # peak change the mean squares by 3e-5 (measured); allowed 3e-4.  Uniform grids of the
    # same band do not: 0.5 Hz (60 points) and 0.01 Hz (2 951 points) put the seat's FE
    # a_v 79 and 70 % low (measured; the lumped model, damped at 0.45-0.97 %, is within
    # 5.4e-5 already at 0.01 Hz).  The slow test below checks against quadrature.
    import cabdyn.lumped.resolved_grid as rg

    box = _resolved_box(tmp_path)
    res = fe_response(box)
    assert res.grid == "resolved" and not [n for n in res.notes if "error estimate" in n]
    assert res.frequencies.size == res.fe.transmissibility.shape[0] > 4000
    monkeypatch.setattr(rg, "PEAK_POINTS", 481)
    monkeypatch.setattr(rg, "BASE_POINTS", 401)
    fine = fe_response(box)
    for a, b in zip(res.points, fine.points):
        for side in ("fe", "lumped"):
            np.testing.assert_allclose(getattr(a, side).rms ** 2, getattr(b, side).rms ** 2,
                                       rtol=3e-4)
    monkeypatch.undo()
    exc = fe_excitation(box)
    for step in (0.5, 0.01):
        f = np.arange(0.5, 30.0 + step / 2, step)
        uniform = fe_response(box, excitation=exc.replace(frequencies=f, grid="excitation"))
        assert uniform.points[0].fe.a_v < 0.5 * res.points[0].fe.a_v


@pytest.mark.slow
def test_resolved_grid_matches_adaptive_quadrature_on_the_box(tmp_path):
    # Independent reference: scipy's adaptive Gauss-Kronrod quadrature (quad_vec, relative
    # tolerance 1e-10) of the same PSDs, evaluated point by point from the same modes, with
    # break points at every pole and at 1, 3, ..., 1000 half-widths either side (without
    # them it steps over the 1e-5 Hz wide peaks: 40-65 % low in x and z).  Measured: the
    # twelve mean squares (two points x six DOFs) within 1.6e-4; allowed 5e-4 (above the
    # 1e-4 level of the extrapolation's own error on the BR-400).  About a minute.
    import scipy.integrate as integrate

    from cabdyn.fem.modal import solve_modes
    from cabdyn.fem.response import modal_poles, modal_superposition
    from cabdyn.flexresponse import DEFAULT_MODES, base_excited_system
    from cabdyn.lumped.excitation import input_spectral_matrix
    from cabdyn.lumped.random import output_psd

    box = _resolved_box(tmp_path)
    res = fe_response(box)
    exc = fe_excitation(box)
    fs = base_excited_system(box, build_system(box), exc)
    modes = solve_modes(fs.K, fs.M, DEFAULT_MODES, zero_tol_hz=box.modes.zero_tolerance_hz)
    up = modal_poles(fs, modes.shapes, modes.eigenvalues)
    up = up[up.imag > 0]
    fd, gamma = up.imag / (2 * np.pi), -up.real / (2 * np.pi)
    lo, hi = exc.frequencies[0], exc.frequencies[-1]
    steps = np.array([0, 1, 3, 10, 30, 100, 300, 1000])
    breaks = (fd[:, None] + gamma[:, None] * np.concatenate([steps, -steps[1:]])).ravel()
    breaks = np.unique(breaks[(breaks > lo) & (breaks < hi)])

    def psd(x):
        H = modal_superposition(fs, np.array([x]), modes.shapes,
                                modes.eigenvalues).transmissibility
        S = input_spectral_matrix(exc.replace(frequencies=np.array([x])), {})
        return np.concatenate([output_psd(H[:, :6], S)[0], output_psd(H[:, 6:12], S)[0]])

    ref, _ = integrate.quad_vec(psd, lo, hi, points=list(breaks), epsrel=1e-10, limit=50000)
    got = np.concatenate([pc.fe.rms for pc in res.points]) ** 2
    np.testing.assert_allclose(got, ref, rtol=5e-4)
