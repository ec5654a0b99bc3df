"""``cabdyn compare | render | run``: the FE-lumped cross-check from the command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cabdyn.argtypes import fraction, positive_float, positive_int

if TYPE_CHECKING:
    from cabdyn.core.progress import Progress
    from cabdyn.pipeline import CrossCheck

#: The default rigid-fraction threshold, as ``cabdyn.crosscheck.RIGID_THRESHOLD`` (kept
#: here so that ``--help`` does not import numpy; a test checks the two agree).
DEFAULT_THRESHOLD_TEXT = "0.3"


def register(subparsers: Any) -> None:
    """Add the ``compare``, ``render`` and ``run`` commands to ``subparsers``."""
    from cabdyn.cli_fem import model_argument

    p = subparsers.add_parser(
        "compare", help="cross-check the FE modes of a cab with its lumped model",
        description="FE mass properties -> lumped model; FE modes projected on the rigid-body "
                    "DOF; MAC matrix; one-to-one pairing; frequency errors.")
    model_argument(p)
    p.add_argument("--json", action="store_true", help="print a JSON object instead of tables")
    _common(p)
    p.set_defaults(handler=run_compare)

    p = subparsers.add_parser(
        "render", help="render FE mode shapes to PNG files (off-screen)",
        description="Isometric, front, side and top views and a four-view sheet per mode; "
                    "on the built-in BR-400 cab when FILE is omitted.",
        epilog="example: cabdyn render meshes/br400/cab.toml --out images")
    model_argument(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--modes", type=positive_int, default=None, metavar="N",
                   help="render the first N FE modes (default: the paired mount modes and "
                        "the first structural ones)")
    p.add_argument("--gif", action="store_true", help="also write an animated GIF per mode")
    _picture_options(p)
    p.add_argument("--verbose", action="store_true",
                   help="list every file written (default: a summary by kind)")
    _common(p)
    p.set_defaults(handler=run_render)

    p = subparsers.add_parser(
        "run", help="the whole cross-check pipeline with images, ParaView files and report",
        description="Mass properties, FE modes, lumped modes, cross-check, images, ParaView "
                    "files and an HTML/Markdown report (and a PDF with --pdf); on the built-in "
                    "BR-400 cab when FILE is omitted.  All files are written or none.",
        epilog="example: cabdyn run --out results")
    model_argument(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--gif", action="store_true", help="also write an animated GIF per mode")
    p.add_argument("--thesis", action=argparse.BooleanOptionalAction, default=None,
                   help="show the thesis's BR-400 values in the report (default: only for "
                        "the built-in cab; the 'Differences from the thesis' section is "
                        "written for the BR-400 model only)")
    _picture_options(p)
    p.add_argument("--pdf", action="store_true",
                   help="also write the report as report.pdf (A4 pages)")
    p.add_argument("--no-limit", action="store_true",
                   help="skip the stiff-cab limit (the model with its moduli x 1e5) in the "
                        "report")
    _common(p, threshold=False)
    p.set_defaults(handler=run_run)


def _picture_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--opaque", action="store_true",
                   help="mode pictures without the translucent walls of the undeformed cab "
                        "(its outline stays)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="render processes (default: 1 on a machine with 2 cores or more; "
                        "0 renders in the main process)")


def model_path(args: argparse.Namespace):
    """The FILE argument, or the built-in BR-400 cab when it was omitted."""
    if args.model is not None:
        return args.model
    from cabdyn.pipeline import builtin_fe_model_path

    return builtin_fe_model_path()


def _common(p: argparse.ArgumentParser, threshold: bool = True) -> None:
    from cabdyn.cli_fem import add_units

    add_units(p)
    p.add_argument("--stiffen", type=positive_float, default=1.0, metavar="FACTOR",
                   help="scale every Young's and shear modulus of the cab (stiff-cab limit "
                        "study, e.g. 1e5)")
    if threshold:
        p.add_argument("--threshold", type=fraction, default=None, metavar="F",
                       help="rigid fraction above which FE modes may be paired "
                            f"(default {DEFAULT_THRESHOLD_TEXT})")


def step_progress() -> Progress:
    """Progress on stderr (:func:`cabdyn.core.progress.stderr_progress`)."""
    from cabdyn.core.progress import stderr_progress

    return stderr_progress()


def show_notes(model: Any) -> None:
    """The reader's notes (assumed axes) on stderr, one line each."""
    for note in getattr(model, "notes", ()):
        print(f"cabdyn: note: {note}", file=sys.stderr)


