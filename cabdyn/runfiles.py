"""The files of a cross-check run: results JSON, charts, mode images, ParaView
files and the report, written all or nothing.

:func:`write_outputs` stages every file and moves them into the output
directory only when all exist (:func:`cabdyn.outputs.staged_directory`);
:func:`write_files` writes them into a directory already staged by the caller
(:func:`cabdyn.pipeline.run` stages before it analyses, so that a bad output
path fails first).  The heavy modules (matplotlib, pyvista) load lazily.
"""

from __future__ import annotations

import threading
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cabdyn.core.progress import Progress, no_progress
from cabdyn.crosscheck import Comparison
from cabdyn.outputs import dump_json, staged_directory

if TYPE_CHECKING:
    from cabdyn.flexresponse import FlexResponse
    from cabdyn.inputs import RunInputs
    from cabdyn.pipeline import CrossCheck
    from cabdyn.render import ModeSet
    from cabdyn.renderpool import Pending, RenderPool

#: Steps of a run reported to the progress callback (analysis 0-3, files 4-6).
STEPS = 6


def staged_output(out: str | Path) -> AbstractContextManager[Path]:
    """The output directory of a run, staged (:func:`cabdyn.outputs.staged_directory`).

    Parameters
    ----------
    out : str or Path
        The output directory.

    Returns
    -------
    context manager yielding Path
        The staging directory; on failure nothing is left behind, not even the
        parent directories created for ``out``.
    """
    return staged_directory(out)


@dataclass(frozen=True)
class RunResult:
    """Files written by a run (relative to the output directory ``out``), and the notes
    of its response at the points (also in ``results.json`` and the report)."""

    out: Path
    files: tuple[Path, ...]
    notes: tuple[str, ...] = ()


def write_outputs(
    result: CrossCheck,
    out: str | Path,
    *,
    thesis: bool = False,
    gif: bool = False,
    render_indices: np.ndarray | None = None,
    limit: CrossCheck | None = None,
    progress: Progress = no_progress,
    opaque: bool = False,
    pdf: bool = False,
) -> RunResult:
    """Write results JSON, charts, mode images, ParaView files and the report.

    Everything is staged and moved into ``out`` only when all files exist.

    Parameters
    ----------
    result : CrossCheck
    out : str or Path
    thesis : bool
        Add the thesis's published values (BR-400) to the report.
    gif : bool
        Also write an animated GIF per rendered mode.
    render_indices : (k,) int, optional
        FE modes to render (default :meth:`CrossCheck.rendered_modes`).
    limit : CrossCheck, optional
        The stiff-cab limit (:func:`cabdyn.pipeline.stiff_limit`), reported beside the result.
    progress : callable
    opaque : bool
        Mode pictures without the translucent walls of the undeformed cab.
    pdf : bool
        Also write the report as ``report.pdf`` (A4 pages).

    Returns
    -------
    RunResult

    Raises
    ------
    ModelError
        ``out`` is a file or cannot be created.
    """
    with staged_output(out) as stage:
        files = write_files(result, stage, thesis=thesis, gif=gif,
                            render_indices=render_indices, limit=limit, progress=progress,
                            opaque=opaque, pdf=pdf)
    return RunResult(Path(out), files)


#: The lumped modes' overview sheet of a run, relative to its output directory.
LUMPED_OVERVIEW = Path("modes") / "lumped_modes_iso.png"


def preload_charts() -> threading.Thread:
    """Import the cross-check's assignment solver (``scipy.optimize``) and matplotlib's
    figure and Agg canvas in a background thread.

    A run starts it before the FE eigen-solve: the solver's factorisations and
    solves release the interpreter lock and the render worker waits for the modes
    then, so the imports (about 0.3 + 0.6 s of CPU) take time no one else is using
    instead of delaying the cross-check and the charts after the solve.  Those import
    the modules as usual (waiting for this import if it is still running); an import
    error is theirs to report, so it is not reported here.
    """
    def load() -> None:
        import importlib

        try:  # in the order the run needs them
            for name in ("scipy.optimize", "matplotlib.figure",
                         "matplotlib.backends.backend_agg"):
                importlib.import_module(name)
        except Exception:  # the run's own import raises it again where it is handled
            pass

    thread = threading.Thread(target=load, name="cabdyn-preload-charts", daemon=True)
    thread.start()
    return thread


