"""``cabdyn run`` and the deck export on the generated BR-400 cab refined towards 1 M DOF.

For each element size of the ladder: generate the cab into a scratch directory
(``python -m cabdyn.meshes.generate_br400 --element-size H --out DIR``; the committed
``meshes/br400`` files are never touched), run ``cabdyn run`` under
``/usr/bin/time -v`` in a fresh process and record

- wall and CPU time (user + system of the process and its children),
- peak RSS: ``Maximum resident set size`` of ``/usr/bin/time`` (the largest single
  process) and the peak of the *sum* over the process tree (the main process plus the
  render worker), sampled every 0.2 s; a run whose tree passes ``--limit-gb`` is killed
  and reported as aborted,
- the phases, from the time stamps of the progress lines on stderr,
- the load average (``os.getloadavg``) before and after,
- the first FE frequencies (``results.json``), to compare states of the code.

With ``--profile`` each size is run a second time in-process (``workers=0``: rendering
in the same process) with timers on the assembly, the factorisations, the Lanczos
iterations, the Sturm count and the rendering (``phase_profile``).  With ``--export``
the largest cab is also written with ``cabdyn fem export --format inp`` and ``bdf``
(timed the same way) and, with ``--ccx``, with ``--format ccx`` (the dialect CalculiX 2.20
runs) and solved by CalculiX's ``ccx`` (a peer, not a dependency of cabdyn; the peer
comparison on every size is ``calculix_cab.py``).

    python benchmarks/bigcab.py --sizes 0.1 0.043 0.021 0.012 0.0085 --export --ccx \\
        --json benchmarks/results/bigcab.json --png benchmarks/results/bigcab.png
    python benchmarks/bigcab.py --plot benchmarks/results/bigcab.json --png FILE  # redraw

The machine is shared: the load average goes with every timing.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

#: Element sizes [m] of the default ladder: 9.8 k, 49 k, 180 k, 519 k and 991 k DOF.
SIZES = (0.1, 0.043, 0.021, 0.012, 0.0085)
PAGE = os.sysconf("SC_PAGE_SIZE")


def tree_rss(root: int) -> int:
    """Resident set size [bytes] summed over ``root`` and all its descendants."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat") as f:
                stat = f.read()
            with open(f"/proc/{entry.name}/statm") as f:
                resident = int(f.read().split()[1])
        except (OSError, IndexError, ValueError):
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        pid = int(entry.name)
        children.setdefault(int(fields[1]), []).append(pid)
        rss[pid] = resident * PAGE
    total, stack = 0, [root]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        stack.extend(children.get(pid, []))
    return total


