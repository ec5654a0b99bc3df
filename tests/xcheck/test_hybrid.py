"""The hybrid cab (lumped 6 DOF + k free-free elastic modes) against the lumped and FE models.

Independent references: the lumped model's own assembly and frequency response (k = 0),
a dense eigen-decomposition of a small free model (the flexibility at the mounts as the
sum over all its elastic modes), the FE modes on the mounts and the FE response
(:mod:`cabdyn.flexresponse`, modal superposition with residual correction).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl
from boxes import write_box_model

from cabdyn.fe_to_lumped import lumped_from_fe
from cabdyn.fem.elastic_modes import elastic_flexibility, free_elastic_modes, mount_force_matrix
from cabdyn.fem.loader import load_fe_model
from cabdyn.fem.system import build_system
from cabdyn.flexresponse import fe_excitation, fe_response
from cabdyn.hybrid import hybrid_model
from cabdyn.lumped.assembly import BaseInput, assemble
from cabdyn.lumped.frf import frequency_response

BR400 = Path(__file__).resolve().parents[2] / "meshes" / "br400"
BOX_INPUTS = [BaseInput("m1", "y"), BaseInput("m3", "x")]
BOX_POINTS = '\n[[points]]\nname = "seat"\nposition = [0.8, 0.5, 1.0]\n'


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    path = write_box_model(tmp_path_factory.mktemp("box"), divisions=(2, 2, 2))
    path.write_text(path.read_text() + BOX_POINTS)
    return load_fe_model(path)


def test_k0_is_the_lumped_model_exactly(box):
    lumped = lumped_from_fe(box, build_system(box))
    h = hybrid_model(box, 0, BOX_INPUTS, lumped=lumped)
    s = assemble(lumped)
    for a, b in ((h.M, s.M), (h.K, s.K), (h.C, s.C), (h.H, s.H)):
        np.testing.assert_array_equal(a, b)  # the lumped model's own matrices
    f = np.linspace(0.5, 30.0, 60)
    ref = frequency_response(replace(lumped), BOX_INPUTS, f).points["seat"]
    np.testing.assert_allclose(h.transmissibility(f)[:, 0], ref, rtol=1e-12, atol=1e-15)


def test_flexibility_at_the_mounts_is_the_sum_over_all_elastic_modes(box):
    # dense generalised eigenproblem of the free box (no rigid links): G = sum phi phi^T / lam
    # over the elastic modes, the six rigid-body modes left out (their computed
    # eigenvalues are +/-4e-3 against 618 for the first elastic one); measured 2.7e-5 of
    # the largest entry: the dense solve's accuracy on a matrix whose entries span 1e9
    # (stiffness) to 1e-6 (rotary mass), so 1e-4 is asked
    free = replace(box, mounts=())
    system = build_system(free)
    K, M = system.K.toarray(), system.M.toarray()
    live = np.flatnonzero((np.abs(K).sum(axis=1) > 0) | (np.abs(M).sum(axis=1) > 0))
    lam, phi = sl.eigh(K[np.ix_(live, live)], M[np.ix_(live, live)])
    F = mount_force_matrix(box).toarray()[live]
    E = F.T @ phi[:, 6:]
    G_modal = (E / lam[6:]) @ E.T
    G = elastic_flexibility(box)
    np.testing.assert_allclose(G, G_modal, rtol=0, atol=1e-4 * np.abs(G_modal).max())
    assert np.linalg.eigvalsh(G).min() > -1e-9 * np.abs(G).max()  # positive semi-definite


#: Free-free elastic modes of the BR-400 cab kept in the checks: its panel modes crowd
#: 30-51 Hz (16 free-free modes up to 51.3 Hz)
SEAT_MODES = 16


@pytest.fixture(scope="module")
def br400():
    model = load_fe_model(BR400 / "cab.toml")
    system = build_system(model)
    return model, system, lumped_from_fe(model, system), free_elastic_modes(model, SEAT_MODES)


def test_hybrid_captures_the_first_structural_modes(br400):
    # FE modes on the mounts 7-9 (first structural: side-wall and rear-wall panels):
    # 30.90, 31.02, 31.24 Hz; the hybrid with 16 free-free modes (the first three 29.82,
    # 30.98, 31.02 Hz free) on the mounts measured 30.91, 31.02, 31.34 Hz: within 0.5 %
    # (with only 4 modes the third is 31.82 Hz, 1.9 % high: the rear-wall panel mode
    # needs the higher free modes, 34-43 Hz, to feel the rear mount)
    from cabdyn.fem.analysis import modal_analysis

    model, system, lumped, modes = br400
    fe = modal_analysis(model, 9, system=system).frequencies_hz[6:9]
    h = hybrid_model(model, SEAT_MODES, fe_excitation(model).base_inputs, modes=modes,
                     lumped=lumped)
    f = np.sqrt(np.abs(sl.eigh(h.K, h.M, eigvals_only=True))) / (2 * np.pi)
    np.testing.assert_allclose(f[6:9], fe, rtol=5e-3)


def _window_errors(H, H_fe, f, lo, hi):
    """Geometric-mean |log| magnitude error of the seat's vertical transmissibility per
    vertical input (front-left, front-right, rear) over [lo, hi] Hz."""
    sel = (f >= lo) & (f <= hi)
    r = np.abs(H[sel][:, 1, :3]) / np.abs(H_fe[sel][:, 1, :3])
    return np.exp(np.abs(np.log(r)).mean(axis=0)) - 1.0


def test_hybrid_response_at_the_seat_against_the_fe(br400):
    # windows between resonances (the 0.25 Hz grid does not resolve the peaks): between
    # the mount modes, below the first structural mode (30.9 Hz), between the structural
    # modes at 31.2 and 35.1 Hz, and two above the tenth structural mode (43.2 Hz).  The
    # FE reference superposes 50 modes (to 90 Hz, past the band's 80 Hz; 30 stop at 62 Hz
    # and differ from it by up to 74 % at 36-40 Hz and 1-7 % elsewhere, the static residual
    # missing the dynamics of the modes just above).  Measured (hybrid k = 16 with the residual
    # flexibility / rigid lumped), max over the three inputs: 4-6 Hz 0.020 / 0.27, 24-29
    # Hz 0.18 / 4.9, 32-34.5 Hz 0.17 / 1.9, 44-46 Hz 0.52 / 6.7, 47.5-50 Hz 3.9 / 52.
    # Asked: at most half the rigid model's largest error in every window.  (At 36-40 Hz
    # the hybrid misses the front-right input by 1.04 against the rigid model's 1.55.)
    model, system, lumped, modes = br400
    exc = fe_excitation(model).replace(grid="excitation")  # the windows on the thesis grid
    f = exc.frequencies
    H_fe = fe_response(model, system=system, modes=50, excitation=exc).points[0].H_fe
    rigid = hybrid_model(model, 0, exc.base_inputs, lumped=lumped)
    hybrid = hybrid_model(model, SEAT_MODES, exc.base_inputs, modes=modes, lumped=lumped,
                          flexibility=elastic_flexibility(model))
    H_r, H_h = rigid.transmissibility(f)[:, 0], hybrid.transmissibility(f)[:, 0]
    for lo, hi in ((4.0, 6.0), (24.0, 29.0), (32.0, 34.5), (44.0, 46.0), (47.5, 50.0)):
        e_h, e_r = _window_errors(H_h, H_fe, f, lo, hi), _window_errors(H_r, H_fe, f, lo, hi)
        assert e_h.max() < 0.5 * e_r.max(), (lo, e_h, e_r)
    # between the mount modes the residual flexibility makes the hybrid nearly the FE
    # response (2.0 % measured; 27 % for the rigid model)
    assert _window_errors(H_h, H_fe, f, 4.0, 6.0).max() < 0.025
    assert modes.rigid_coupling < 1e-8  # the dropped mass coupling is the solver's rounding
