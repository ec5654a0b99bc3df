"""``cabdyn lumped select``: the best cab suspension of a model's ``[selection]``
(added to the ``lumped`` group)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from cabdyn.cli_lumped import load

if TYPE_CHECKING:
    from cabdyn.lumped.model import LumpedModel
    from cabdyn.lumped.select import ConstraintValue, SelectionResult


def register(subparsers: Any) -> None:
    """Add ``select`` to the ``lumped`` group's ``subparsers``."""
    p = subparsers.add_parser(
        "select",
        help="best mount design of the model's [selection] under its constraints",
        description=(
            "Search the variables of the model file's [selection] table (any `lumped "
            "sweep --set` key, continuous bounds or discrete values) for the design that "
            "minimises the objective (a_v, weighted_rms or rms at a point) under the "
            "constraints (static_deflection, mount_stroke, frequency_band, frequency_min, "
            "decoupling): a batched differential evolution with a local polish.  Reports "
            "the design, its objective against the file's, every constraint's value, "
            "limit and margin, and the sensitivity of the objective to each variable."
        ),
    )
    p.add_argument("model", metavar="FILE", help="lumped model file with [excitation] and "
                   "[selection] tables")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of tables")
    p.add_argument("--plot", metavar="DIR", help="write the PSD at the objective's point "
                   "before and after, and the trade-off against the tightest constraint")
    p.add_argument("--fe", metavar="FE_MODEL", help="apply the selected mounts to this FE "
                   "cab model (same mount names) and cross-check its modes")
    p.set_defaults(handler=run_select)


def constraint_report(c: ConstraintValue) -> dict[str, Any]:
    """One constraint as JSON."""
    return {"kind": c.kind, "value": c.value,
            "limit": list(c.limit) if isinstance(c.limit, tuple) else c.limit,
            "margin": c.margin, "satisfied": c.satisfied, "active": c.active, "at": c.at}


def select_report(model: LumpedModel, result: SelectionResult) -> dict[str, Any]:
    """The JSON-ready result of ``cabdyn lumped select``."""
    sel = model.selection
    return {
        "model": str(model.source) if model.source else None,
        "objective_kind": sel.objective,
        "point": sel.point,
        "direction": sel.direction,
        "feasible": result.feasible,
        "message": result.message,
        "variables": result.variables,
        "objective": result.objective,
        "baseline_objective": result.baseline_objective,
        "constraints": [constraint_report(c) for c in result.constraints],
        "baseline_constraints": [constraint_report(c) for c in result.baseline_constraints],
        "active": [c.kind for c in result.constraints if c.active],
        "evaluations": result.evaluations,
        "generations": result.generations,
        "converged": result.converged,
        "sensitivity": result.sensitivity,
    }


def select_text(model: LumpedModel, result: SelectionResult) -> str:
    """The tables of ``cabdyn lumped select``."""
    from cabdyn.lumped.tables import format_table

    sel = model.selection
    what = sel.objective + (f" {sel.direction}" if sel.objective != "a_v" else "")
    change = 100.0 * (result.objective / result.baseline_objective - 1.0)
    lines = [f"model: {model.source}",
             f"objective: {what} at {sel.point}; {result.evaluations} designs evaluated in "
             f"{result.generations} generations", result.message, "",
             format_table(["variable", "selected", "d objective / d variable"],
                          [[k, f"{v:.6g}", f"{result.sensitivity[k]:.4g}"]
                           for k, v in result.variables.items()], "lrr"), "",
             f"objective {result.objective:.5g} (file's design {result.baseline_objective:.5g}, "
             f"{change:+.1f} %)", ""]
    rows = []
    for c, b in zip(result.constraints, result.baseline_constraints):
        limit = f"[{c.limit[0]:g}, {c.limit[1]:g}]" if isinstance(c.limit, tuple) else \
            f"{c.limit:g}"
        state = ("active" if c.active else "holds") if c.satisfied else "VIOLATED"
        rows.append([c.kind, f"{c.value:.5g}", limit, f"{c.margin:.4g}", state, c.at,
                     f"{b.value:.5g}"])
    if rows:
        lines.append(format_table(["constraint", "value", "limit", "margin", "state", "at",
                                   "file's design"], rows, "lrrrlll"))
    return "\n".join(lines).rstrip("\n")