def timed_process(cmd: list[str], limit_bytes: float, env: dict | None = None,
                  cwd: Path | None = None) -> dict:
    """Run ``cmd`` under ``/usr/bin/time -v``: wall, CPU, RSS, progress stamps, abort."""
    load_before = os.getloadavg()
    start = time.perf_counter()
    proc = subprocess.Popen(["/usr/bin/time", "-v", *cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=cwd,
                            start_new_session=True)
    stamps: list[tuple[float, str]] = []
    out: list[str] = []

    def read_err() -> None:
        for line in proc.stderr:
            stamps.append((time.perf_counter() - start, line.rstrip("\n")))

    def read_out() -> None:
        out.extend(proc.stdout)

    readers = [threading.Thread(target=read_err), threading.Thread(target=read_out)]
    for r in readers:
        r.start()
    peak, aborted = 0, False
    while proc.poll() is None:
        peak = max(peak, tree_rss(proc.pid))
        if peak > limit_bytes and not aborted:
            aborted = True
            os.killpg(proc.pid, signal.SIGKILL)  # the session started above: only this run
        time.sleep(0.2)
    for r in readers:
        r.join()
    wall = time.perf_counter() - start
    text = "\n".join(s for _, s in stamps)

    def field(name: str) -> float:
        m = re.search(rf"{re.escape(name)}: ([0-9.:]+)", text)
        return float(m.group(1)) if m and ":" not in m.group(1) else float("nan")

    return {
        "command": " ".join(cmd),
        "returncode": proc.returncode,
        "aborted_over_limit": aborted,
        "wall_s": round(wall, 2),
        "cpu_s": round(field("User time (seconds)") + field("System time (seconds)"), 2),
        "user_s": field("User time (seconds)"),
        "system_s": field("System time (seconds)"),
        "max_rss_single_mib": round(field("Maximum resident set size (kbytes)") / 1024, 1),
        "peak_tree_rss_mib": round(peak / 2**20, 1),
        "load_before": [round(v, 2) for v in load_before],
        "load_after": [round(v, 2) for v in os.getloadavg()],
        "stamps": stamps,
        "stdout": "".join(out),
        "error_tail": [s for _, s in stamps if not s.startswith("\t")][-6:]
        if proc.returncode else [],
    }


def phases(stamps: list[tuple[float, str]]) -> list[tuple[str, float]]:
    """Wall time from each progress label to the next (the first from process start)."""
    rows, last, label = [], 0.0, "start-up and imports"
    for t, text in stamps:
        if not text.startswith("  ") or text.startswith("\t"):
            continue
        text = text.strip()
        name = text.rsplit(" ", 1)[0] if re.search(r"\d+/\d+$", text) else text
        if name != label:
            rows.append((label, round(t - last, 2)))
            last, label = t, name
    return rows


def generate(size: float, work: Path) -> tuple[Path, int]:
    """The cab at element size ``size`` [m] in ``work``; its model file and node count."""
    folder = work / f"h{size:g}"
    if not (folder / "cab.toml").exists():
        subprocess.run([sys.executable, "-m", "cabdyn.meshes.generate_br400",
                        "--element-size", str(size), "--out", str(folder)],
                       check=True, stdout=subprocess.DEVNULL)
    import meshio

    nodes = len(meshio.read(folder / "cab.msh").points)
    return folder / "cab.toml", nodes


def frequencies(out: Path, n: int = 8) -> list[float]:
    """The first ``n`` FE frequencies [Hz] of a run's ``results.json``."""
    data = json.loads((out / "results.json").read_text())
    found = _find(data, "fe_frequencies_hz")
    return [float(f) for f in (found or [])[:n]]


def _find(data, key: str):
    if isinstance(data, dict):
        if key in data:
            return data[key]
        for v in data.values():
            hit = _find(v, key)
            if hit is not None:
                return hit
    return None


PROFILE_CODE = r"""
import json, sys, time
from pathlib import Path
import numpy as np
TIMES, CPU, COUNTS, DEPTH = {}, {}, {}, {}
def timed(name, fn):
    def wrapper(*a, **k):
        if DEPTH.get(name):  # a timed call inside another of the same name: count once
            return fn(*a, **k)
        DEPTH[name] = 1
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return fn(*a, **k)
        finally:
            DEPTH[name] = 0
            TIMES[name] = TIMES.get(name, 0.0) + time.perf_counter() - t0
            CPU[name] = CPU.get(name, 0.0) + time.process_time() - c0
            COUNTS[name] = COUNTS.get(name, 0) + 1
    return wrapper
import cabdyn.pipeline as pipeline, cabdyn.fem.system as system
import cabdyn.fem.shift_invert as si, cabdyn.fem.modal as modal, cabdyn.fem.sturm as sturm
import cabdyn.render as render, cabdyn.export as export, cabdyn.report as report
import cabdyn.fem.loader as loader, cabdyn.crosscheck as crosscheck, cabdyn.fem.linalg as linalg
import cabdyn.fem.pardiso as pardiso
pipeline.load_model = timed("reading the model", pipeline.load_model)
pipeline.build_system = timed("assembly (build_system)", pipeline.build_system)
if hasattr(pipeline, "stiffened_system"):
    pipeline.stiffened_system = timed("stiffened system (limit)", pipeline.stiffened_system)
pipeline.mass_properties = timed("mass properties", pipeline.mass_properties)
pipeline.modal_analysis = timed("modal analyses (both)", pipeline.modal_analysis)
si.factorize = timed("shift-invert factorisations", si.factorize)
modal.factorize = timed("shift-invert factorisations", modal.factorize)
si.lanczos_modes = timed("Lanczos incl. solves", si.lanczos_modes)
modal.lanczos_modes = timed("Lanczos incl. solves", modal.lanczos_modes)
if hasattr(si, "block_modes"):
    si.block_modes = timed("Lanczos incl. solves", si.block_modes)
pardiso._solve = timed("solves with the factor", pardiso._solve)
sturm.inertia = timed("Sturm count (LDL^T)", sturm.inertia)
pipeline.compare = timed("cross-check (compare)", pipeline.compare)
pipeline.structure_strain_share = timed("strain share", pipeline.structure_strain_share)
pipeline.stiff_limit = timed("stiff-cab limit (all)", pipeline.stiff_limit)
import cabdyn.fem.response as response
response.factorize = timed("residual factorisation", response.factorize)
response.modal_superposition = timed("modal superposition", response.modal_superposition)
render.Canvas.image = timed("rendering: images", render.Canvas.image)
render.save_png = timed("rendering: PNG files", render.save_png)
export.write_paraview = timed("ParaView files", export.write_paraview)
t0, c0 = time.perf_counter(), time.process_time()
pipeline.run(sys.argv[1], sys.argv[2], workers=0)
TIMES["run (total)"], CPU["run (total)"] = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"wall_s": TIMES, "cpu_s": CPU, "counts": COUNTS}))
"""


def profile(model: Path, out: Path, limit: float) -> dict:
    """Timers inside one in-process run (rendering in the main process)."""
    r = timed_process([sys.executable, "-c", PROFILE_CODE, str(model), str(out)], limit)
    if r["returncode"] == 0:
        r["phase_profile"] = json.loads(r["stdout"].strip().splitlines()[-1])
    r.pop("stdout")
    return r


def ccx_run(deck: Path, limit: float, timeout_s: int = 1200) -> dict:
    """CalculiX on the exported deck, in the deck's folder, stopped after ``timeout_s``."""
    ccx = shutil.which("ccx")
    if ccx is None:
        return {"skipped": "ccx not found (apt-get install calculix-ccx)"}
    env = dict(os.environ, OMP_NUM_THREADS=str(os.cpu_count()),
               CCX_NPROC_EQUATION_SOLVER=str(os.cpu_count()))
    r = timed_process(["timeout", str(timeout_s), ccx, "-i", deck.stem], limit, env=env,
                      cwd=deck.parent)
    r["timed_out"] = r["returncode"] == 124
    dat = deck.with_suffix(".dat")
    if dat.exists():
        r["frequencies_hz"] = _ccx_frequencies(dat.read_text())
    r.pop("stdout")
    return r


def _ccx_frequencies(text: str, n: int = 8) -> list[float]:
    """The first ``n`` frequencies [Hz] (CYCLES/TIME column) of a ccx ``.dat`` file."""
    rows = re.findall(r"^\s*\d+\s+\S+\s+\S+\s+(\S+)\s+\S+\s*$",
                      text.split("E I G E N V A L U E   O U T P U T")[-1].split("P A R")[0],
                      re.M)
    return [float(v) for v in rows[:n]]


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    found = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "pypardiso", "mkl", "pyvista", "vtk", "meshio", "cabdyn"):
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            pass
    return found