def submit_lumped_overview(modes: ModeSet, stage: Path, *, pool: RenderPool | None = None,
                           opaque: bool = False) -> Pending:
    """Hand the lumped modes' overview sheet of a run to ``pool`` (in-process when
    ``None``), before the FE modes are known (:func:`cabdyn.pipeline.lumped_mode_set`)."""
    from cabdyn.renderpool import submit_overview

    return submit_overview(pool, modes, stage / LUMPED_OVERVIEW, opaque=opaque)


def submit_images(result: CrossCheck, stage: Path, *, pool: RenderPool | None = None,
                  gif: bool = False, opaque: bool = False,
                  render_indices: np.ndarray | None = None,
                  overview: Pending | None = None) -> tuple[Pending, ModeSet]:
    """Hand the mode pictures of a run to ``pool`` (in-process when ``None``).

    ``overview``: the lumped modes' sheet, if already handed to the pool
    (:func:`submit_lumped_overview`); otherwise it is handed over here.

    Returns
    -------
    (Pending, ModeSet)
        The jobs (collect them for the file list) and the FE modes they draw.
    """
    from cabdyn import render
    from cabdyn.renderpool import submit_modes

    idx = result.rendered_modes() if render_indices is None else np.asarray(render_indices)
    shown = result.mode_set(idx)
    if overview is None:
        overview = submit_lumped_overview(result.lumped_mode_set(), stage, pool=pool,
                                          opaque=opaque)
    pending = submit_modes(pool, shown, stage / "modes", views=render.VIEWS, gif=gif,
                           opaque=opaque, overview=overview)
    return pending, shown


def write_files(result: CrossCheck, stage: Path, *, thesis: bool = False, gif: bool = False,
                render_indices: np.ndarray | None = None, limit: CrossCheck | None = None,
                progress: Progress = no_progress, opaque: bool = False,
                images: tuple[Pending, ModeSet] | None = None,
                inputs: RunInputs | None = None, pdf: bool = False,
                response: FlexResponse | None = None) -> tuple[Path, ...]:
    """Write every file of a run into ``stage``, a directory staged by the caller.

    Parameters are those of :func:`write_outputs`, and

    images : (Pending, ModeSet), optional
        Pictures already handed to a render pool (:func:`submit_images`); by
        default they are drawn here, in this process.
    inputs : RunInputs, optional
        What the run was given, for the report's inputs section.
    response : FlexResponse, optional
        FE against lumped response at the model's points
        (:func:`cabdyn.pipeline.point_response`): ``results.json`` key ``response``, one
        PSD figure per point (``response/<point>.png``) and a report section.

    Returns
    -------
    tuple of Path
        The files written, relative to ``stage``, sorted.
    """
    from cabdyn import export, plots, report

    if images is None:
        images = submit_images(result, stage, gif=gif, opaque=opaque,
                               render_indices=render_indices)
    pending, shown = images
    data = result.as_dict()
    if limit is not None:
        bounds = limit.fe_modes.bounds
        data["stiff_limit"] = limit.comparison.as_dict() | {
            "stiffness_scale": limit.stiffness_scale,
            "requested_scale": limit.requested_scale or limit.stiffness_scale,
            "method": "eigen-solve" if bounds is None else "reduced basis",
            "eigenvalue_bounds": None if bounds is None else bounds}
    if inputs is not None:
        data["inputs"] = inputs.as_dict()
    response_charts: dict[str, Path] = {}
    if response is not None:
        data["response"] = response_summary(response)
        response_charts = response_figures(response, stage)
    (stage / "results.json").write_text(dump_json(data) + "\n")
    progress(3, STEPS, "cross-check charts")
    c = result.comparison
    reference = report.thesis_reference(result) if thesis else None
    charts = plots.cross_check_charts(c, stage, lumped_labels=result.lumped_modes.dominant,
                                      columns=heatmap_columns(c), reference=reference)
    progress(4, STEPS, "ParaView files")
    (stage / "paraview").mkdir()
    every = result.mode_set()
    export.write_paraview(every, result.model, stage / "paraview")
    progress(5, STEPS, "rendering mode shapes")
    pictures = pending.collect(progress)
    captions = {Path("modes") / f"{shown.stem(i)}_sheet.png": shown.caption(i)
                for i in range(shown.count)}
    progress(5, STEPS, "report and PDF" if pdf else "report")
    report.write_reports(result, stage, charts=charts,
                         images=[p.relative_to(stage) for p in pictures], thesis=thesis,
                         limit=limit, captions=captions, inputs=inputs, pdf=pdf,
                         response=response, response_charts=response_charts)
    progress(STEPS, STEPS, "done")
    return tuple(sorted(p.relative_to(stage) for p in stage.rglob("*") if p.is_file()))


