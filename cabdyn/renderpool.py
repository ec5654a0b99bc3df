"""Mode pictures rendered in worker processes while the caller goes on computing.

A run hands its rendering to :class:`RenderPool` as soon as the FE modes are
known and writes its charts, ParaView files and the stiff-cab limit meanwhile.
Each worker is a fresh interpreter (``spawn``: no state inherited from the
caller) that imports pyvista and opens its off-screen windows while the caller
is still analysing; it renders one mode per job (its views, the sheet tiled
from them and, if asked, the GIF) and writes the files itself.  The pictures
are those :func:`cabdyn.render.render_modes` draws in-process, pixel for pixel:
every image is what a fresh window, warmed up the same way, draws (:class:`cabdyn.render.Canvas`).

With ``workers=0`` nothing is started and the same jobs run in the caller's
process when their results are collected.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cabdyn.core.progress import Progress, no_progress
from cabdyn.render import ModeSet

#: Worker processes used by default.  One: it renders while this process computes the
#: stiff-cab limit, charts and ParaView files; a second costs another VTK start-up
#: (about 1.1 s of CPU) and was slower on a busy 2-core machine
#: (benchmarks/results/run_outputs.md).
DEFAULT_WORKERS = 1 if (os.cpu_count() or 1) > 1 else 0

_CANVASES: dict = {}  # per worker process: one window per (size, opaque)


def _canvas(size: tuple[int, int], opaque: bool):
    from cabdyn.render import Canvas

    key = (tuple(size), bool(opaque))
    if key not in _CANVASES:
        _CANVASES[key] = Canvas(size, opaque=opaque)
    return _CANVASES[key]


def _exit_now() -> None:
    """End a worker process without tearing its interpreter down.

    Registered last, this exit handler runs first: the windows' release and the
    module teardown (about 0.2 s of a run's shut-down, for nothing: every file the
    worker wrote is complete and closed by then) are skipped.
    """
    os._exit(0)


def _start_worker(quiet_vtk: bool, opaque: bool) -> None:
    """Worker initialiser: silence VTK if the application asked, open the window."""
    import atexit

    atexit.register(_exit_now)
    if quiet_vtk:
        from vtkmodules.vtkCommonCore import vtkObject

        vtkObject.GlobalWarningDisplayOff()
    from cabdyn.render import WINDOW_SIZE

    _canvas(WINDOW_SIZE, opaque)


def mode_job(modes: ModeSet, i: int, out: Path, *, views: tuple[str, ...], sheet: bool,
             gif: bool, gif_frames: int, opaque: bool) -> list[Path]:
    """Render mode index ``i`` of ``modes`` into ``out`` (see :func:`render.render_modes`)."""
    from cabdyn import render

    canvas = _canvas(render.WINDOW_SIZE, opaque)
    stem = modes.stem(i)
    images = [canvas.image(modes, i, v) for v in views]
    written = [render.save_png(img, out / f"{stem}_{v}.png") for img, v in zip(images, views)]
    if sheet:
        written.append(render.save_png(render.tile(images), out / f"{stem}_sheet.png"))
    if gif:
        written.append(render.render_gif(modes, i, out / f"{stem}.gif", frames=gif_frames,
                                         canvas=_canvas(render.GIF_SIZE, opaque)))
    return written


def overview_job(modes: ModeSet, path: Path, *, view: str, columns: int,
                 opaque: bool) -> list[Path]:
    """Every mode of ``modes`` in one view, tiled into one PNG."""
    from cabdyn import render

    canvas = _canvas(render.WINDOW_SIZE, opaque)
    images = [canvas.image(modes, i, view) for i in range(modes.count)]
    return [render.save_png(render.tile(images, columns), path)]


@dataclass
class Pending:
    """Jobs handed to a pool (futures) or kept to run in-process (callables)."""

    items: list[Future | Callable[[], list[Path]]] = field(default_factory=list)

    def cancel(self) -> None:
        """Cancel the jobs not started and wait for the running ones (before a staged
        directory is removed, so that no worker writes into it afterwards)."""
        from concurrent.futures import wait

        futures = [f for f in self.items if isinstance(f, Future)]
        for f in futures:
            f.cancel()
        wait(futures)

    def collect(self, progress: Progress = no_progress) -> list[Path]:
        """Every job's files, in submission order; re-raises a job's error."""
        written: list[Path] = []
        for k, item in enumerate(self.items):
            written.extend(item.result() if isinstance(item, Future) else item())
            progress(k + 1, len(self.items), "rendering modes")
        return written


class RenderPool:
    """Worker processes for mode pictures (a context manager).

    Parameters
    ----------
    workers : int
        Processes to start; 0 renders in the caller's process.
    quiet_vtk : bool
        Silence VTK's console warnings in the workers (the command line's choice).
    opaque : bool
        Window style the workers open in advance (:class:`cabdyn.render.Canvas`).
    """

    def __init__(self, workers: int = DEFAULT_WORKERS, *, quiet_vtk: bool = False,
                 opaque: bool = False) -> None:
        self.executor = None
        if workers > 0:
            import multiprocessing

            self.executor = ProcessPoolExecutor(
                workers, mp_context=multiprocessing.get_context("spawn"),
                initializer=_start_worker, initargs=(quiet_vtk, opaque))
            for _ in range(workers):  # start every worker now, so that it imports meanwhile
                self.executor.submit(int)

    def __enter__(self) -> RenderPool:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the workers (jobs not yet started are cancelled)."""
        if self.executor is not None:
            self.executor.shutdown(wait=True, cancel_futures=True)
            self.executor = None

    def submit(self, fn: Callable[..., list[Path]], *args, **kwargs):
        """A future of ``fn(*args, **kwargs)``, or the call itself without workers."""
        if self.executor is None:
            return lambda: fn(*args, **kwargs)
        return self.executor.submit(fn, *args, **kwargs)


