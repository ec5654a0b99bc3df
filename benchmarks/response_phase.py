"""The response phase of ``cabdyn run`` in two source trees, alternated.

Two measurements, each alternating the trees (``--tree NAME=DIR``, each with its own
``DIR/.venv``) run after run:

- whole runs: ``cabdyn run MODEL`` under ``/usr/bin/time -v`` in a fresh process (wall,
  CPU, peak RSS, the phases from the progress stamps; :func:`bigcab.timed_process`), with
  the load average before and after; the first run of each tree keeps its
  ``results.json``, and every number of its ``response`` (and of the whole file) is
  compared with the first tree's;
- in-process (``--inprocess N``): one process per tree analyses the model once
  (``pipeline.analyse(..., response=True, flexibility=True)``, as the run does) and
  times ``pipeline.point_response`` ``N`` times (wall and CPU), then once more under
  ``tracemalloc`` for the peak of what it allocates.

    python benchmarks/response_phase.py --tree base=/tmp/base --tree new=. \\
        --model meshes/br400/cab.toml --repeat 3 --inprocess 7 --json FILE

Run models of 178 908 DOF and more under the shared lock, one benchmark at a time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bigcab import phases, timed_process

INPROCESS = r"""
import json, os, sys, time, tracemalloc
from cabdyn import pipeline
model, n = sys.argv[1], int(sys.argv[2])
result = pipeline.analyse(pipeline.load_model(model), response=True, flexibility=True)
walls, cpus = [], []
for _ in range(n):
    t, c = time.perf_counter(), time.process_time()
    pipeline.point_response(result)
    walls.append(time.perf_counter() - t)
    cpus.append(time.process_time() - c)
tracemalloc.start()
start = tracemalloc.get_traced_memory()[0]
pipeline.point_response(result)
peak = tracemalloc.get_traced_memory()[1] - start
print(json.dumps({"wall_s": walls, "cpu_s": cpus, "alloc_peak_mib": peak / 2**20,
                  "load_after": os.getloadavg()}))
"""


def numbers(a, b, path: str = "") -> tuple[float, list[str]]:
    """Largest relative difference of the numbers of two JSON trees, and where their
    structure or their strings differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        worst, where = 0.0, [f"{path}: keys differ"] if a.keys() != b.keys() else []
        for k in a.keys() & b.keys():
            w, d = numbers(a[k], b[k], f"{path}/{k}")
            worst, where = max(worst, w), where + d
        return worst, where
    if isinstance(a, list) and isinstance(b, list):
        worst, where = 0.0, [f"{path}: lengths differ"] if len(a) != len(b) else []
        for i, (x, y) in enumerate(zip(a, b)):
            w, d = numbers(x, y, f"{path}[{i}]")
            worst, where = max(worst, w), where + d
        return worst, where
    if isinstance(a, bool) or isinstance(b, bool) or not (
            isinstance(a, (int, float)) and isinstance(b, (int, float))):
        return 0.0, [] if a == b else [f"{path}: {a!r} != {b!r}"]
    if a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a)
                  and math.isnan(b)):
        return 0.0, []
    return abs(a - b) / max(abs(a), abs(b)), []


def response_phase(rows: list[tuple[str, float]]) -> dict[str, float]:
    """The response step, the cross-check charts (a step of their own only in trees that
    label it) and their sum, wall seconds."""
    got = dict(rows)
    resp = got.get("response at the points (FE and lumped)", float("nan"))
    charts = got.get("cross-check charts", 0.0)
    return {"response": resp, "charts": charts, "response_and_charts": resp + charts}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", action="append", required=True, metavar="NAME=DIR")
    parser.add_argument("--model", required=True, type=Path)
    parser.add_argument("--repeat", type=int, default=2, help="whole runs per tree")
    parser.add_argument("--inprocess", type=int, default=0, metavar="N",
                        help="also time point_response N times in one process per tree")
    parser.add_argument("--limit-gb", type=float, default=14.0)
    parser.add_argument("--json", type=Path, help="append the record to this JSON list")
    args = parser.parse_args()
    trees = [(t.split("=", 1)[0], Path(t.split("=", 1)[1]).resolve()) for t in args.tree]
    model = args.model.resolve()
    work = Path(tempfile.mkdtemp(prefix="response-phase-"))
    record: dict = {"model": str(model), "runs": [], "inprocess": [], "compare": {}}
    kept: dict[str, dict] = {}
    for i in range(args.repeat):
        for name, tree in trees:
            out = work / f"out-{name}"
            shutil.rmtree(out, ignore_errors=True)
            python = str(tree / ".venv" / "bin" / "python")
            r = timed_process([python, "-m", "cabdyn", "run", str(model), "--out", str(out)],
                              args.limit_gb * 1e9, cwd=tree)
            r["phases"] = phases(r.pop("stamps"))
            r.pop("stdout")
            r.update(tree=name, repeat=i, **response_phase(r["phases"]))
            if r["returncode"] == 0 and name not in kept:
                kept[name] = json.loads((out / "results.json").read_text())
            shutil.rmtree(out, ignore_errors=True)
            record["runs"].append(r)
            print(json.dumps({k: r[k] for k in ("tree", "wall_s", "cpu_s", "max_rss_single_mib",
                                                "peak_tree_rss_mib", "load_before",
                                                "load_after", "response", "charts",
                                                "response_and_charts", "returncode")}),
                  flush=True)
    for _ in range(1 if args.inprocess else 0):
        for name, tree in trees:
            python = str(tree / ".venv" / "bin" / "python")
            load = os.getloadavg()
            p = subprocess.run([python, "-c", INPROCESS, str(model), str(args.inprocess)],
                               cwd=tree, capture_output=True, text=True, check=True)
            r = json.loads(p.stdout.strip().splitlines()[-1]) | {"tree": name,
                                                                 "load_before": load}
            record["inprocess"].append(r)
            print(json.dumps(r), flush=True)
    if len(kept) > 1:
        (first, ref), *others = kept.items()
        for name, data in others:
            whole, where = numbers(data, ref)
            resp, rwhere = numbers(data.get("response"), ref.get("response"))
            record["compare"][f"{name} vs {first}"] = {
                "response_largest_relative": resp, "response_differences": rwhere,
                "results_largest_relative": whole, "results_differences": where[:20]}
        print(json.dumps(record["compare"]), flush=True)
    shutil.rmtree(work, ignore_errors=True)
    if args.json:
        old = json.loads(args.json.read_text()) if args.json.exists() else []
        args.json.write_text(json.dumps([*old, record], indent=1) + "\n")


if __name__ == "__main__":
    main()
