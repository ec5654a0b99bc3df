"""The CalculiX dialect of the Abaqus writer (``cabdyn fem export --format ccx``)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from fe_builders import write_inp, write_toml

from cabdyn.core.errors import ModelError
from cabdyn.fem.analysis import modal_analysis
from cabdyn.fem.io.abaqus import read_blocks
from cabdyn.fem.io.abaqus_write import write_abaqus
from cabdyn.fem.loader import load_fe_model
from cabdyn.fem.sections import box, circle, rectangle, round_tube

STEEL = """
[materials.steel]
youngs_modulus = 210e9
poisson_ratio = 0.3
density = 7850.0
"""

#: The section tables of the four shapes CalculiX 2.20 knows, and the data line its
#: *BEAM SECTION must carry for each (RECT a, b; CIRC the two diameters; PIPE outer radius,
#: wall; BOX a, b, t1..t4; a along the first section axis, cabdyn's width along local y).
SHAPES = {
    "box": ('shape = "box", width = 0.05, height = 0.03, wall = 0.002', "BOX",
            [0.05, 0.03, 0.002, 0.002, 0.002, 0.002]),
    "round_tube": ('shape = "round_tube", diameter = 0.04, wall = 0.002', "PIPE",
                   [0.02, 0.002]),
    "rectangle": ('shape = "rectangle", width = 0.02, height = 0.012', "RECT", [0.02, 0.012]),
    "circle": ('shape = "circle", diameter = 0.02', "CIRC", [0.02, 0.02]),
}


def _cantilever(tmp_path, section: str, n: int = 20, extra: str = ""):
    """A 1 m steel cantilever along x of ``n`` beam elements, clamped at x = 0."""
    x = np.linspace(0.0, 1.0, n + 1)
    write_inp(tmp_path / "bar.inp", np.c_[x, 0 * x, 0 * x],
              [("line", np.c_[np.arange(n), np.arange(1, n + 1)])], {"bar": [np.arange(n)]},
              {"clamp": np.array([0]), "tip": np.array([n])})
    return write_toml(tmp_path / "bar.toml", f"""