def submit_overview(pool: RenderPool | None, modes: ModeSet, path: Path, *,
                    opaque: bool = False) -> Pending:
    """Hand the overview sheet of ``modes`` (every mode in the iso view, 3 columns) to
    ``pool``; ``path``'s folder is created."""
    pool = pool or RenderPool(0)
    path.parent.mkdir(parents=True, exist_ok=True)
    return Pending([pool.submit(overview_job, modes, path, view="iso", columns=3,
                                opaque=opaque)])


def submit_modes(pool: RenderPool | None, modes: ModeSet, out: Path, *,
                 views: tuple[str, ...], sheet: bool = True, gif: bool = False,
                 gif_frames: int = 16, opaque: bool = False,
                 overview: Pending | None = None) -> Pending:
    """Hand every mode of ``modes`` to ``pool``.

    Each job gets only its own mode, so that little is sent to the worker.
    ``overview``: the jobs of an overview sheet already handed to the pool
    (:func:`submit_overview`), which come first in the result.
    """
    pool = pool or RenderPool(0)
    out.mkdir(parents=True, exist_ok=True)
    pending = Pending(list(overview.items) if overview is not None else [])
    for i in range(modes.count):
        pending.items.append(pool.submit(mode_job, subset(modes, i), 0, out, views=views,
                                         sheet=sheet, gif=gif, gif_frames=gif_frames,
                                         opaque=opaque))
    return pending


def subset(modes: ModeSet, i: int) -> ModeSet:
    """``modes`` reduced to its mode index ``i`` (same mesh, markers and names)."""
    import dataclasses

    k = slice(i, i + 1)
    return dataclasses.replace(
        modes, displacements=np.asarray(modes.displacements)[k],
        rotations=None if modes.rotations is None else np.asarray(modes.rotations)[k],
        frequencies_hz=np.asarray(modes.frequencies_hz)[k], labels=modes.labels[k],
        numbers=np.asarray(modes.numbers)[k])
