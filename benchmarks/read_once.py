"""The mesh read and the free-DOF problem of a run, timed in-process.

Two modes, both for one cab model (e.g. a generated one, ``bigcab.py``):

``phases MODEL``
    ``load_model``, ``build_system`` and the reduction + free-DOF problem + pencil
    pattern of the main analysis: made once with ``FESystem.free_pencil`` (the count
    and the solve share it); in a tree without it (a copy of the code before,
    ``git archive``) twice, as ``response_modes`` and ``modal_analysis`` made them.

``run MODEL --out DIR [cabdyn run options]``
    A whole ``cabdyn run`` in this process, with cumulative timers (wall seconds and
    calls) on reading the mesh, ``load_model``, the ``T^T A T`` reductions, the
    free-DOF problem (``free_pencil``; ``modal._reduced`` before) and the pencil's
    pattern (``Pencil._build``), printed as one ``PHASES {...}`` line on stderr at exit.
    Run it under ``/usr/bin/time -v`` for the process's wall, CPU and peak RSS.

    nice -n 10 python benchmarks/read_once.py phases /tmp/cab/h0.0085/cab.toml
    /usr/bin/time -v nice -n 10 python benchmarks/read_once.py run CAB.toml --out OUT

The machine is shared: give the load average (``uptime``) with every figure.
"""

from __future__ import annotations

import atexit
import json
import resource
import sys
import time
from collections import defaultdict

TIMES: defaultdict[str, float] = defaultdict(float)
CALLS: defaultdict[str, int] = defaultdict(int)


def _timed(owner, name: str, label: str) -> None:
    real = getattr(owner, name)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            TIMES[label] += time.perf_counter() - start
            CALLS[label] += 1

    setattr(owner, name, timed)


def _since(start: tuple[float, float]) -> str:
    return (f"{time.perf_counter() - start[0]:.3f} s wall, "
            f"{time.process_time() - start[1]:.3f} s CPU")


def phases(model_path: str) -> None:
    """Print the in-process phase timings of ``model_path`` (module docstring)."""
    from cabdyn.fem.system import FESystem, build_system
    from cabdyn.pipeline import load_model

    start = time.perf_counter(), time.process_time()
    model = load_model(model_path)
    print("load_model", _since(start))
    start = time.perf_counter(), time.process_time()
    system = build_system(model)
    print("build_system", _since(start))
    start = time.perf_counter(), time.process_time()
    if hasattr(FESystem, "free_pencil"):
        made = system.free_pencil()  # the count's and the solve's
        made.pencil.upper(0.0)  # its pattern, built by the first factorisation
        builds = 1
    else:  # the code before: the count and the solve each made their own
        from cabdyn.fem import modal

        for _ in range(2):
            K, M, fixed = system.reduced()
            _, _, _, pencil = modal._reduced(K, M, fixed)
            pencil.upper(0.0)
            del K, M, pencil  # one at a time, as the run had them
        builds = 2
    print(f"reduce + free-DOF problem + pattern x {builds}", _since(start))
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


def run(argv: list[str]) -> int:
    """``cabdyn run ARGV`` with the phase timers (module docstring)."""
    import cabdyn.fem.constraints as constraints
    import cabdyn.fem.loader as loader
    import cabdyn.fem.modal as modal
    import cabdyn.fem.pencil as pencil
    import cabdyn.fem.system as system
    import cabdyn.pipeline as pipeline
    from cabdyn.cli import main

    _timed(loader, "read_mesh", "read_mesh")
    _timed(pipeline, "load_model", "load_model")
    _timed(constraints.Reduction, "reduce", "reduce")
    _timed(pencil.Pencil, "_build", "pattern")
    if hasattr(pencil, "free_pencil"):
        _timed(modal, "free_pencil", "free_problem")
        _timed(system, "free_pencil", "free_problem")
    else:
        _timed(modal, "_reduced", "free_problem")
    atexit.register(lambda: print("PHASES " + json.dumps(
        {k: [round(TIMES[k], 3), CALLS[k]] for k in sorted(TIMES)}), file=sys.stderr))
    return main(["run", *argv])


if __name__ == "__main__":  # not in the render workers (spawned: they import this module)
    if len(sys.argv) > 2 and sys.argv[1] == "phases":
        phases(sys.argv[2])
    elif len(sys.argv) > 2 and sys.argv[1] == "run":
        sys.exit(run(sys.argv[2:]))
    else:
        sys.exit(__doc__)
