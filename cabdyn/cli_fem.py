"""``cabdyn fem ...``: the finite-element engine's mass properties and modes (and, from
:mod:`cabdyn.cli_study`, ``fem study``)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from cabdyn.argtypes import positive_int
from cabdyn.cli_calibrate import register as register_calibrate
from cabdyn.cli_study import register as register_study

if TYPE_CHECKING:
    from cabdyn.core.progress import Progress
    from cabdyn.fem.model import FEModel

DOFS = ("x", "y", "z", "rx", "ry", "rz")


def register(subparsers: Any) -> None:
    """Add the ``fem`` command group to the top-level ``subparsers``."""
    group = subparsers.add_parser(
        "fem",
        help="finite-element model: mass properties, natural modes",
        description="The finite-element model: shells, beams, springs, point masses.",
    )
    sub = group.add_subparsers(dest="fem_command", metavar="SUBCOMMAND", required=True)
    p = sub.add_parser("mass", help="mass, centroid and inertia tensor of an FE model",
                       description="Mass properties from the assembled mass matrix, by set; "
                                   "for a deck also the grid point weight generator table.")
    model_argument(p)
    p.add_argument("--json", action="store_true", help="print a JSON object instead of tables")
    add_units(p)
    p.set_defaults(handler=run_mass)
    p = sub.add_parser("modes", help="natural modes of an FE model",
                       description="Natural frequencies and effective masses of an FE model.")
    model_argument(p)
    add_units(p)
    p.add_argument("--count", type=positive_int, default=None,
                   help="number of modes (default: [modes] count of the file)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of tables")
    p.add_argument("--allow-mechanisms", action="store_true",
                   help="report unexpected zero modes as a warning instead of an error")
    p.set_defaults(handler=run_modes)
    p = sub.add_parser("export", help="write an FE model as a Nastran or CalculiX deck",
                       description="Write the model (shells, beams, springs, masses, links, "
                                   "supports) as a Nastran deck (SOL 103) or a CalculiX/Abaqus "
                                   "deck with a *FREQUENCY step, in SI units.")
    p.add_argument("model", metavar="FILE", help=MODEL_HELP)
    p.add_argument("--format", required=True, choices=("bdf", "inp", "ccx"),
                   help="deck format: bdf (Nastran), inp (Abaqus: beams as *BEAM GENERAL "
                        "SECTION), ccx (an .inp that CalculiX 2.20 runs: beams as *BEAM "
                        "SECTION of their shape on B32R; a model CalculiX cannot "
                        "take, such as a beam given by area, iy, iz, j alone, is an error)")
    p.add_argument("--out", required=True, metavar="PATH", help="the deck to write")
    add_units(p)
    p.set_defaults(handler=run_export)
    register_study(sub)
    register_calibrate(sub)
    p = sub.add_parser("lumped", help="the 6-DOF lumped model an FE model implies, as a file",
                       description="FE mass properties on the FE model's mounts, with its "
                                   "points and excitation, written as a lumped model file "
                                   "(for 'cabdyn lumped response', 'sweep', 'select').")
    p.add_argument("model", metavar="FE_FILE", help="FE model file (TOML)")
    p.add_argument("--write", metavar="FILE", help="write the lumped model file (default: "
                                                   "print it)")
    p.set_defaults(handler=run_lumped)


MODEL_HELP = "FE model file (TOML) or deck (.bdf, .dat, .nas, .inp)"
UNIT_CHOICES = ("m-kg-s", "mm-t-s", "mm-kg-ms", "in-lbf-s")


def add_units(p: argparse.ArgumentParser) -> None:
    """The ``--units`` option of every command that reads an FE model."""
    p.add_argument("--units", choices=UNIT_CHOICES, default=None,
                   help="unit system of a deck (default m-kg-s, or [units] system of the "
                        "model file); in-lbf-s applies PARAM,WTMASS as Nastran does")


def show_deck_warnings(model: Any) -> None:
    """Print the warnings of a deck (cards ignored, values not used) to stderr."""
    for w in getattr(model.deck, "warnings", ()):
        print(f"cabdyn: warning: {w}", file=sys.stderr)


def model_argument(p: argparse.ArgumentParser) -> None:
    """The optional FILE argument of the commands that default to the built-in cab."""
    p.add_argument("model", metavar="FILE", nargs="?", default=None,
                   help=MODEL_HELP + "; default: the built-in BR-400 cab "
                        "(meshes/br400/cab.toml)")


def _model(path: str | None) -> str:
    """``path``, or the built-in BR-400 cab's model file when it is ``None``."""
    if path is not None:
        return path
    from importlib import resources

    return str(resources.files("cabdyn.meshes") / "br400" / "cab.toml")


