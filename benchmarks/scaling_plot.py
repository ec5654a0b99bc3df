"""Time and memory of the FE phases against DOF, log-log, with fitted exponents.

Runs ``profile_fv16_cabdyn.py --n N`` for each size in a fresh process under
``/usr/bin/time -v`` (peak RSS), reads the CPU seconds of its phases and fits
``t = c DOF^p`` by least squares on the logarithms of the largest three sizes (the
smallest ones are dominated by start-up costs). Writes a JSON record and a figure:

    python benchmarks/scaling_plot.py --sizes 32 64 128 256 \\
        --json benchmarks/results/scaling_fv16.json --png docs/img/scaling_fv16.png

With ``--bigcab FILE`` the figure gains a panel with the phases of the refined BR-400
cab's ``cabdyn run`` from the last record of ``benchmarks/bigcab.py --json FILE``
(wall seconds between its progress lines; rendering runs in a worker process alongside, so
its row is the main process's wait for the pictures).
The machine is shared: the load average goes with every record.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

#: Figure series: name -> profile rows summed (CPU seconds).
SERIES = {
    "element kernels": ("kernel: stiffness", "kernel: mass"),
    "sparse assembly": ("assembly: structure", "assembly: K", "assembly: M"),
    "ordering + factorisation": ("node groups", "pencil pattern", "group graph",
                                 "ordering of the group graph", "factorisations"),
    "Lanczos (solves included)": ("Lanczos (eigsh)",),
    "Sturm check": ("Sturm check (L D L^T count)",),
    "solve_modes (all)": ("solve_modes",),
}


#: Refined-cab panel: phase -> the progress labels of ``cabdyn run`` it sums (their
#: numbers in brackets, e.g. "FE modes (120)", dropped).
CAB_PHASES = {
    "reading and assembly": ("reading and assembling the FE model",),
    "eigen-solve with Sturm counts": ("counting the response's FE modes (Sturm count)",
                                      "FE modes"),
    "stiff-cab limit": ("stiff-cab limit",),
    # the cross-check charts were drawn inside the response's step until they had a label
    # of their own: summed with it, records before and after compare
    "response at the points and the charts": ("response at the points (FE and lumped)",
                                              "cross-check charts"),
    "rendering (waiting for the worker)": ("rendering mode shapes", "rendering modes"),
}


def _phase_groups(phases: list[list]) -> dict[str, float]:
    """Wall seconds of each :data:`CAB_PHASES` entry from ``bigcab.py``'s
    ``[label, seconds]`` pairs."""
    out: dict[str, float] = {}
    for label, seconds in phases:
        base = re.sub(r" \([^)]*\)$", "", label) if label.startswith(("FE modes",
                                                                       "stiff-cab")) else label
        for name, labels in CAB_PHASES.items():
            if base in labels:
                out[name] = out.get(name, 0.0) + float(seconds)
    return out


def profile(n: int) -> dict:
    """One profile run: DOF, CPU seconds per phase, peak RSS, load average."""
    load = os.getloadavg()[0]
    cmd = ["/usr/bin/time", "-v", sys.executable, str(HERE / "profile_fv16_cabdyn.py"),
           "--n", str(n)]
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE, check=True)
    dof = int(re.search(r"(\d+) DOF", run.stdout).group(1))
    cpu = {}
    for line in run.stdout.splitlines():
        m = re.match(r"\s*(.+?)\s{2,}([\d.]+) s\s+([\d.]+) s\s*$", line)
        if m:
            cpu[m.group(1).strip()] = float(m.group(3))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", run.stderr).group(1))
    return {"n": n, "dof": dof, "cpu_s": cpu, "peak_rss_mb": rss / 1024,
            "load_before": round(load, 2), "load_after": round(os.getloadavg()[0], 2)}


def series(records: list[dict]) -> dict[str, np.ndarray]:
    """CPU seconds of each figure series, one value per record."""
    return {name: np.array([sum(r["cpu_s"].get(k, 0.0) for k in keys) for r in records])
            for name, keys in SERIES.items()}


def exponent(dof: np.ndarray, t: np.ndarray, last: int = 3) -> float:
    """Least-squares slope of log t against log DOF over the ``last`` largest sizes."""
    x, y = np.log(dof[-last:]), np.log(np.maximum(t[-last:], 1e-6))
    return float(np.polyfit(x, y, 1)[0])


def figure(records: list[dict], png: Path, bigcab: list[dict] | None) -> dict[str, float]:
    from matplotlib.figure import Figure

    dof = np.array([r["dof"] for r in records], dtype=float)
    data = series(records) | {"peak RSS [MB]": np.array([r["peak_rss_mb"] for r in records])}
    fits = {name: exponent(dof, t) for name, t in data.items()}
    panels = 3 if bigcab else 2
    fig = Figure(figsize=(5.0 * panels, 4.6))
    axes = fig.subplots(1, panels)
    for name, t in data.items():
        ax = axes[1] if name.startswith("peak") else axes[0]
        ax.loglog(dof, t, "o-", label=f"{name}: p = {fits[name]:.2f}")
    axes[0].set_title("FV16 plate: CPU time of the phases")
    axes[0].set_ylabel("CPU time [s]")
    axes[1].set_title("FV16 plate: peak memory")
    axes[1].set_ylabel("peak RSS [MB]")
    if bigcab:
        ok = [r for r in bigcab if r.get("returncode") == 0]
        cab_dof = np.array([r["dof"] for r in ok], dtype=float)
        rows = [_phase_groups(r["phases"]) for r in ok]
        for name in CAB_PHASES:
            t = np.array([row.get(name, 0.0) for row in rows])
            if t.max() > 0.05:
                axes[2].loglog(cab_dof, t, "o-",
                               label=f"{name}: p = {exponent(cab_dof, t):.2f}")
        wall = np.array([r["wall_s"] for r in ok])
        axes[2].loglog(cab_dof, wall, "k--",
                       label=f"whole process: p = {exponent(cab_dof, wall):.2f}")
        axes[2].set_title("refined BR-400 cab: cabdyn run phases")
        axes[2].set_ylabel("wall time [s]")
    for ax in axes:
        ax.set_xlabel("DOF")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("slopes p of t ~ DOF^p fitted over the three largest sizes", fontsize=9)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110, metadata={"Software": None})
    return fits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128, 256])
    parser.add_argument("--json", type=Path, required=True)
    parser.add_argument("--png", type=Path, required=True)
    parser.add_argument("--bigcab", type=Path, help="records of benchmarks/bigcab.py --json")
    args = parser.parse_args()
    records = [profile(n) for n in sorted(args.sizes)]
    bigcab = None
    if args.bigcab:  # the last record of benchmarks/bigcab.py --json: its runs
        bigcab = json.loads(args.bigcab.read_text())[-1]["runs"]
    fits = figure(records, args.png, bigcab)
    import numpy
    import scipy

    out = {"machine": {"python": platform.python_version(), "numpy": numpy.__version__,
                       "scipy": scipy.__version__, "cpus": os.cpu_count(),
                       "platform": platform.platform()},
           "records": records, "exponents": fits}
    args.json.write_text(json.dumps(out, indent=1) + "\n")
    for name, p in fits.items():
        print(f"{name:28s} p = {p:.2f}")


if __name__ == "__main__":
    main()