def machine() -> dict:
    cpu = ""
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    mem = os.sysconf("SC_PHYS_PAGES") * PAGE / 2**30
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": round(mem, 1),
            "kernel": platform.release()}


def plot(records: list[dict], png: Path, label: str | None = None) -> None:
    """Log-log figure of the runs of one record (``label``, default the last): the phases
    and the whole process (wall) and the peak memory of the process tree against DOF."""
    import numpy as np
    from matplotlib.figure import Figure

    rec = next(r for r in reversed(records) if label is None or r["label"] == label)
    runs = [r for r in rec["runs"] if r["returncode"] == 0]
    dof = np.array([r["dof"] for r in runs], dtype=float)
    fig = Figure(figsize=(10.0, 4.4))
    ax, mem = fig.subplots(1, 2)
    def bare(name: str) -> str:  # "FE modes (120)", "stiff-cab limit (E x 1000)": one line each
        return re.sub(r" \([^)]*\d[^)]*\)$", "", name)

    table = [{bare(n): t for n, t in r["phases"]} for r in runs]
    for name in table[-1]:
        t = np.array([row.get(name, np.nan) for row in table])
        if np.isfinite(t).sum() >= 2 and np.nanmax(t) >= 1.0:
            ax.loglog(dof, t, "o-", ms=3, label=name)
    ax.loglog(dof, [r["wall_s"] for r in runs], "k--", label="whole process")
    ax.axhline(60.0, color="r", lw=0.8, label="target 60 s")
    ax.set_ylabel("wall time [s]")
    ax.set_title("cabdyn run, refined BR-400 cab: phases", fontsize=9)
    gib = np.array([r["peak_tree_rss_mib"] for r in runs]) / 1024
    slope = np.polyfit(np.log(dof[-2:]), np.log(gib[-2:]), 1)[0] if len(dof) > 1 else np.nan
    mem.loglog(dof, gib, "o-", label=f"peak RSS, process tree (last slope {slope:.2f})")
    mem.axhline(12e9 / 2**30, color="r", lw=0.8, label="target 12 GB")
    mem.set_ylabel("GiB")
    mem.set_title("peak memory", fontsize=9)
    loads = [v for r in runs for v in (r["load_before"][0], r["load_after"][0])]
    for a in (ax, mem):
        a.set_xlabel("DOF")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=6)
    fig.suptitle(f"{rec['label']} ({rec['date']}, {rec['machine']['cores']} cores, "
                 f"load average {min(loads):.1f}-{max(loads):.1f})", fontsize=9)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100, metadata={"Software": None})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=list(SIZES),
                        help="element sizes [m] (0.1 is the committed cab)")
    parser.add_argument("--work", type=Path, help="scratch directory (default: a temporary one)")
    parser.add_argument("--limit-gb", type=float, default=14.0,
                        help="kill a run whose process tree passes this RSS [GB]")
    parser.add_argument("--profile", action="store_true", help="also time phases in-process")
    parser.add_argument("--export", action="store_true",
                        help="time cabdyn fem export (inp, bdf) on the largest size")
    parser.add_argument("--ccx", action="store_true",
                        help="also export --format ccx and run CalculiX on that deck")
    parser.add_argument("--label", default="")
    parser.add_argument("--keep", metavar="TAG",
                        help="keep each run's results.json as WORK/results-TAG-hSIZE.json")
    parser.add_argument("--json", type=Path, help="append the record to this JSON list")
    parser.add_argument("--png", type=Path, help="figure of the record's runs against DOF")
    parser.add_argument("--plot", type=Path, metavar="JSON",
                        help="only draw --png from the last record (or --label) of JSON")
    args = parser.parse_args()
    if args.plot:
        plot(json.loads(args.plot.read_text()), args.png or args.plot.with_suffix(".png"),
             args.label or None)
        return
    limit = args.limit_gb * 1e9
    tmp = None
    if args.work is None:
        tmp = tempfile.TemporaryDirectory(prefix="bigcab-")
        args.work = Path(tmp.name)
    args.work.mkdir(parents=True, exist_ok=True)
    record = {"label": args.label, "date": time.strftime("%Y-%m-%d %H:%M"),
              "machine": machine(), "versions": versions(), "runs": []}
    cabdyn = [sys.executable, "-m", "cabdyn"]
    for size in args.sizes:
        model, nodes = generate(size, args.work)
        out = args.work / f"out-h{size:g}"
        shutil.rmtree(out, ignore_errors=True)
        r = timed_process([*cabdyn, "run", str(model), "--out", str(out)], limit)
        r.update(element_size_m=size, nodes=nodes, dof=6 * nodes, phases=phases(r["stamps"]))
        if r["returncode"] == 0:
            r["fe_frequencies_hz"] = frequencies(out)
            if args.keep:
                shutil.copy(out / "results.json",
                            args.work / f"results-{args.keep}-h{size:g}.json")
        r.pop("stamps")
        r.pop("stdout")
        shutil.rmtree(out, ignore_errors=True)
        print(json.dumps({k: v for k, v in r.items() if k != "phases"}), flush=True)
        print("  " + "; ".join(f"{n} {t}" for n, t in r["phases"]), flush=True)
        if args.profile and not r["aborted_over_limit"]:
            p = profile(model, out, limit)
            shutil.rmtree(out, ignore_errors=True)
            r["profile"] = p
            print("  profile: " + json.dumps(p.get("phase_profile")), flush=True)
        record["runs"].append(r)
    if args.export:
        size = min(args.sizes)
        model, nodes = generate(size, args.work)
        for fmt in ("inp", "bdf", *(("ccx",) if args.ccx else ())):
            name = "cab-ccx.inp" if fmt == "ccx" else f"cab.{fmt}"
            deck = args.work / f"export-h{size:g}" / name
            deck.parent.mkdir(exist_ok=True)
            r = timed_process([*cabdyn, "fem", "export", str(model), "--format", fmt,
                               "--out", str(deck)], limit)
            r.update(format=fmt, element_size_m=size, dof=6 * nodes,
                     deck_mib=round(deck.stat().st_size / 2**20, 1) if deck.exists() else None)
            r.pop("stamps")
            r.pop("stdout")
            print(json.dumps(r), flush=True)
            record.setdefault("export", []).append(r)
            if fmt == "ccx" and r["returncode"] == 0:
                c = ccx_run(deck, limit)
                c.update(element_size_m=size, dof=6 * nodes)
                print(json.dumps(c), flush=True)
                record["ccx"] = c
    # the interpreter and the scratch directory are this machine's: recorded generically
    record = json.loads(json.dumps(record).replace(sys.executable, "python")
                        .replace(str(args.work), "WORK"))
    if args.json:
        old = json.loads(args.json.read_text()) if args.json.exists() else []
        args.json.write_text(json.dumps([*old, record], indent=1) + "\n")
    if args.png:
        plot([record], args.png)
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
