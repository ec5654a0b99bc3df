"""``cabdyn lumped response`` and ``cabdyn lumped sweep``: random response of the
lumped model and parametric studies (added to the ``lumped`` group)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cabdyn.cli_lumped import load

if TYPE_CHECKING:
    from cabdyn.lumped.model import LumpedModel
    from cabdyn.lumped.random import RandomResponse


def register(subparsers: Any) -> None:
    """Add ``response`` and ``sweep`` to the ``lumped`` group's ``subparsers``."""
    p = subparsers.add_parser(
        "response",
        help="random response (PSD, RMS, peaks, ISO 2631-1) of a lumped model",
        description=(
            "Acceleration PSDs, RMS, peak PSD and main spectral peak of the 6 DOF at the "
            "centroid and at every [[points]] entry, with ISO 2631-1 weighted RMS and the "
            "vibration total value, for the model's [excitation] (default model: the "
            "built-in BR-400 cab)."
        ),
    )
    p.add_argument("model", nargs="?", metavar="FILE",
                   help="lumped model file (TOML) with an [excitation] table")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of tables")
    p.add_argument("--plot", metavar="DIR", help="write one PSD figure per location to DIR")
    p.add_argument("--log-frequency", action="store_true",
                   help="PSD figures with a logarithmic frequency axis")
    p.set_defaults(handler=run_response)

    s = subparsers.add_parser(
        "sweep",
        help="parametric study: response for every combination of --set values",
        description=(
            "Evaluate the Cartesian product of the --set values (plus the unchanged "
            "baseline) and tabulate natural frequencies, MSP, peak PSD and RMS per motion. "
            "Keys: mounts.<name-or-group>.stiffness_scale, mounts.<name-or-group>."
            "damping_scale, mounts.<name-or-group>.loss_factor, body.mass_scale, "
            "body.inertia_scale.xx|yy|zz, layout.front_half_spacing, "
            "layout.rear_half_spacing, layout.points (3 or 4), layout.split_coherent "
            "(1 or 0)."
        ),
    )
    s.add_argument("model", nargs="?", metavar="FILE",
                   help="lumped model file (TOML) with an [excitation] table")
    s.add_argument("--set", dest="settings", action="append", default=[], required=True,
                   metavar="KEY=V1,V2,...", help="a swept parameter (repeatable)")
    s.add_argument("--at", default="centroid", metavar="LOCATION",
                   help="centroid (default) or the name of a [[points]] entry")
    s.add_argument("--csv", metavar="FILE", help="also write the table as CSV")
    s.add_argument("--markdown", metavar="FILE", help="also write the table as Markdown")
    s.add_argument("--pareto", metavar="OBJ1,OBJ2", type=_objectives,
                   help="also list the non-dominated variants of these objectives, all "
                        "minimised ('-' maximises): a_v, rms.D, weighted_rms.D, peak.D "
                        "(D = x y z rx ry rz), f1..f6; e.g. --pareto a_v,-f1")
    s.set_defaults(handler=run_sweep)


def comfort_band(a_v: float) -> str:
    """ISO 2631-1 Annex C reaction for ``a_v`` (:func:`cabdyn.lumped.iso2631.comfort_band`)."""
    from cabdyn.lumped.iso2631 import comfort_band as band

    return band(a_v)


def response_report(model: LumpedModel, response: RandomResponse) -> dict[str, Any]:
    """The JSON-ready result of ``cabdyn lumped response``."""
    from cabdyn.core.mounts import DOFS

    out: dict[str, Any] = {
        "model": str(model.source) if model.source else None,
        "frequencies_hz": response.frequencies,
        "dof_names": dict(zip(DOFS, model.axes.motion_names)),
        "weightings": dict(zip(DOFS, response.weightings)),
        "warnings": list(response.warnings),
    }
    for loc in response.locations:
        out[loc.name] = {
            "psd": {d: loc.psd[:, k] for k, d in enumerate(DOFS)},
            "rms": dict(zip(DOFS, loc.rms)),
            "peak": dict(zip(DOFS, loc.peak)),
            "msp_hz": dict(zip(DOFS, loc.msp_hz)),
            "iso2631": {**dict(zip(DOFS, loc.weighted_rms)), "a_v": loc.a_v,
                        "comfort": comfort_band(loc.a_v)},
        }
    return out