def _analyse(args: argparse.Namespace, progress: Progress) -> CrossCheck:
    from cabdyn.cli_fem import show_deck_warnings
    from cabdyn.crosscheck import RIGID_THRESHOLD
    from cabdyn.pipeline import analyse, load_model

    threshold = getattr(args, "threshold", None) or RIGID_THRESHOLD
    model = load_model(model_path(args), args.units)
    show_notes(model)
    show_deck_warnings(model)
    return analyse(model, stiffness_scale=args.stiffen, threshold=threshold,
                   progress=progress)


def run_compare(args: argparse.Namespace) -> int:
    """``cabdyn compare FILE [--json]``."""
    from cabdyn.outputs import dump_json

    result = _analyse(args, step_progress())
    if args.json:
        print(dump_json(result.as_dict()))
        return 0
    print(comparison_table(result))
    return 0


def comparison_table(result: CrossCheck) -> str:
    """The pairing as a plain-text table (lumped vs FE, error, MACs, rigid fraction)."""
    c = result.comparison
    m = result.mass
    lines = [f"mass {m.mass_kg:.2f} kg, centroid "
             + ", ".join(f"{v:.4f}" for v in m.centroid_m) + " m",
             f"{'lumped':>6} {'motion':<22} {'f [Hz]':>8} {'FE':>4} {'f [Hz]':>8} "
             f"{'err [%]':>8} {'MAC':>6} {'wMAC':>6} {'rigid':>6}"]
    by = {p.lumped: p for p in c.pairs}
    for i, f in enumerate(c.lumped_frequencies_hz):
        head = f"{i + 1:>6} {result.lumped_modes.dominant[i]:<22} {f:>8.3f}"
        p = by.get(i)
        if p is None:
            lines.append(head + "  unpaired")
            continue
        lines.append(head + f" {p.fe + 1:>4} {c.fe_frequencies_hz[p.fe]:>8.3f} "
                     f"{p.frequency_error_pct:>8.2f} {p.mac:>6.3f} {p.weighted_mac:>6.3f} "
                     f"{c.rigid_fraction[p.fe]:>6.3f}")
    structural = ", ".join(str(j + 1) for j in c.structural) or "none"
    lines.append(f"structural FE modes: {structural}")
    lines.append("paired by the mass-weighted MAC (wMAC, independent of units); MAC: plain, "
                 "on [m, rad] 6-vectors")
    lines += subspace_table(result)
    return "\n".join(lines)


def subspace_table(result: CrossCheck) -> list[str]:
    """Principal angles of the close-mode groups and of all paired modes (text lines)."""
    c = result.comparison
    if not c.subspaces:
        return []
    lines = ["", "subspaces (principal angles between the lumped modes as rigid motions and "
                 "their paired FE modes, mass inner product):",
             f"{'lumped modes':<16} {'FE modes':<16} {'angles [deg]':<28} cross-orthogonality"]
    for s in c.subspaces:
        cross = "; ".join(" ".join(f"{v:+.2f}" for v in row) for row in s.cross_orthogonality)
        lines.append(f"{','.join(str(i + 1) for i in s.lumped):<16} "
                     f"{','.join(str(j + 1) for j in s.fe):<16} "
                     f"{' '.join(f'{a:.1f}' for a in s.angles_deg):<28} {cross}")
    return lines


def quiet_vtk() -> None:
    """Silence VTK's console warnings for this process (the command line's choice).

    The library leaves VTK's global state alone; a command that renders calls this.
    """
    from vtkmodules.vtkCommonCore import vtkObject  # not 'import vtk': that loads all of VTK

    vtkObject.GlobalWarningDisplayOff()


