"""Resolved grids: the RMS integrals of lightly damped designs on a grid per design."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from cabdyn.core.errors import ModelError
from cabdyn.lumped import resolved_grid
from cabdyn.lumped.assembly import assemble_batch, base_matrices_batch
from cabdyn.lumped.excitation import (
    Excitation,
    ExcitationInput,
    TerrainPSD,
    input_spectral_matrix,
)
from cabdyn.lumped.frf import transmissibility
from cabdyn.lumped.loader import builtin_lumped_model_path, load_model, model_from_dict
from cabdyn.lumped.random import mount_longitudinal
from cabdyn.lumped.resolved_grid import (
    BASE_POINTS,
    PEAK_POINTS,
    REACH,
    input_factor,
    resolved_auto_spectra,
    resolved_frequencies,
)
from cabdyn.lumped.select import assess, select
from cabdyn.lumped.selection_spec import ConstraintSpec, Selection, Variable
from cabdyn.lumped.variants import apply_variant
from examples.br400_selection import THESIS, terrain_model

M, K, ZETA = 100.0, 1.0e5, 1.0e-3      # vertical f_n = 5.03 Hz, zeta = 0.1 %
C = 2.0 * ZETA * math.sqrt(K * M)
G0 = 1.0                              # flat acceleration PSD [(m/s^2)^2/Hz]
ONE_DOF = {
    "body": {"mass": M, "centroid": [0.0, 0.0, 0.0],
             "inertia": [[10.0, 0, 0], [0, 10.0, 0], [0, 0, 10.0]]},
    "mounts": [{"name": "m", "position": [0.0, 0.0, 0.0],
                "stiffness": [4 * K, K, 4 * K], "damping": [C, C, C],
                "rotational_stiffness": [1.0e5, 1.0e5, 1.0e5]}],
    "excitation": {"frequencies": {"start": 0.5, "stop": 60.0, "step": 0.05},
                   "inputs": [{"mount": "m", "direction": "y", "psd": G0}]},
}


def _selection(grid: str, objective: str = "rms") -> Selection:
    var = Variable("mounts.*.stiffness_scale", (0.5, 2.0), None, "v")
    return Selection(objective, "centroid", "y" if objective == "rms" else None, (var,),
                     (ConstraintSpec("mount_stroke", 1.0, "s"),), grid=grid)


def _white_noise_reference(lo: float, hi: float) -> tuple[float, float]:
    """RMS absolute acceleration and 3 x RMS relative displacement of the vertical 1-DOF
    under a white base acceleration of one-sided PSD ``G0`` over ``[lo, hi]`` Hz, in
    closed form.

    With ``r = w / w_n`` the absolute transmissibility is ``T = (1 + 2 j zeta r) /
    (1 - r^2 + 2 j zeta r)`` and the relative displacement per unit base acceleration
    ``H = -1 / (w_n^2 - w^2 + 2 j zeta w_n w)``.  Over ``0 < f < inf`` (the standard
    integral of a second-order rational function, e.g. Newland, *Random Vibrations*,
    Appendix 1): ``int |T|^2 df = w_n (1 + 4 zeta^2) / (8 zeta)`` and ``int |H|^2 df =
    1 / (8 zeta w_n^3)``.  The parts outside the band are taken off with their leading
    terms, ``|T|^2 ~ 1 + 2 r^2`` and ``|H|^2 ~ 1 / w_n^4`` below ``lo``, ``|T|^2 ~
    (4 zeta^2 r^2 + 1) / r^4`` and ``|H|^2 ~ 1 / w^4`` above ``hi``; the next terms are
    below 1e-9 of the totals for ``lo = 0.01 f_n``, ``hi = 40 f_n``.
    """
    wn = math.sqrt(K / M)
    fn = wn / (2 * math.pi)
    acc = (wn * (1 + 4 * ZETA**2) / (8 * ZETA)
           - lo * (1 + 2 * (lo / fn) ** 2 / 3)
           - 4 * ZETA**2 * fn**2 / hi - fn**4 / (3 * hi**3))
    rel = (1 / (8 * ZETA * wn**3) - lo / wn**4
           - 1 / (3 * (2 * math.pi) ** 4 * hi**3))
    return math.sqrt(G0 * acc), 3.0 * math.sqrt(G0 * rel)


def _white_noise_model(lo: float, hi: float, step: float):
    data = copy.deepcopy(ONE_DOF)
    data["excitation"]["frequencies"] = {"start": lo, "stop": hi, "step": step}
    return model_from_dict(data)


def test_resolved_grid_matches_the_closed_form_white_noise_response_of_a_one_dof(
        monkeypatch) -> None:
    # zeta = 0.1 % at f_n = 5.03 Hz: the half-power bandwidth 2 zeta f_n = 0.010 Hz is a
    # fifth of the file's 0.05 Hz step. The resolved grid's integral is Richardson's
    # extrapolation of the trapezoid, whose error is second order in the clustering step
    # (measured: 61, 121, 241, 481 points per peak give +3.9e-3, +1.0e-3, +2.7e-4,
    # +6.7e-5 without the extrapolation, +4.6e-4, +7.6e-5, +1.2e-5, +1.4e-6 with it).
    # So: within 2e-4 of the closed form (2.6 times the measured 7.6e-5; well below the
    # per-cent differences the selection ranks), and doubling the points per peak must
    # divide the error by more than the factor 4 of a second-order rule (measured 6.3),
    # i.e. the leading error term is cancelled.  On the excitation grid alone the same
    # integrals are off by more than 10 % (the peak falls between grid points), so the
    # test fails if the clustering does not act.
    lo, hi = 0.05, 200.0
    model = _white_noise_model(lo, hi, 0.05)
    rms, stroke = _white_noise_reference(lo, hi)
    obj, cons = assess(model, _selection("resolved"), {})
    err = np.array([obj / rms - 1, cons[0].value / stroke - 1])
    assert np.all(np.abs(err) < 2e-4)
    monkeypatch.setattr(resolved_grid, "PEAK_POINTS", 2 * PEAK_POINTS - 1)
    obj2, cons2 = assess(model, _selection("resolved"), {})
    err2 = np.array([obj2 / rms - 1, cons2[0].value / stroke - 1])
    assert np.all(np.abs(err) > 4.5 * np.abs(err2))
    coarse, coarse_cons = assess(model, _selection("excitation"), {})
    assert abs(coarse / rms - 1) > 0.1 and abs(coarse_cons[0].value / stroke - 1) > 0.1


@pytest.mark.parametrize(("terrain", "design"), [
    (True, "existing"), (True, "4-pt g=h=0.865 0.625K2"),
    (False, "existing"), (False, "4-pt g=h=0.865 0.625K2")])
def test_resolved_grid_matches_a_converged_uniform_grid_on_the_br400(terrain, design) -> None:
    # zeta 0.06-0.2 %. Terrain: ISO 8608 class C at 5 m/s over 0.5-80 Hz (base grid: 200
    # geometric points); flat: the file's unit inputs on its 0.25 Hz grid, 0.25-28 Hz. A
    # uniform 100 001-point grid over the band is converged (400 001 and 1 000 001 points
    # change a_v and stroke by < 1e-6, measured). The resolved grid gives both within 2e-4
    # (measured -2.0e-5 to +7.3e-5 on these and the three-point design). The flat
    # four-point stroke (uncorrelated rear inputs, relative-displacement PSD ~ 1/f^4 near
    # 0.25 Hz) needs the geometric base points: with the file's grid alone it was 21 %
    # high.
    base = load_model(builtin_lumped_model_path())
    if terrain:
        fine = terrain_model(base, np.linspace(0.5, 80.0, 100_001))
        rough = terrain_model(base, np.geomspace(0.5, 80.0, 200))
    else:
        fine = base.replace(excitation=base.excitation.replace(
            frequencies=np.linspace(0.25, 28.0, 100_001)))
        rough = base
    sel = Selection("a_v", "driver-seat", None, (),
                    (ConstraintSpec("mount_stroke", 1.0, "s"),))
    ref, ref_cons = assess(fine, sel, THESIS[design])
    got, cons = assess(rough, dataclasses.replace(sel, grid="resolved"), THESIS[design])
    assert got == pytest.approx(ref, rel=2e-4)
    assert cons[0].value == pytest.approx(ref_cons[0].value, rel=2e-4)


def test_resolved_frequencies_cluster_at_each_peak() -> None:
    # one pole pair at f_d = 5 Hz, half-width gamma = 0.005 Hz: the spacing at the peak is
    # gamma sinh(du), du = 2 asinh(REACH f_d / gamma) / (PEAK_POINTS - 1): a small fraction
    # of gamma
    lam = 2 * np.pi * np.array([[-0.005 + 5j, -0.005 - 5j]])
    base = np.geomspace(0.5, 80.0, 50)
    F, coarse = resolved_frequencies(lam, base)
    assert F.shape == coarse.shape == (1, 50 + BASE_POINTS + PEAK_POINTS)
    assert np.all(np.diff(F[0]) >= 0.0) and F[0, 0] == 0.5 and F[0, -1] == 80.0
    # the half-step subset: every excitation point, every other geometric and clustered one
    assert coarse.sum() == 50 + (BASE_POINTS + 1) // 2 + (PEAK_POINTS + 1) // 2
    assert np.all(np.isin(base, F[coarse]))
    step = np.diff(F[0])[np.argmin(np.abs(F[0, 1:] - 5.0))]
    expected = 0.005 * math.sinh(2 * math.asinh(REACH * 5.0 / 0.005) / (PEAK_POINTS - 1))
    assert step == pytest.approx(expected, rel=1e-3)
    assert step < 0.2 * 0.005


def test_resolved_grid_rejects_hysteretic_damping() -> None:
    data = copy.deepcopy(ONE_DOF)
    data["mounts"][0]["loss_factor"] = 0.1
    with pytest.raises(ModelError, match="grid = 'resolved' needs viscous mount damping"):
        assess(model_from_dict(data), _selection("resolved"), {})


def test_input_factor_reproduces_the_input_cross_spectral_matrix() -> None:
    # two coherent tracks (delayed copies), one independent input: S_in = L L^H must equal
    # input_spectral_matrix entry by entry (the same terms, so to rounding, 1e-12)
    base = load_model(builtin_lumped_model_path())
    inputs = (ExcitationInput("front-left", "y", TerrainPSD("C"), "left"),
              ExcitationInput("rear", "y", TerrainPSD("C"), "left"),
              ExcitationInput("front-right", "y", TerrainPSD("B"), "right"),
              ExcitationInput("rear", "x", 0.3))
    model = base.replace(excitation=Excitation(np.geomspace(0.5, 80.0, 50), inputs, 5.0))
    f = np.geomspace(0.5, 80.0, 77)
    a, groups = input_factor(model, f)
    assert groups.shape == (4, 3)
    L = a[:, :, None] * groups
    S = input_spectral_matrix(model.excitation.replace(frequencies=f),
                              mount_longitudinal(model))
    assert np.allclose(L @ np.swapaxes(L, 1, 2).conj(), S, rtol=1e-12, atol=1e-12 * abs(S).max())


def test_resolved_grid_rejects_measured_input_spectra() -> None:
    model = model_from_dict(copy.deepcopy(ONE_DOF))
    f = model.excitation.frequencies
    measured = model.replace(excitation=model.excitation.replace(
        measured=np.ones((f.size, 1, 1), dtype=complex)))
    with pytest.raises(ModelError, match="measured input spectra exist only on the recording"):
        assess(measured, _selection("resolved"), {})


def test_selection_on_a_coarse_excitation_grid_says_so() -> None:
    # the 1-DOF's 0.05 Hz grid against its 0.010 Hz half-power bandwidth: the result says
    # that the grid does not resolve the resonances (cabdyn.lumped.grid_check); on the
    # resolved grid, or with zeta = 10 % (1.0 Hz wide) and damped rotations, it does not
    model = model_from_dict(copy.deepcopy(ONE_DOF))
    coarse = select(model, _selection("excitation"))
    assert "warning: the excitation's frequency grid" in coarse.message
    assert "selection.grid = 'resolved'" in coarse.message
    assert "warning" not in select(model, _selection("resolved")).message
    data = copy.deepcopy(ONE_DOF)
    data["mounts"][0]["damping"] = [100 * C] * 3
    data["mounts"][0]["rotational_damping"] = [100.0] * 3
    assert "warning" not in select(model_from_dict(data), _selection("excitation")).message


@pytest.mark.parametrize(("terrain", "coherent"), [(False, 0.0), (True, 0.0), (True, 1.0)])
def test_factored_spectra_equal_the_direct_solve_with_the_full_input_matrix(
        terrain, coherent) -> None:
    # the BR-400 with four points. Flat: six independent inputs (a diagonal factor);
    # terrain with uncorrelated rear halves: the front pair on the track, the halves
    # independent (three columns); terrain with coherent halves: one track (rank one).
    # The modal, factored auto-spectra against diag(Y H S_in H^H Y^H) with H from the
    # direct solve of frf.transmissibility and S_in from input_spectral_matrix, on the
    # same per-design grid. Both evaluate one expression exactly, so they agree to
    # rounding (1e-10 of the peak).
    base = load_model(builtin_lumped_model_path())
    if terrain:
        base = terrain_model(base, np.geomspace(0.5, 80.0, 60))
    model = apply_variant(base, {**THESIS["4-pt g=h=0.865 0.625K2"],
                                 "layout.split_coherent": coherent})
    columns = input_factor(model, np.array([1.0]))[1]
    assert (columns is None) if not terrain else columns.shape == (4, 1 if coherent else 3)
    M, K, C, H = assemble_batch([model])
    Kp, Cp, Hp = base_matrices_batch([model], [model.excitation.base_inputs])
    Y = np.eye(6)[None, :3]
    F, psd, _ = resolved_auto_spectra([model], M, K, C, Kp, Cp, Y, model.excitation.frequencies)
    Hd = Y[0] @ transmissibility(M[0], K[0], C[0], H[0], Kp[0], Cp[0], Hp[0], F[0])
    S = input_spectral_matrix(model.excitation.replace(frequencies=F[0]),
                              mount_longitudinal(model))
    direct = np.einsum("fri,fij,frj->fr", Hd, S, Hd.conj()).real
    assert np.allclose(psd[0], direct, rtol=0, atol=1e-10 * direct.max())


def _white_noise_on(grid: str):
    lo, hi = 0.05, 200.0
    data = copy.deepcopy(ONE_DOF)
    data["excitation"]["frequencies"] = {"start": lo, "stop": hi, "step": 0.05}
    data["excitation"]["grid"] = grid
    return model_from_dict(data), _white_noise_reference(lo, hi)[0]


def test_random_response_on_the_resolved_grid_matches_the_closed_form() -> None:
    # [excitation] grid = "resolved": the same clustered grid and extrapolation as the
    # selection above, so the same 2e-4 (measured 7.6e-5 there); the excitation's 0.05 Hz
    # grid (a fifth of the half-power bandwidth) is more than 10 % off and says so
    from cabdyn.lumped.random import random_response

    model, rms = _white_noise_on("resolved")
    assert model.excitation.grid == "resolved"
    got = random_response(model)
    assert got.location("centroid").rms[1] == pytest.approx(rms, rel=2e-4)
    # its own error estimate is below RESOLVED_RTOL (the one warning left is the
    # undamped rotations' at 15.9 Hz, which the vertical input does not excite)
    assert not [w for w in got.warnings if "error estimate" in w]
    assert len(got.warnings) == 1 and "undamped resonance" in got.warnings[0]
    assert got.frequencies.size > model.excitation.frequencies.size
    plain = random_response(_white_noise_on("excitation")[0])
    assert abs(plain.location("centroid").rms[1] / rms - 1) > 0.1
    assert plain.warnings and "resonance" in plain.warnings[0]


def test_resolved_grid_error_estimate_says_when_the_clusters_are_too_coarse(
        monkeypatch) -> None:
    # 9 points per peak: a step of a quarter of the half-width at the centre, coarser
    # further out; the extrapolated mean square is then off by well over 1e-3 and
    # Romberg's estimate must say so (121 points: silent, above)
    from cabdyn.lumped.random import random_response

    model, rms = _white_noise_on("resolved")
    monkeypatch.setattr(resolved_grid, "PEAK_POINTS", 9)
    got = random_response(model)
    error = abs(got.location("centroid").rms[1] ** 2 / rms ** 2 - 1)
    assert error > resolved_grid.RESOLVED_RTOL
    assert len([w for w in got.warnings if "error estimate" in w]) == 1


def test_resolved_subsets_halve_and_quarter_the_clusters() -> None:
    # every other and every fourth point of each cluster and of the geometric points,
    # all of the excitation's own points, the peak centres in all three
    from cabdyn.lumped.resolved_grid import response_grid

    base = np.linspace(1.0, 20.0, 39)
    poles = np.array([-0.01 + 2j * np.pi * 5.0, -0.02 + 2j * np.pi * 12.0, -3.0 + 0j])
    F, half, quarter = response_grid(poles, base)
    assert F.size == base.size + resolved_grid.BASE_POINTS + 2 * PEAK_POINTS
    assert np.all(np.diff(F) >= 0.0)
    assert half.sum() == base.size + 51 + 2 * 61
    assert quarter.sum() == base.size + 26 + 2 * 31
    assert np.all(half[quarter])  # nested
    assert np.isin(base, F[quarter]).all()
    for fd in (5.0, 12.0):
        assert np.min(np.abs(F[quarter] - fd)) < 1e-12 * fd  # the peak centre is kept


def test_excitation_grid_key_is_checked_and_written(tmp_path) -> None:
    from cabdyn.lumped.writer import model_toml

    data = copy.deepcopy(ONE_DOF)
    data["excitation"]["grid"] = "fine"
    with pytest.raises(ModelError, match=r"m\.toml: excitation\.grid: expected one of "
                                         r"excitation, resolved, found 'fine'"):
        model_from_dict(data, source="m.toml")
    model, _ = _white_noise_on("resolved")
    path = tmp_path / "w.toml"
    path.write_text(model_toml(model, path))
    assert load_model(path).excitation.grid == "resolved"
    plain, _ = _white_noise_on("excitation")
    path.write_text(model_toml(plain, path))
    assert "grid" not in path.read_text() and load_model(path).excitation.grid == "excitation"
