"""Regenerate the BR-400 cab mesh and model files.

Run ``python -m cabdyn.meshes.generate_br400`` (writes into ``meshes/br400/``) or
``python -m cabdyn.meshes.generate_br400 --out DIR``.  The output is a deterministic
function of the values below: regenerating gives byte-identical files.

Every value is explained in ``meshes/br400/README.md``.  Target data (thesis,
chapter III): FE cab mass 623.18 kg and centroid (1.10, 0.377, -0.831) m
(Table 3.3); mount stiffness and damping (Table 3.4); mount positions relative
to the centroid and the inertia about it recovered by fitting the lumped model
to Table 4.1.

The structure (gauges, sections) is fixed below; the non-structural masses (trim,
equipment, seats with their operators) start from the nominal values of
:data:`TRIM_SHELLS` and :data:`TRIM_MASSES` and are then calibrated by the
project's own command, ``cabdyn fem calibrate`` (run as a subprocess on the
uncalibrated three-point model, ``--sets`` restricted to :data:`CALIBRATION_SETS`;
a command, not an import, so that the generator stays on the core layer),
so that the FE mass, centroid and inertia tensor meet :data:`TARGET_MASS`,
:data:`THESIS_CENTROID` and :data:`TARGET_INERTIA`.  The calibrated values are
rounded to :data:`TRIM_DECIMALS` decimals before they are written, so the files
do not depend on the last bits of the least-squares solution.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.meshes.cab import (
    SCALE,
    BoxSection,
    CabMesh,
    CabParameters,
    Span,
    build_cab_mesh,
    cab_grid,
)
from cabdyn.meshes.estimate import MassEstimate, estimate_mass_properties
from cabdyn.meshes.modelfile import toml_text, write_gmsh
from cabdyn.meshes.seat import chair_profile, prism_surface, stl_text

#: Thesis Table 3.3: centroid of the FE cab model [m] and its mass [kg].
THESIS_CENTROID = (1.10, 0.377, -0.831)
THESIS_MASS = 623.18
#: The calibration targets: the Table 3.3 mass and centroid, and the inertia tensor
#: about the centroid [kg m^2] (Ixx, Iyy, Izz, Ixy, Iyz, Ixz) recovered by fitting the
#: lumped model to Table 4.1 (not printed in the thesis; its lumped model has no
#: products of inertia, hence the zeros).
TARGET_MASS = THESIS_MASS
TARGET_INERTIA = (269.9, 349.6, 415.6, 0.0, 0.0, 0.0)
#: Mount positions relative to the centroid [m] (fitted to Table 4.1, not printed).
FRONT_OFFSET = (0.465, -0.238, 0.962)
REAR_OFFSET = (0.0, 0.304, -0.573)
#: Lateral half-spacing g of the two rear mounts of the four-point layout [m]
#: (thesis Table 6.4, first four-point variant: g = 0.15 m, h = 0.465 m).
FOUR_POINT_G = 0.15

#: Thesis Table 3.4 (front stiffness y = z = 26.6e5 N/m, no lateral stiffness).
FRONT_STIFFNESS = (0.0, 2.66e6, 2.66e6)
FRONT_DAMPING = (0.0, 61.25, 61.25)
REAR_STIFFNESS = (1.69e5, 10.14e5, 1.69e5)
REAR_DAMPING = (31.32, 76.8, 31.32)

STEEL = {"youngs_modulus": 210e9, "poisson_ratio": 0.3, "density": 7850.0}

#: The box [m]: floor and roof heights (1.45 m apart), front and rear wall positions
#: (cab length 1.234 m; the rear wall 0.06 m ahead of the rear mount).  Floor height and
#: front-wall position are tuned (5 mm steps) so that the calibration is feasible with
#: plausible non-structural masses; the calibration then puts the centroid exactly on the
#: target.
FLOOR_Y = 0.045
ROOF_Y = FLOOR_Y + 1.45
FRONT_Z = -0.110
REAR_Z = -1.344

#: Shell thickness per set [m].
THICKNESS = {
    "floor": 0.00175,
    "roof": 0.00125,
    "front-wall": 0.00125,
    "rear-wall": 0.0025,
    "left-wall": 0.0008,
    "right-wall": 0.0008,
    "rear-bracket": 0.008,
    "front-bracket-left": 0.030,
    "front-bracket-right": 0.030,
}
#: Square-tube section per beam set (outer width, wall) [m].
SECTIONS = {
    "pillars": BoxSection(0.05, 0.0015),
    "roof-rails": BoxSection(0.05, 0.0015),
    "floor-rails": BoxSection(0.05, 0.002),
    "front-cross-member": BoxSection(0.06, 0.002),
    "rear-cross-member": BoxSection(0.06, 0.0025),
    "floor-cross-members": BoxSection(0.06, 0.0025),
    "roof-bows": BoxSection(0.04, 0.0015),
    "window-frames": BoxSection(0.04, 0.0015),
    "door-frames": BoxSection(0.04, 0.0015),
    "stiffeners": BoxSection(0.03, 0.0015),
}
#: Material of each shell and beam set: steel, except the front brackets' 30 mm
#: equivalent plates, which carry the stiffness of the real bracket (thesis Fig. 3.3)
#: but its mass.
BRACKET_SETS = ("front-bracket-left", "front-bracket-right")
#: The equivalent bracket plates' material [Pa, -, kg/m^3]: steel's stiffness; the
#: density makes the 30 mm plate weigh about what the bracket of Fig. 3.3 weighs.
BRACKET = {"youngs_modulus": 210e9, "poisson_ratio": 0.3, "density": 3400.0}
#: Beam orientation vector per set (the section's local y axis; not parallel to any member).
ORIENTATION = {
    "pillars": (0.0, 0.0, 1.0),
    "roof-rails": (0.0, 1.0, 0.0),
    "floor-rails": (0.0, 1.0, 0.0),
    "front-cross-member": (0.0, 1.0, 0.0),
    "rear-cross-member": (0.0, 1.0, 0.0),
    "floor-cross-members": (0.0, 1.0, 0.0),
    "roof-bows": (0.0, 1.0, 0.0),
    "window-frames": (0.0, 0.0, 1.0),
    "door-frames": (1.0, 0.0, 0.0),
    "stiffeners": (1.0, 0.0, 0.0),
}
#: Seat (25 kg) plus operator (75 kg), each shared by four floor nodes [kg]: the
#: nominal values, before calibration.
SEAT_MASSES = {"driver-seat": 100.0, "passenger-seat": 100.0}
#: Seat centres (x offset from the centre line, z) [m] and the floor cross members
#: under their front and rear edges and ahead of them [m].
SEAT_X = 0.45
SEAT_Z = -0.9
FLOOR_CROSS_Z = (-0.45, SEAT_Z + 0.20, SEAT_Z - 0.20)
#: Non-structural mass spread over shell sets [kg/m^2], nominal (before calibration).
TRIM_SHELLS = {"floor": 0.0, "roof": 0.0, "front-wall": 0.0, "rear-wall": 0.0}
#: What each shell set's non-structural mass stands for.
TRIM_NOTES = {"floor": "floor covering and insulation",
              "roof": "headliner and roof insulation",
              "front-wall": "dash insulation",
              "rear-wall": "rear-wall trim and insulation"}
#: Point masses on node sets: name -> (node set, nominal mass [kg], description).
TRIM_MASSES = {
    "console-mass": ("console", 20.0, "control console between the seats (hydraulic control "
                                      "levers and valves, heater and blower)"),
    "instrument-panel-mass": ("instrument-panel", 5.0, "instrument panel, gauges and "
                                                       "defroster on the front cross member"),
}
#: The calibration's variables (``cabdyn fem calibrate --sets``): every non-structural mass.
CALIBRATION_SETS = (*TRIM_SHELLS, "driver-mass", "passenger-mass", *TRIM_MASSES)
#: Decimals of the calibrated values written to the model files (kg/m^2, kg).
TRIM_DECIMALS = 4
#: Height of the response point above the floor at the driver's seat [m]: the seat
#: cushion's height (``meshes/seat.py``), where ISO 2631-1 measures the seat input.
SEAT_POINT_HEIGHT = 0.45
#: The thesis's chapter VI random excitation, as in ``cabdyn/data/br400_lumped.toml``:
#: flat unit acceleration PSDs [(m/s^2)^2/Hz] on y01, y02, y03 and x03, uncorrelated.
EXCITATION_INPUTS = (("front-left", "y"), ("front-right", "y"), ("rear", "y"), ("rear", "x"))
#: Its band [Hz]: the thesis's 0.25 Hz grid, taken past the cab's first structural
#: modes (31-47 Hz) to 80 Hz so that the flexible cab's response is seen.
EXCITATION_BAND = {"start": 0.25, "stop": 80.0, "step": 0.25}
#: The response is evaluated on the resolved grid of the cab's resonances: the thesis's
#: grid is 50-100 times coarser than the mounts' half-power bandwidths (damping ratios of
#: 1e-3), and on it the seat's a_v came out at less than half its value.
EXCITATION_GRID = "resolved"


def _offset(offset: Sequence[float], sign: float = 1.0) -> tuple[float, float, float]:
    """A mount position in the cab frame from its offset to the thesis centroid."""
    c = THESIS_CENTROID
    return (c[0] + sign * offset[0], c[1] + offset[1], c[2] + offset[2])


def br400_parameters(element_size: float = 0.1) -> CabParameters:
    """The dimensions of the BR-400-like cab (see ``meshes/br400/README.md``)."""
    xc = THESIS_CENTROID[0]
    rear = _offset(REAR_OFFSET)
    floor_rail_x = (xc - 0.65, xc - 0.25, xc + 0.25, xc + 0.65)
    p = CabParameters(
        width=2.2,
        floor_y=FLOOR_Y,
        roof_y=ROOF_Y,
        front_z=FRONT_Z,
        rear_z=REAR_Z,
        windscreen=Span(x=(0.10, 2.10), y=(FLOOR_Y + 0.45, ROOF_Y - 0.10)),
        rear_window=Span(x=(0.30, 1.90), y=(0.85, ROOF_Y - 0.15)),
        door=Span(y=(FLOOR_Y + 0.15, ROOF_Y - 0.10), z=(-0.90, FRONT_Z - 0.15)),
        front_bushings=(_offset(FRONT_OFFSET), _offset(FRONT_OFFSET, -1.0)),
        rear_bracket=Span(x=(xc - 0.25, xc + 0.25), y=(rear[1], rear[1]), z=(rear[2], REAR_Z)),
        rear_mount_x=(xc - FOUR_POINT_G, xc, xc + FOUR_POINT_G),
        seats={"driver-seat": (xc + SEAT_X, SEAT_Z), "passenger-seat": (xc - SEAT_X, SEAT_Z)},
        seat_footprint=(0.4, 0.4),
        floor_rail_x=floor_rail_x,
        floor_cross_z=FLOOR_CROSS_Z,
        roof_bow_z=(-0.45, -0.80, -1.10),
        roof_stiffener_x=(xc,),
        front_stiffener_x=(xc,),
        rear_stiffener_x=(0.55, 1.65),
        side_stiffener_y=(rear[1], 1.10),
        element_size=element_size,
    )
    # attachment nodes of the equipment masses, on the floor members and the front
    # cross member (never on bare panels, whose local modes they would lower)
    grid = cab_grid(p)
    sill = p.windscreen.y[0]
    nodes = {
        "console": tuple((x, FLOOR_Y, z) for x in floor_rail_x[1:3] for z in FLOOR_CROSS_Z),
        "instrument-panel": tuple((x, sill, FRONT_Z) for x in _within(grid[0], p.windscreen.x)),
    }
    return replace(p, node_sets=nodes)


def _within(lines: np.ndarray, span: tuple[float, float]) -> list[float]:
    """Grid coordinates in ``[span[0], span[1]]``."""
    return [float(v) for v in lines if span[0] - 1e-9 <= v <= span[1] + 1e-9]


def br400_mesh(element_size: float = 0.1) -> CabMesh:
    """The merged BR-400 cab mesh."""
    return build_cab_mesh(br400_parameters(element_size))


def br400_estimate(mesh: CabMesh, trims: Mapping[str, float] | None = None) -> MassEstimate:
    """Analytic mass properties of the BR-400 cab mesh with its properties.

    ``trims`` maps the names of :data:`CALIBRATION_SETS` (shell sets: area
    density [kg/m^2]; point masses: mass [kg]) to their values; default the
    nominal ones.
    """
    values = nominal_trims() | dict(trims or {})
    shells = {name: values[name] for name in TRIM_SHELLS}
    masses = {_mass_set(name): values[name] for name in _mass_names()}
    return estimate_mass_properties(mesh, THICKNESS, SECTIONS, masses, STEEL["density"],
                                    densities={n: BRACKET["density"] for n in BRACKET_SETS},
                                    nonstructural=shells)


def _mass_names() -> list[str]:
    """The ``[[point_masses]]`` names: seats (with their operators), then equipment."""
    return [_seat_mass_name(n) for n in SEAT_MASSES] + list(TRIM_MASSES)


def _seat_mass_name(seat_set: str) -> str:
    return f"{seat_set.split('-')[0]}-mass"


def _mass_set(name: str) -> str:
    """The node set carrying point mass ``name``."""
    for seat in SEAT_MASSES:
        if _seat_mass_name(seat) == name:
            return seat
    return TRIM_MASSES[name][0]


def nominal_trims() -> dict[str, float]:
    """The uncalibrated values: shell sets [kg/m^2] and point masses [kg] by name."""
    return {**TRIM_SHELLS, **{_seat_mass_name(n): m for n, m in SEAT_MASSES.items()},
            **{n: m for n, (_, m, _) in TRIM_MASSES.items()}}


def _snapped(point: Sequence[float]) -> list[float]:
    """A position on the mesh's coordinate grid (exactly a node's coordinates)."""
    return [float(np.round(v * SCALE) / SCALE) for v in point]


def br400_mounts(layout: str = "3point") -> list[dict[str, object]]:
    """The ``[[mounts]]`` entries: Table 3.4 values at the bracket nodes.

    ``layout`` is ``"3point"`` (two front bushings and one rear mount, the
    BR-400) or ``"4point"`` (two rear mounts at ``x = xc +/- g``, each with
    the rear mount's stiffness and damping, as in thesis Table 6.4).
    """
    front = [("front-left", _offset(FRONT_OFFSET)), ("front-right", _offset(FRONT_OFFSET, -1.0))]
    rear = _offset(REAR_OFFSET)
    if layout == "3point":
        rears = [("rear", rear)]
    elif layout == "4point":
        rears = [("rear-left", (rear[0] + FOUR_POINT_G, *rear[1:])),
                 ("rear-right", (rear[0] - FOUR_POINT_G, *rear[1:]))]
    else:
        raise ValueError(f"layout: expected '3point' or '4point', found {layout!r}")
    mounts = [{"name": n, "group": "front", "position": _snapped(p),
               "stiffness": list(FRONT_STIFFNESS), "damping": list(FRONT_DAMPING)}
              for n, p in front]
    mounts += [{"name": n, "group": "rear", "position": _snapped(p),
                "stiffness": list(REAR_STIFFNESS), "damping": list(REAR_DAMPING)}
               for n, p in rears]
    return mounts


#: Model files written by :func:`write_br400`: name -> (layout, seat representation).
MODEL_FILES = {
    "cab.toml": ("3point", "points"),
    "cab_4point.toml": ("4point", "points"),
    "cab_seat_surfaces.toml": ("3point", "surfaces"),
}
#: Lateral width of the seat-plus-operator solid of the surface-mass variant [m].
SEAT_WIDTH = 0.5


def _titles(layout: str, seats: str) -> list[str]:
    """The comment lines at the top of a model file."""
    layouts = {"3point": "three-point layout of the BR-400 (thesis Table 3.4)",
               "4point": f"four-point layout, rear mounts at x = xc +/- {FOUR_POINT_G} m "
                         "(thesis Table 6.4)"}
    if layout not in layouts or seats not in ("points", "surfaces"):
        raise ValueError(f"expected layout 3point|4point and seats points|surfaces, "
                         f"found {layout!r}, {seats!r}")
    lines = [f"BR-400 tilt cab: shell/beam FE model on its mounts, {layouts[layout]}."]
    if seats == "surfaces":
        lines.append("Seat + operator as closed surfaces (rigid bodies on their floor nodes): "
                     "a demonstration, not the thesis model.")
    return [*lines, "Generated by `python -m cabdyn.meshes.generate_br400`; do not edit by hand.",
            "Provenance of every value: README.md in this folder.  SI units."]


def _mass_entries(seats: str, trims: Mapping[str, float]) -> list[tuple[str, object]]:
    """The seats' ``[[point_masses]]`` or ``[[surface_masses]]`` and the equipment masses."""
    seat_note = "seat 25 kg + operator 75 kg nominal, calibrated"
    equipment = [{"#": f"{TRIM_MASSES[n][2]}; {TRIM_MASSES[n][1]:g} kg nominal, calibrated",
                  "name": n, "set": TRIM_MASSES[n][0], "mass": trims[n]} for n in TRIM_MASSES]
    if seats == "points":
        return [("point_masses", [
            {"#": f"{seat_note}; shared equally by the set's four floor nodes",
             "name": _seat_mass_name(name), "set": name, "mass": trims[_seat_mass_name(name)]}
            for name in SEAT_MASSES] + equipment)]
    return [("surface_masses", [
        {"#": f"{seat_note}; a homogeneous solid, rigidly on the set's nodes",
         "name": _seat_mass_name(name), "file": f"{name}.stl",
         "mass": trims[_seat_mass_name(name)], "set": name}
        for name in SEAT_MASSES]), ("point_masses", equipment)]


def seat_surface_text(name: str) -> str:
    """ASCII STL of the seat-plus-operator solid standing on seat set ``name``."""
    p = br400_parameters()
    xc, zc = p.seats[name]
    vertices, faces = prism_surface(chair_profile(zc, p.floor_y),
                                    xc - 0.5 * SEAT_WIDTH, xc + 0.5 * SEAT_WIDTH)
    return stl_text(vertices, faces, name)


def br400_points() -> list[dict[str, object]]:
    """The ``[[points]]`` entry: the driver's seat cushion above the seat set's nodes."""
    p = br400_parameters()
    xc, zc = p.seats["driver-seat"]
    return [{"#": "driver's seat cushion: the seat set's four floor nodes, averaged, "
                  f"carried rigidly {SEAT_POINT_HEIGHT} m up",
             "name": "driver-seat", "position": _snapped((xc, p.floor_y + SEAT_POINT_HEIGHT, zc)),
             "set": "driver-seat"}]


def br400_excitation(layout: str) -> list[tuple[str, object]]:
    """The ``[excitation]`` sections (three-point layout only; none for ``"4point"``)."""
    if layout != "3point":
        return []
    inputs = [{"mount": m, "direction": d, "psd": 1.0} for m, d in EXCITATION_INPUTS]
    return [("excitation", {"#": "thesis chapter VI: flat unit acceleration PSDs on y01, "
                                 "y02, y03 and x03, uncorrelated",
                            "frequencies": dict(EXCITATION_BAND),
                            "grid": EXCITATION_GRID}),
            ("excitation.inputs", inputs)]


def br400_model_text(layout: str = "3point", mesh_file: str = "cab.msh",
                     seats: str = "points", trims: Mapping[str, float] | None = None) -> str:
    """The FE model file (TOML text) of the BR-400 cab on its mounts.

    ``seats`` is ``"points"`` (the thesis's seat masses shared by four floor
    nodes) or ``"surfaces"`` (closed seat surfaces, ``<set>.stl``).  ``trims``
    gives the non-structural masses by name (:func:`nominal_trims`, default;
    :func:`calibrated_trims`).
    """
    values = nominal_trims() | dict(trims or {})
    header = _titles(layout, seats)
    shells = []
    for name, t in THICKNESS.items():
        entry = {"set": name, "material": "bracket" if name in BRACKET_SETS else "steel",
                 "thickness": t}
        if name in TRIM_SHELLS:
            entry |= {"#": f"{TRIM_NOTES[name]}; calibrated", "nonstructural_mass": values[name]}
        shells.append(entry)
    beams = [{"set": name, "material": "steel",
              "section": {"shape": "box", "width": s.width, "height": s.width, "wall": s.wall},
              "orientation": list(ORIENTATION[name])} for name, s in SECTIONS.items()]
    sections = [
        ("axes", {"lateral": "x", "vertical": "y", "longitudinal": "z"}),
        ("mesh", {"file": mesh_file}),
        ("materials.steel", dict(STEEL)),
        ("materials.bracket", {"#": "the front brackets' 30 mm equivalent plates: steel's "
                                    "stiffness, the real bracket's mass", **BRACKET}),
        ("shells", shells),
        ("beams", beams),
        *_mass_entries(seats, values),
        ("mounts", br400_mounts(layout)),
        ("points", br400_points()),
        *br400_excitation(layout),
        ("modes", {"count": 30}),
    ]
    return toml_text(header, sections)


def _calibrate_command(model: Path) -> list[str]:
    """``cabdyn fem calibrate`` on ``model`` with the targets and the trim sets."""
    def numbers(values: Sequence[float]) -> str:
        return ",".join(repr(float(v)) for v in values)

    return [sys.executable, "-m", "cabdyn", "fem", "calibrate", str(model),
            "--target-mass", repr(TARGET_MASS), "--target-centroid", numbers(THESIS_CENTROID),
            "--target-inertia", numbers(TARGET_INERTIA), "--sets", ",".join(CALIBRATION_SETS),
            "--json"]


def calibrated_trims(mesh_path: Path) -> dict[str, float]:
    """The non-structural masses meeting the targets, by ``cabdyn fem calibrate``.

    The uncalibrated three-point model (nominal values) on the mesh at
    ``mesh_path`` is written to a temporary folder and calibrated by the
    project's command in a subprocess; its new values are rounded to
    :data:`TRIM_DECIMALS` decimals.

    Raises
    ------
    ModelError
        The command fails or the targets cannot be reached with non-negative
        additions to the nominal values.
    """
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "cab.toml"
        model.write_text(br400_model_text(mesh_file=Path(mesh_path).resolve().as_posix()),
                         encoding="utf-8")
        run = subprocess.run(_calibrate_command(model), capture_output=True, text=True)
    if run.returncode != 0:
        raise ModelError(f"cabdyn fem calibrate failed (exit {run.returncode}): "
                         f"{run.stderr.strip() or run.stdout.strip()}")
    report = json.loads(run.stdout)
    if not report["reached"]:
        raise ModelError("cabdyn fem calibrate: the BR-400 targets cannot be reached with "
                         "non-negative additions to the nominal masses; largest residuals "
                         f"{report['residuals']}")
    return {c["name"]: round(c["after"], TRIM_DECIMALS) for c in report["changes"]}


def write_br400(mesh: CabMesh, out: Path) -> dict[str, float]:
    """Write the mesh, the model files of :data:`MODEL_FILES` and the seat surfaces.

    Returns the calibrated non-structural masses (:func:`calibrated_trims`).
    """
    out.mkdir(parents=True, exist_ok=True)
    write_gmsh(mesh, out / "cab.msh")
    trims = calibrated_trims(out / "cab.msh")
    for name, (layout, seats) in MODEL_FILES.items():
        (out / name).write_text(br400_model_text(layout, seats=seats, trims=trims),
                                encoding="utf-8")
    for name in SEAT_MASSES:
        (out / f"{name}.stl").write_text(seat_surface_text(name), encoding="utf-8")
    return trims


def main(argv: Sequence[str] | None = None) -> int:
    """Write the files; print the calibrated masses and the analytic mass properties."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "br400")
    parser.add_argument("--element-size", type=float, default=0.1,
                        help="target element edge [m] (the committed files use 0.1)")
    args = parser.parse_args(argv)
    mesh = br400_mesh(args.element_size)
    try:
        trims = write_br400(mesh, args.out)
    except ModelError as exc:
        print(f"generate_br400: error: {exc}", file=sys.stderr)
        return 2
    print(f"written to {args.out}: cab.msh, {', '.join(MODEL_FILES)}, seat surfaces")
    nominal = nominal_trims()
    print("calibrated non-structural masses (nominal -> calibrated; kg/m^2 or kg):")
    for name, value in trims.items():
        print(f"  {name:24s} {nominal[name]:9.4f} -> {value:9.4f}")
    est = br400_estimate(mesh, trims)
    print(f"nodes {len(mesh.points)}, mass {est.mass:.3f} kg, centroid {np.round(est.centroid, 4)}")
    print("inertia about the centroid [kg m^2]:")
    print(np.array2string(est.inertia, precision=2, suppress_small=True))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