def command_line() -> str:
    """The command as typed (program name and arguments), for the report."""
    import shlex

    return shlex.join(["cabdyn", *sys.argv[1:]])


def file_summary(out: Path, names: list[Path]) -> str:
    """``"12 files in out: 8 .png (views), 2 .png (sheets), 2 .gif"``."""
    kinds: dict[str, int] = {}
    for name in names:
        kind = ("sheets" if name.name.endswith("_sheet.png") else
                "GIF animations" if name.suffix == ".gif" else
                "view images" if name.suffix == ".png" else name.suffix or "other")
        kinds[kind] = kinds.get(kind, 0) + 1
    detail = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    return f"{len(names)} files in {out}: {detail}" if names else f"no files written in {out}"


def run_render(args: argparse.Namespace) -> int:
    """``cabdyn render [FILE] --out DIR [--modes N] [--gif] [--opaque] [--verbose]``."""
    import numpy as np

    from cabdyn.renderpool import DEFAULT_WORKERS, RenderPool
    from cabdyn.runfiles import staged_output

    out = Path(args.out)
    progress = step_progress()
    workers = DEFAULT_WORKERS if args.workers is None else max(args.workers, 0)
    if workers == 0:
        quiet_vtk()  # rendering in this process
    with staged_output(out) as stage, RenderPool(workers, quiet_vtk=True,
                                                 opaque=args.opaque) as pool:
        result = _analyse(args, progress)
        n_fe = len(result.fe_modes.frequencies_hz)
        if args.modes is None:
            idx = result.rendered_modes()
        else:
            if args.modes > n_fe:
                print(f"cabdyn render: note: {args.modes} modes asked for, {n_fe} FE modes "
                      f"computed; rendering {n_fe}", file=sys.stderr)
            idx = np.arange(min(args.modes, n_fe))
        files = render_files(result.mode_set(idx), stage, pool, gif=args.gif,
                             opaque=args.opaque, progress=progress)
        names = [p.relative_to(stage) for p in files]
    if args.verbose:
        for name in names:
            print(out / name)
    else:
        print(file_summary(out, names))
    return 0


def render_files(modes, stage: Path, pool, *, gif: bool, opaque: bool, progress) -> list[Path]:
    """The pictures of ``cabdyn render``: by the pool's workers, or by
    :func:`cabdyn.render.render_modes` in this process when it has none."""
    from cabdyn import render
    from cabdyn.renderpool import submit_modes

    if pool.executor is None:
        return render.render_modes(modes, stage, gif=gif, opaque=opaque, progress=progress)
    return submit_modes(pool, modes, stage, views=render.VIEWS, gif=gif,
                        opaque=opaque).collect(progress)


def run_run(args: argparse.Namespace) -> int:
    """``cabdyn run [FILE] --out DIR``."""
    import time

    start = time.monotonic()
    # The render processes start first, so that they load VTK while this one loads
    # and runs the analysis.
    from cabdyn.renderpool import DEFAULT_WORKERS, RenderPool

    workers = DEFAULT_WORKERS if args.workers is None else max(args.workers, 0)
    if workers == 0:
        quiet_vtk()  # rendering in this process
    with RenderPool(workers, quiet_vtk=True, opaque=args.opaque) as pool:
        from cabdyn.pipeline import LIMIT_SCALE, run

        result, written = run(args.model, args.out, stiffness_scale=args.stiffen,
                              gif=args.gif, thesis=args.thesis, progress=step_progress(),
                              limit_scale=None if args.no_limit else LIMIT_SCALE,
                              opaque=args.opaque, command=command_line(), pool=pool,
                              units=args.units, pdf=args.pdf)
    show_notes(result.model)
    for note in written.notes:  # the response's: its modes, its frequency grid
        print(f"cabdyn: note: response: {note}", file=sys.stderr)
    print(comparison_table(result))
    print(f"{len(written.files)} files in {written.out} ({time.monotonic() - start:.1f} s); "
          f"report: {Path(written.out) / 'report.html'}")
    sys.stdout.flush()
    return 0