def response_summary(response: FlexResponse) -> dict:
    """``results.json``'s ``response``: per point the FE and lumped RMS, ISO 2631-1
    weighted RMS, ``a_v`` and comfort band, and how the FE side was solved."""
    from cabdyn.core.mounts import DOFS
    from cabdyn.lumped.iso2631 import comfort_band

    fe = response.fe
    points = {}
    for pc in response.points:
        points[pc.attachment.point.name] = {
            side: {"rms": dict(zip(DOFS, loc.rms)),
                   "weighted_rms": dict(zip(DOFS, loc.weighted_rms)),
                   "a_v": loc.a_v, "comfort": comfort_band(loc.a_v)}
            for side, loc in (("fe", pc.fe), ("lumped", pc.lumped))}
    out = {"method": fe.method, "modes": fe.modes if fe.method == "modal" else None,
           "residual": bool(fe.residual) if fe.method == "modal" else None,
           "band_hz": [float(response.frequencies[0]), float(response.frequencies[-1])],
           "grid": response.grid, "frequencies": int(response.frequencies.size),
           "inputs": list(response.inputs), "points": points,
           "departure_hz": response.first_departure_hz(), "notes": list(response.notes)}
    if response.convergence is not None:
        out["mode_convergence"] = response.convergence.as_dict()
    return out


def response_figures(response: FlexResponse, stage: Path) -> dict[str, Path]:
    """One PSD figure per point (FE solid, lumped dashed), by point name, relative to
    ``stage``."""
    from cabdyn.flexplots import plot_point_comparison

    folder = stage / "response"
    folder.mkdir()
    names = response.lumped.axes.motion_names
    out = {}
    for i, pc in enumerate(response.points):
        name = pc.attachment.point.name
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or f"point{i}"
        path = plot_point_comparison(response.frequencies, pc, names, folder / f"{safe}.png",
                                     weightings=response.weightings)
        out[name] = path.relative_to(stage)
    return out


#: Largest number of FE modes shown as columns of the heat maps.
MAX_HEATMAP_COLUMNS = 40


def heatmap_columns(comparison: Comparison) -> int:
    """FE modes shown in the heat maps: up to 1.5 times the highest paired or lumped
    frequency (at least every paired mode), at most :data:`MAX_HEATMAP_COLUMNS`."""
    c = comparison
    top = max([c.lumped_frequencies_hz.max()]
              + [c.fe_frequencies_hz[p.fe] for p in c.pairs])
    n = int(np.searchsorted(c.fe_frequencies_hz, 1.5 * top, side="right"))
    last_pair = max((p.fe for p in c.pairs), default=0) + 1
    return max(min(n, MAX_HEATMAP_COLUMNS), last_pair, 1)