[mesh]
file = "bar.inp"
{STEEL}
[[beams]]
set = "bar"
material = "steel"
section = {{ {section} }}
orientation = [0.0, 1.0, 0.2]
[[supports]]
set = "clamp"
{extra}
[modes]
count = 8
""")


def _cards(path):
    return {(b.keyword, b.options.get("ELSET")): b for b in read_blocks(path)}


@pytest.mark.parametrize("kind", list(SHAPES))
def test_beam_cards_of_each_shape(tmp_path, kind):
    table, section, dims = SHAPES[kind]
    model = load_fe_model(_cantilever(tmp_path, table, n=4))
    assert model.beams[0].shape.kind == kind
    notes = write_abaqus(model, tmp_path / "c.inp", dialect="calculix")
    assert any("B32R" in n for n in notes)
    blocks = read_blocks(tmp_path / "c.inp")
    keywords = [b.keyword for b in blocks]
    assert "BEAM GENERAL SECTION" not in keywords
    assert "TRANSVERSE SHEAR STIFFNESS" not in keywords
    cards = _cards(tmp_path / "c.inp")
    sec = cards[("BEAM SECTION", "bar")]
    assert sec.options == {"ELSET": "bar", "MATERIAL": "steel", "SECTION": section}
    assert [float(v) for v in sec.data[0]] == dims  # the sizes exactly (shortest repr)
    # n1 is the model's orientation vector (normalised by the loader)
    v = np.array([0.0, 1.0, 0.2]) / np.linalg.norm([0.0, 1.0, 0.2])
    np.testing.assert_array_equal([float(x) for x in sec.data[1]], v)
    # four B32R elements: the end nodes of each line, a new node at its middle between them
    el = cards[("ELEMENT", "bar")]
    assert el.options["TYPE"] == "B32R"
    nodes = {int(r[0]): np.array([float(x) for x in r[1:]]) for r in cards[("NODE", None)].data}
    conn = [[int(v) for v in r[1:]] for r in el.data]
    assert [(c[0], c[2]) for c in conn] == [(1, 2), (2, 3), (3, 4), (4, 5)]
    assert len({c[1] for c in conn}) == 4 and min(c[1] for c in conn) > 5
    for a, m, b in conn:
        np.testing.assert_array_equal(nodes[m], 0.5 * (nodes[a] + nodes[b]))
    # the beam's material card is written (the *BEAM SECTION names it)
    assert cards[("MATERIAL", None)].options["NAME"] == "steel"


def test_abaqus_dialect_is_unchanged(tmp_path):
    # --format inp keeps *BEAM GENERAL SECTION with the section's properties and B31
    model = load_fe_model(_cantilever(tmp_path, SHAPES["box"][0], n=4))
    write_abaqus(model, tmp_path / "a.inp")
    cards = _cards(tmp_path / "a.inp")
    assert cards[("ELEMENT", "bar")].options["TYPE"] == "B31"
    sec = box(0.05, 0.03, 0.002)
    general = cards[("BEAM GENERAL SECTION", "bar")]
    assert [float(v) for v in general.data[0]] == [sec.area, sec.iy, 0.0, sec.iz, sec.j]
    assert ("BEAM SECTION", "bar") not in cards


def test_deck_reads_back_the_same_sections(tmp_path):
    # cabdyn's own Abaqus reader of the shape's *BEAM SECTION gives the section the model
    # file's shape gave (the same constructor on the same sizes): the B32R cards are
    # turned back into B31 here only because that reader takes 2-node beams
    for kind, make in (("box", lambda: box(0.05, 0.03, 0.002)),
                       ("round_tube", lambda: round_tube(0.04, 0.002, nu=0.3)),
                       ("rectangle", lambda: rectangle(0.02, 0.012, nu=0.3))):
        model = load_fe_model(_cantilever(tmp_path, SHAPES[kind][0], n=4))
        write_abaqus(model, tmp_path / "c.inp", dialect="calculix")
        text = (tmp_path / "c.inp").read_text()
        text = re.sub(r"^(\d+), (\d+), \d+, (\d+)$", r"\1, \2, \3", text.replace(
            "TYPE=B32R", "TYPE=B31"), flags=re.M)
        (tmp_path / "back.inp").write_text(text)
        from cabdyn.fem.io.abaqus import read_abaqus

        back = read_abaqus(tmp_path / "back.inp")
        assert back.beams[0].section == make()
        assert back.beams[0].shape == model.beams[0].shape


def test_circle_section_diameter(tmp_path):
    # CIRC carries diameters for CalculiX (its manual and its solution: with the radius
    # written, ccx's frequencies were half of cabdyn's, f ~ r); the section is cabdyn's
    model = load_fe_model(_cantilever(tmp_path, SHAPES["circle"][0], n=2))
    assert model.beams[0].section == circle(0.02, nu=0.3)
    write_abaqus(model, tmp_path / "c.inp", dialect="calculix")
    assert _cards(tmp_path / "c.inp")[("BEAM SECTION", "bar")].data[0] == ["0.02", "0.02"]


def test_shapeless_beam_is_an_error_naming_the_set(tmp_path):
    path = _cantilever(tmp_path, "area = 1e-4, iy = 1e-8, iz = 2e-8, j = 3e-8")
    model = load_fe_model(path)
    assert model.beams[0].shape is None
    with pytest.raises(ModelError, match=r"beam set 'bar': its section is given by its "
                                         r"properties .*CalculiX needs the section's shape"):
        write_abaqus(model, tmp_path / "c.inp", dialect="calculix")
    assert not list(tmp_path.glob("c.inp*"))  # complete or absent
    write_abaqus(model, tmp_path / "a.inp")  # the Abaqus dialect still writes it


def test_i_beam_rotary_inertia_and_rotational_spring_are_errors(tmp_path):
    model = load_fe_model(_cantilever(
        tmp_path, 'shape = "i", height = 0.1, width = 0.05, web = 0.004, flange = 0.006'))
    with pytest.raises(ModelError, match=r"beam set 'bar': section shape 'i' has no "
                                         r"CalculiX 2.20 \*BEAM SECTION"):
        write_abaqus(model, tmp_path / "c.inp", dialect="calculix")
    box_table = SHAPES["box"][0]
    model = load_fe_model(_cantilever(tmp_path, box_table, extra="""