def response_text(model: LumpedModel, response: RandomResponse) -> str:
    """The tables of ``cabdyn lumped response``."""
    import numpy as np

    from cabdyn.core.mounts import DOFS
    from cabdyn.lumped.excitation import input_psds
    from cabdyn.lumped.tables import format_table

    exc = model.excitation
    f = exc.frequencies
    g = input_psds(exc)
    lines = [f"model: {model.source}",
             f"{len(exc.inputs)} base acceleration inputs, {f.size} frequencies "
             f"{f[0]:g}-{f[-1]:g} Hz", ""]
    rows = [[i.mount, i.direction, i.track or "-", f"{g[:, j].max():.4g}",
             f"{np.sqrt(np.trapezoid(g[:, j], f)):.4g}"] for j, i in enumerate(exc.inputs)]
    unit = "(m/s^2)^2/Hz"  # base-acceleration inputs
    lines += [format_table(["input mount", "dir", "track", f"max PSD [{unit}]", "RMS [m/s^2]"],
                           rows, "lllrr"), ""]
    for loc in response.locations:
        rows = [[d, model.axes.motion_names[k], "m/s^2" if k < 3 else "rad/s^2",
                 f"{loc.msp_hz[k]:g}", f"{loc.peak[k]:.4g}", f"{loc.rms[k]:.4g}",
                 response.weightings[k], f"{loc.weighted_rms[k]:.4g}"]
                for k, d in enumerate(DOFS)]
        lines += [f"acceleration response at {loc.name}:",
                  format_table(["dof", "motion", "unit", "MSP [Hz]", "peak PSD [unit^2/Hz]",
                                "RMS [unit]", "ISO", "weighted RMS [unit]"], rows,
                               "lllrrrlr"),
                  f"ISO 2631-1 vibration total value a_v = {loc.a_v:.4g} m/s^2 "
                  f"(Annex C: {comfort_band(loc.a_v)})", ""]
    return "\n".join(lines).rstrip("\n")


def run_response(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn lumped response``."""
    from cabdyn import cli_lumped_measured as measured
    from cabdyn.lumped.random import random_response
    from cabdyn.outputs import dump_json, staged_directory

    model = load(args.model)
    response = random_response(model)
    for w in response.warnings:
        print(f"cabdyn: warning: {w}", file=sys.stderr)
    found = measured.comparisons(model)
    if args.plot:
        from cabdyn.lumped.plots import plot_location_psd

        with staged_directory(args.plot) as stage:
            for loc in response.locations:
                plot_location_psd(response.frequencies, loc, model.axes.motion_names,
                                  stage / f"psd_{_safe(loc.name)}.png",
                                  weightings=response.weightings,
                                  log_frequency=getattr(args, "log_frequency", False))
            if found:
                measured.plot(response.frequencies, found, stage)
    if args.json:
        out = response_report(model, response)
        if found is not None:
            out[measured.KEY] = measured.report(found)
        print(dump_json(out))
    else:
        print(response_text(model, response))
        if found:
            print("\n" + measured.text(found))
        if args.plot:
            print(f"\nplots written to {args.plot}")
    return 0


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def run_sweep(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn lumped sweep``."""
    from cabdyn.core.files import write_whole
    from cabdyn.core.progress import stderr_progress
    from cabdyn.lumped.sweep import csv_text, markdown_table, parse_setting
    from cabdyn.lumped.sweep import run_sweep as sweep

    model = load(args.model)
    if model.excitation is not None and model.excitation.grid == "resolved":
        print("cabdyn: note: the sweep evaluates every design on the excitation's own grid "
              "([excitation] grid = \"resolved\" is the random response's)", file=sys.stderr)
    settings = [parse_setting(text) for text in args.settings]
    result = sweep(model, settings, args.at, progress=stderr_progress())
    if result.grid is not None:
        print("cabdyn: warning: " + result.grid.message("the excitation's frequency grid"),
              file=sys.stderr)
    table = markdown_table(result)
    if args.pareto:
        from cabdyn.lumped.pareto import pareto_table

        table += "\n" + pareto_table(result, args.pareto)
    for path, text in ((args.csv, csv_text(result)), (args.markdown, table)):
        if path:
            write_whole(Path(path), text)
    sys.stdout.write(table)
    return 0


def _objectives(text: str) -> list[str]:
    """``--pareto a_v,-f1`` -> ``["a_v", "-f1"]``, each name checked."""
    import argparse

    from cabdyn.lumped.pareto import objective_names

    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n.lstrip("-") not in objective_names()]
    if bad or len(names) < 2:
        raise argparse.ArgumentTypeError(
            f"expected two or more of {', '.join(objective_names())} separated by commas "
            f"('-' maximises), found {text!r}")
    return names