def load_noting(path: str, units: str | None = None) -> FEModel:
    """Read an FE model file or deck and write the reader's notes (assumed axes) and a
    deck's warnings on stderr."""
    from cabdyn.fem.loader import load_fe_model

    model = load_fe_model(path, units)
    for note in model.notes:
        print(f"cabdyn: note: {note}", file=sys.stderr)
    show_deck_warnings(model)
    return model


def _deck_report(model: Any, system: Any) -> dict[str, Any] | None:
    """``deck`` and ``grid_point_weight`` of a model read from a deck."""
    from cabdyn.fem.massprops import grid_point_weight

    info = model.deck
    if info is None:
        return None
    g = grid_point_weight(system.M, system.coords, info.reference_m)
    return {
        "deck": {"format": info.format, "input_units": info.units, "wtmass": info.wtmass,
                 "reference_grid": info.reference_grid, "warnings": list(info.warnings)},
        "grid_point_weight": {
            "reference_grid": info.reference_grid, "reference_m": g.reference_m,
            "rigid_mass_matrix": g.rigid_mass, "mass_kg": g.mass_kg, "centroid_m": g.centroid_m,
            "inertia_reference_kgm2": g.inertia_reference_kgm2,
            "inertia_centroid_kgm2": g.inertia_centroid_kgm2,
            "principal_moments_kgm2": g.principal_moments_kgm2,
            "principal_axes": g.principal_axes},
    }


def mass_report(path: str, model: FEModel | None = None,
                units: str | None = None) -> dict[str, Any]:
    """The JSON-ready result of ``cabdyn fem mass`` (of ``model``, read from ``path``)."""
    from cabdyn.fem.loader import load_fe_model
    from cabdyn.fem.massprops import analytic_masses, mass_properties
    from cabdyn.fem.system import build_system

    model = load_fe_model(path, units) if model is None else model
    system = build_system(model)
    props = mass_properties(system.M, system.coords, system.mass_parts)
    out = {"model": str(path), **props.to_dict()}
    out.setdefault("by_set", {})
    analytic = analytic_masses(model)
    for name, entry in out["by_set"].items():
        entry["analytic_mass_kg"] = analytic.get(name)
    out["n_nodes"] = model.n_nodes
    out["dropped_nodes"] = model.mesh.dropped_nodes
    out.update(_deck_report(model, system) or {})
    return out