[[point_masses]]
name = "tip-mass"
set = "tip"
mass = 2.0
inertia = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]
"""))
    with pytest.raises(ModelError, match=r"point mass 'tip-mass': its rotary inertia .*no "
                                         "ROTARYI"):
        write_abaqus(model, tmp_path / "c.inp", dialect="calculix")
    model = load_fe_model(_cantilever(tmp_path, box_table, extra="""
[[mounts]]
name = "tip-mount"
position = [1.0, 0.0, 0.0]
stiffness = [1e5, 1e5, 1e5]
rotational_stiffness = [10.0, 0.0, 0.0]
"""))
    with pytest.raises(ModelError, match=r"'tip-mount': its rotational stiffness .*"
                                         "translations only"):
        write_abaqus(model, tmp_path / "c.inp", dialect="calculix")


def test_cli_format_ccx(tmp_path, capsys):
    from cabdyn.cli import main

    path = _cantilever(tmp_path, SHAPES["box"][0], n=4)
    assert main(["fem", "export", str(path), "--format", "ccx", "--out",
                 str(tmp_path / "c.inp")]) == 0
    assert "SECTION=BOX" in (tmp_path / "c.inp").read_text()
    shapeless = _cantilever(tmp_path, "area = 1e-4, iy = 1e-8, iz = 2e-8, j = 3e-8")
    code = main(["fem", "export", str(shapeless), "--format", "ccx", "--out",
                 str(tmp_path / "d.inp")])
    err = capsys.readouterr().err
    assert code != 0 and "beam set 'bar'" in err and "Traceback" not in err
    assert not (tmp_path / "d.inp").exists()


def _ccx_frequencies(dat: str) -> np.ndarray:
    block = dat.split("E I G E N V A L U E   O U T P U T")[-1].split("P A R")[0]
    return np.array([float(v) for v in
                     re.findall(r"^\s*\d+\s+\S+\s+\S+\s+(\S+)\s+\S+\s*$", block, re.M)])


@pytest.mark.skipif(shutil.which("ccx") is None,
                    reason="CalculiX's ccx is not installed (Debian calculix-ccx): the "
                           "exported deck cannot be solved by its peer here")
@pytest.mark.parametrize("kind", list(SHAPES))
def test_ccx_solves_the_export(tmp_path, kind):
    # the cantilever of each shape, 20 elements, solved by cabdyn and by ccx on the deck
    # cabdyn wrote.  CalculiX expands each B32R into a C3D20R brick; measured against
    # cabdyn (converged Timoshenko beams), its first four bending modes lie 0.3-1.3 %
    # above on 20 elements and converge towards cabdyn's on refining (box, first mode:
    # +0.9 % on 10 elements, +0.45 % on 20, +0.23 % on 40): 2 % is that discretisation
    # gap with margin, while a wrong size or axis in the card (radius for diameter, a and
    # b swapped) moves a mode by 50 % or by the aspect ratio (here 1.67).  The torsion mode
    # is not compared: CalculiX's BOX is 14 % stiffer in torsion than Bredt's closed form
    # (its 6th mode, 737 Hz, against cabdyn's 646 Hz), its PIPE agrees to 0.03 %.
    model = load_fe_model(_cantilever(tmp_path, SHAPES[kind][0]))
    f = modal_analysis(model).frequencies_hz
    write_abaqus(model, tmp_path / "bar-ccx.inp", dialect="calculix")
    run = subprocess.run(["ccx", "-i", "bar-ccx"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert run.returncode == 0 and "ERROR" not in run.stdout, run.stdout[-2000:]
    g = _ccx_frequencies((tmp_path / "bar-ccx.dat").read_text())
    assert len(g) == 8
    np.testing.assert_allclose(g[:4], f[:4], rtol=0.02)
    assert np.all(g[:4] >= f[:4] * 0.999)  # the expanded bricks are stiffer, never softer