def run_select(args: argparse.Namespace) -> int:
    """Handler of ``cabdyn lumped select``."""
    from cabdyn.core.errors import ModelError
    from cabdyn.core.progress import stderr_progress
    from cabdyn.lumped.select import select
    from cabdyn.outputs import dump_json

    model = load(args.model)
    if model.selection is None:
        raise ModelError(f"{model.source}: no [selection] table")
    exc = model.excitation
    if exc is not None and exc.grid == "resolved" and model.selection.grid != "resolved":
        print("cabdyn: note: the selection evaluates every design on the excitation's own "
              "grid ([excitation] grid = \"resolved\" is the random response's); set "
              "selection.grid = \"resolved\" for a grid per design that resolves its "
              "resonances", file=sys.stderr)
    result = select(model, progress=stderr_progress())
    fe = None
    if args.fe:
        from cabdyn.lumped.selection_spec import assignment
        from cabdyn.lumped.variants import apply_variant
        from cabdyn.selection_fe import fe_check

        fe = fe_check(args.fe, apply_variant(model, assignment(model.selection,
                                                               result.variables)))
    if args.plot:
        _plots(model, result, args.plot)
    if args.json:
        report = select_report(model, result)
        if fe is not None:
            report["fe"] = {"matched_mounts": fe.matched, "baseline": fe.baseline.as_dict(),
                            "selected": fe.selected.as_dict()}
        print(dump_json(report))
    else:
        print(select_text(model, result))
        if fe is not None:
            from cabdyn.cli_xcheck import comparison_table

            print("\nFE cab on the file's mounts:")
            print(comparison_table(fe.baseline))
            print("\nFE cab on the selected mounts ("
                  + ", ".join(f"{k} <- {v}" for k, v in fe.matched.items()) + "):")
            print(comparison_table(fe.selected))
        if args.plot:
            print(f"\nplots written to {args.plot}")
    return 0


def _plots(model: LumpedModel, result: SelectionResult, out: str) -> None:
    from cabdyn.lumped.random import random_response
    from cabdyn.lumped.select import tightest, trade_off
    from cabdyn.lumped.select_plots import plot_before_after, plot_trade_off
    from cabdyn.lumped.selection_spec import assignment
    from cabdyn.lumped.variants import apply_variant
    from cabdyn.outputs import staged_directory

    sel = model.selection
    chosen = apply_variant(model, assignment(sel, result.variables))
    before = random_response(model)
    after = random_response(chosen)
    with staged_directory(out) as stage:
        plot_before_after(before.frequencies, before.location(sel.point),
                          after.location(sel.point), model.axes.motion_names,
                          stage / "psd_before_after.png")
        index = tightest(result)
        if index is not None:
            curve = trade_off(model, sel, index)
            plot_trade_off(curve, sel.objective, stage / "trade_off.png")


def static_report(model: LumpedModel) -> dict[str, Any] | None:
    """The ``static`` block of ``lumped modes --json``: per mount ``force_n`` and
    ``deflection_m`` along its local axes under the cab's weight (``None`` when the
    mounts cannot carry it)."""
    from cabdyn.core.errors import ModelError
    from cabdyn.lumped.statics import G, static_deflection

    try:
        s = static_deflection(model)
    except ModelError:
        return None
    return {"gravity_m_s2": G, "weight_n": s.weight_n, "displacement": s.displacement,
            "mounts": {name: {"force_n": s.force_n[i], "deflection_m": s.deflection_m[i]}
                       for i, name in enumerate(s.mounts)}}


def static_text(model: LumpedModel) -> str:
    """The static-load table printed by ``lumped modes``."""
    from cabdyn.core.errors import ModelError
    from cabdyn.lumped.statics import static_deflection
    from cabdyn.lumped.tables import format_table

    try:
        s = static_deflection(model)
    except ModelError as exc:
        return f"static load: {exc}"
    rows = [[name, *(f"{v:.5g}" for v in s.force_n[i]),
             *(f"{1e3 * v:.4g}" for v in s.deflection_m[i])] for i, name in enumerate(s.mounts)]
    head = ["mount", "force x N", "force y N", "force z N", "defl x mm", "defl y mm",
            "defl z mm"]
    return (f"static load under the weight {s.weight_n:.5g} N (mount local axes; force on "
            "the cab, deflection of its cab-side end):\n" + format_table(head, rows,
                                                                         "lrrrrrr"))