def modes_report(path: str, count: int | None, strict: bool,
                 model: FEModel | None = None,
                 progress: Progress | None = None,
                 units: str | None = None) -> dict[str, Any]:
    """The JSON-ready result of ``cabdyn fem modes`` (of ``model``, read from ``path``)."""
    from cabdyn.fem.analysis import modal_analysis
    from cabdyn.fem.loader import load_fe_model

    model = load_fe_model(path, units) if model is None else model
    res = modal_analysis(model, count, strict=strict, progress=progress)
    mech = res.mechanism
    sturm = res.sturm
    return {
        "model": str(path),
        **({"input_units": model.deck.units} if model.deck is not None else {}),
        "dofs": list(DOFS),
        "frequencies_hz": res.frequencies_hz,
        "ndof": res.ndof,
        "ndof_total": res.ndof_total,
        "zero_modes": res.zero_modes,
        "expected_zero_modes": res.expected_zero_modes,
        "reference_m": res.reference_m,
        "effective_mass_pct": res.effective_mass_pct,
        "cumulative_effective_mass_pct": res.effective_mass_pct.sum(axis=0),
        "effective_mass": res.effective_mass,
        "participation": res.participation,
        "mechanism": None if mech is None else {
            "message": mech.message, "extra_modes": mech.extra_modes,
            "nodes": mech.nodes, "sets": list(mech.sets)},
        "zero_thresholds_rad2_s2": res.zero_thresholds,
        "sturm": None if sturm is None else sturm.as_dict(),
        "method": res.method,
    }


