"""``cabdyn response FE_FILE``: the flexible cab's random response beside the rigid cab's."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from cabdyn.argtypes import positive_int

if TYPE_CHECKING:
    from cabdyn.flexresponse import FlexResponse
    from cabdyn.lumped.random import LocationResponse

DOFS = ("x", "y", "z", "rx", "ry", "rz")


def register(subparsers: Any) -> None:
    """Add the ``response`` command to the top-level ``subparsers``."""
    p = subparsers.add_parser(
        "response", help="FE (flexible) and lumped (rigid) cab response at the points",
        description="Acceleration PSDs, RMS and ISO 2631-1 values at every [[points]] entry "
                    "of an FE model file under its [excitation], from the FE cab on its "
                    "mounts (modal superposition with residual correction, or the direct "
                    "sparse solve) and from the lumped model with the FE mass properties; "
                    "FRAC and departure frequency of their transmissibilities (default "
                    "model: the built-in BR-400 cab, driver's seat, thesis inputs).")
    p.add_argument("model", metavar="FE_FILE", nargs="?", default=None,
                   help="FE model file (TOML) with [excitation] and [[points]]; default: the "
                        "built-in BR-400 cab")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of tables")
    p.add_argument("--plot", metavar="DIR", help="write one FE-vs-lumped PSD figure per point")
    p.add_argument("--modes", type=positive_int, default=None, metavar="N",
                   help="modes superposed (default 30)")
    p.add_argument("--method", choices=("modal", "direct"), default="modal",
                   help="modal superposition (default) or the direct sparse solve at every "
                        "frequency (slow; for verification)")
    p.add_argument("--no-residual", action="store_true",
                   help="leave out the residual (static) correction of the truncated modes")
    p.add_argument("--damping", choices=("coupled", "modal"), default="coupled",
                   help="projected mount damping in full (default) or its diagonal only "
                        "(classical modal damping)")
    p.set_defaults(handler=run_response)


def _stats(loc: LocationResponse) -> dict[str, Any]:
    return {"psd": {d: loc.psd[:, k] for k, d in enumerate(DOFS)},
            "rms": dict(zip(DOFS, loc.rms)),
            "peak": dict(zip(DOFS, loc.peak)),
            "msp_hz": dict(zip(DOFS, loc.msp_hz)),
            "iso2631": {**dict(zip(DOFS, loc.weighted_rms)), "a_v": loc.a_v}}


def response_report(path: str, result: FlexResponse) -> dict[str, Any]:
    """The JSON-ready result of ``cabdyn response``."""
    fe = result.fe
    out: dict[str, Any] = {
        "model": str(path),
        "frequencies_hz": result.frequencies,
        "grid": result.grid,
        "dof_names": dict(zip(DOFS, result.lumped.axes.motion_names)),
        "weightings": dict(zip(DOFS, result.weightings)),
        "inputs": list(result.inputs),
        "method": {"fe": fe.method, "modes": fe.modes, "residual": fe.residual,
                   "damping": fe.damping,
                   "highest_mode_hz": (float(fe.mode_frequencies_hz[-1])
                                       if fe.mode_frequencies_hz.size else None)},
        "points": [pc.attachment.point.name for pc in result.points],
    }
    for pc in result.points:
        att = pc.attachment
        out[att.point.name] = {
            "fe": _stats(pc.fe), "lumped": _stats(pc.lumped),
            "attachment": {"how": att.how, "set": att.set, "nodes": att.nodes,
                           "distance_m": att.distance}}
    out["frac"] = result.frac
    out["departure_hz"] = result.departure_hz
    out["departure"] = _departure_criterion(result)
    out["notes"] = list(result.notes)
    return out


def _departure_criterion(result: FlexResponse) -> dict[str, Any]:
    from cabdyn.flexresponse import FRAC_THRESHOLD, MAGNITUDE_THRESHOLD, SIGNIFICANT

    return {"first_hz": result.first_departure_hz(), "bands": "third-octave",
            "magnitude_threshold": MAGNITUDE_THRESHOLD, "frac_threshold": FRAC_THRESHOLD,
            "significant_band_level": SIGNIFICANT}


def response_text(path: str, result: FlexResponse) -> str:
    """The side-by-side tables of ``cabdyn response``."""
    from cabdyn.lumped.tables import format_table

    fe, f = result.fe, result.frequencies
    how = (f"modal superposition of {fe.modes} modes (up to {fe.mode_frequencies_hz[-1]:.1f} Hz)"
           + (" + residual correction" if fe.residual else "") + f", {fe.damping} damping"
           if fe.method == "modal" else "direct sparse solve at every frequency")
    lines = [f"model: {path}", f"FE: {how}",
             f"{len(result.inputs)} base inputs ({', '.join(result.inputs)}), {f.size} "
             f"frequencies {f[0]:g}-{f[-1]:g} Hz"
             + (" (the resolved grid of the FE and lumped resonances)"
                if result.grid == "resolved" else ""), ""]
    names = result.lumped.axes.motion_names
    for pc in result.points:
        rows = [[d, names[k], f"{pc.fe.rms[k]:.4g}", f"{pc.lumped.rms[k]:.4g}",
                 f"{100 * (pc.fe.rms[k] / pc.lumped.rms[k] - 1):+.1f}"
                 if pc.lumped.rms[k] > 0 else "-", result.weightings[k],
                 f"{pc.fe.weighted_rms[k]:.4g}", f"{pc.lumped.weighted_rms[k]:.4g}"]
                for k, d in enumerate(DOFS)]
        att = pc.attachment
        where = (f"set {att.set!r} ({len(att.nodes)} nodes, averaged)" if att.how == "set"
                 else f"node {int(att.nodes[0])}")
        lines += [f"{att.point.name}: follows {where}, {att.distance:.3g} m away",
                  format_table(["dof", "motion", "FE RMS", "lumped RMS", "diff %", "ISO",
                                "FE weighted", "lumped weighted"], rows, "llrrrlrr"),
                  f"ISO 2631-1 a_v: FE {pc.fe.a_v:.4g}, lumped {pc.lumped.a_v:.4g} m/s^2", ""]
    first = result.first_departure_hz()
    lines.append("FE and lumped transmissibilities part from "
                 + (f"{first:.3g} Hz" if first is not None else "nowhere in the band")
                 + " (first third-octave band with band RMS off by > 20 % or band FRAC "
                   "< 0.9; per input and DOF in --json)")
    return "\n".join(lines)


def run_response(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn response``."""
    from cabdyn.cli_fem import load_noting
    from cabdyn.flexresponse import DEFAULT_MODES, fe_response
    from cabdyn.outputs import dump_json
    from cabdyn.pipeline import builtin_fe_model_path

    if args.model is None:
        args.model = str(builtin_fe_model_path())
    model = load_noting(args.model)
    result = fe_response(model, modes=args.modes or DEFAULT_MODES, method=args.method,
                         residual=not args.no_residual, damping=args.damping)
    for note in result.notes:
        print(f"cabdyn: note: {note}", file=sys.stderr)
    if args.plot:
        from cabdyn.flexplots import plot_point_comparison
        from cabdyn.outputs import staged_directory

        with staged_directory(args.plot) as stage:
            for pc in result.points:
                plot_point_comparison(result.frequencies, pc, result.lumped.axes.motion_names,
                                      stage / f"response_{_safe(pc.attachment.point.name)}.png",
                                      weightings=result.weightings)
    if args.json:
        print(dump_json(response_report(args.model, result)))
    else:
        print(response_text(args.model, result))
    return 0


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