def run_mass(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn fem mass``."""
    from cabdyn.core.textfmt import denoise
    from cabdyn.outputs import dump_json

    path = _model(args.model)
    report = mass_report(path, load_noting(path, args.units))
    if args.json:
        print(dump_json(report))
        return 0
    import numpy as np

    # round-off noise prints as 0: lengths against the model's size, inertia products
    # against the largest moment, axes against 1
    size = float(np.abs(report["centroid_m"]).max()) or 1.0
    sets = {k: v["centroid_m"] for k, v in report["by_set"].items()
            if v["centroid_m"] is not None}
    size = max([size] + [float(np.abs(c).max()) for c in sets.values()])
    print(f"mass          {report['mass_kg']:.6g} kg")
    print("centroid [m]  " + _vec(denoise(report["centroid_m"], size)))
    print("inertia about the centroid [kg m^2]:")
    for row in denoise(report["inertia_kgm2"]):
        print("  " + _vec(row))
    print("principal moments [kg m^2] " + _vec(report["principal_moments_kgm2"])
          + ", axes (rows):")
    for row in denoise(report["principal_axes"], 1.0):
        print("  " + _vec(row))
    print(f"\n{'set':<24}{'mass [kg]':>14}{'analytic [kg]':>14}  centroid [m]")
    for name, entry in report["by_set"].items():
        analytic = entry["analytic_mass_kg"]
        a = f"{analytic:14.6g}" if analytic is not None else f"{'-':>14}"
        c = entry["centroid_m"]
        print(f"{name:<24}{entry['mass_kg']:14.6g}{a}  "
              f"{_vec(None if c is None else denoise(c, size))}")
    if "grid_point_weight" in report:
        print()
        print(gpwg_table(report))
    return 0


def gpwg_table(report: dict[str, Any]) -> str:
    """The grid point weight generator table as Nastran prints it (SI units)."""
    g, d = report["grid_point_weight"], report["deck"]
    ref = g["reference_grid"]
    where = f"GRID {ref}" if ref else "the basic origin" + ("" if ref == 0 else
                                                            " (no PARAM,GRDPNT)")

    def block(title: str, rows: Any) -> list[str]:
        out = [f"{'':40}{title}"]
        out += ["  *" + "".join(f"{v:14.6E}" for v in row) + "  *" for row in rows]
        return out

    m, c = g["mass_kg"], g["centroid_m"]
    lines = ["       O U T P U T   F R O M   G R I D   P O I N T   W E I G H T   "
             "G E N E R A T O R",
             f"  REFERENCE POINT = {where} at {_vec(g['reference_m'])} m;  SI units (kg, m, "
             f"kg m^2); input {d['input_units']}, WTMASS {d['wtmass']:g}"]
    lines += block("M O", g["rigid_mass_matrix"])
    lines += block("S", [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    lines.append(f"  {'DIRECTION':<12}{'MASS':>14}{'X-C.G.':>14}{'Y-C.G.':>14}{'Z-C.G.':>14}")
    lines += [f"  {axis:<12}{m:14.6E}" + "".join(f"{v:14.6E}" for v in c) for axis in "XYZ"]
    lines += block("I(S)  (about the centroid; off-diagonal -int x y dm)",
                   g["inertia_centroid_kgm2"])
    lines += block("I(Q)", [[g["principal_moments_kgm2"][i] if i == j else 0.0
                             for j in range(3)] for i in range(3)])
    lines += block("Q  (columns: principal axes)", [list(r) for r in zip(*g["principal_axes"])])
    lines += block("inertia about the reference point", g["inertia_reference_kgm2"])
    return "\n".join(lines)


def run_export(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn fem export``."""
    from pathlib import Path

    model = load_noting(args.model, args.units)
    out = Path(args.out)
    if out.is_dir():
        from cabdyn.core.errors import ModelError

        raise ModelError(f"{out}: is a directory; expected the deck file to write")
    if args.format == "bdf":
        from cabdyn.fem.io.nastran_write import write_nastran as write
    else:
        from functools import partial

        from cabdyn.fem.io.abaqus_write import write_abaqus

        write = partial(write_abaqus,
                        dialect="calculix" if args.format == "ccx" else "abaqus")
    for note in write(model, out):
        print(f"cabdyn: note: {note}", file=sys.stderr)
    print(out)
    return 0


def run_modes(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn fem modes``."""
    from cabdyn.core.progress import stderr_progress
    from cabdyn.outputs import dump_json

    path = _model(args.model)
    report = modes_report(path, args.count, strict=not args.allow_mechanisms,
                          model=load_noting(path, args.units), progress=stderr_progress())
    if report["mechanism"] is not None:
        print(f"cabdyn: warning: {report['mechanism']['message']}", file=sys.stderr)
    if args.json:
        print(dump_json(report))
        return 0
    if "input_units" in report:
        print(f"deck units {report['input_units']}; results in SI")
    sturm = report["sturm"]
    checked = "" if sturm is None else (
        f"; Sturm check: {sturm['below_checkpoint']} eigenvalues below "
        f"{sturm['checkpoint_hz']:.4g} Hz, {sturm['computed_below_checkpoint']} found")
    if report["method"]:
        checked += f"; {report['method']}"
    print(f"{report['ndof']} unknowns ({report['ndof_total']} DOF), "
          f"{report['zero_modes']} zero mode(s), expected {report['expected_zero_modes']}"
          + checked)
    head = "".join(f"{d:>8}" for d in DOFS)
    print(f"{'mode':>4}{'f [Hz]':>12}   effective mass [%] {head}")
    for i, (f, pct) in enumerate(zip(report["frequencies_hz"], report["effective_mass_pct"])):
        print(f"{i + 1:>4}{f:12.4f}   {'':19}" + "".join(f"{p:8.2f}" for p in pct))
    total = report["cumulative_effective_mass_pct"]
    print(f"{'sum':>4}{'':12}   {'':19}" + "".join(f"{p:8.2f}" for p in total))
    short = [d for d, p in zip(DOFS, total) if p < CAPTURED_PCT]
    if short:
        print(f"note: the computed modes capture less than {CAPTURED_PCT:g} % of the effective "
              f"mass in {', '.join(short)}; ask for more with --count")
    return 0


#: Share of the effective mass per direction that the computed modes should capture.
CAPTURED_PCT = 90.0


def run_lumped(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn fem lumped``."""
    from pathlib import Path

    from cabdyn.core.files import write_whole
    from cabdyn.fe_to_lumped import lumped_file_text

    model = load_noting(args.model)
    if args.write is None:
        sys.stdout.write(lumped_file_text(model))
        return 0
    out = Path(args.write)
    text = lumped_file_text(model, out_dir=out.parent)
    write_whole(out, text)
    print(out)
    return 0


def _vec(values: Any) -> str:
    if values is None:  # the centroid of a massless set
        return f"{'-':>12}"
    return "  ".join(f"{v:12.6g}" for v in values)
