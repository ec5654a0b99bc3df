"""Run the FV16 benchmark for cabdyn, pyfe3d and CalculiX; write results/fv16.{json,md}.

Each (code, mesh) pair runs in its own process under ``/usr/bin/time -v``, one after
the other, so that the peak resident set size is that run's alone and no two runs
compete for the cores.  Every code gets the same thread count (``--threads``, applied
through ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` and CalculiX's ``CCX_NPROC_*``).

Usage::

    python benchmarks/run_fv16.py                       # 64, 128, 256; all codes
    python benchmarks/run_fv16.py --sizes 64 --codes cabdyn pyfe3d
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from fv16_common import NAFEMS_HZ  # noqa: E402

# Barton's semi-analytical FV16 frequencies [Hz] (lambda^2 = 3.492, 8.525, 21.43, 27.33,
# 31.11, 54.44 with f = lambda^2 / (2 pi a^2) sqrt(D / (rho t))), quoted with NAFEMS R0015.
BARTON_HZ = np.array([0.4205, 1.0265, 2.5803, 3.2907, 3.7458, 6.5549])
CODES = ("cabdyn", "pyfe3d", "calculix")
DEFAULT_CODES = ("cabdyn", "pyfe3d", "calculix")
PEERS = ("pyfe3d", "calculix")
# code -> (script, extra arguments)
SCRIPTS = {
    "cabdyn": ("fv16_cabdyn.py", []),
    "pyfe3d": ("fv16_pyfe3d.py", []),
    "calculix": ("fv16_calculix.py", []),
}
SIZES = (64, 128, 256)


def _time_v(stderr: str, label: str) -> str:
    match = re.search(rf"^\s*{re.escape(label)}: (.+)$", stderr, re.MULTILINE)
    if match is None:
        raise RuntimeError(f"'{label}' missing from /usr/bin/time -v output")
    return match.group(1).strip()


def _clock(text: str) -> float:
    """Seconds from GNU time's ``[h:]mm:ss.ss``."""
    seconds = 0.0
    for part in text.split(":"):
        seconds = 60.0 * seconds + float(part)
    return seconds


def run_one(code: str, n: int, modes: int, threads: int, timeout: float) -> dict:
    """One process: the peer script under ``/usr/bin/time -v``; its record plus time and RSS."""
    env = dict(os.environ)
    for var in (
        "OMP_NUM_THREADS",
        "MKL_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "CCX_NPROC_EQUATION_SOLVER",
        "CCX_NPROC_STIFFNESS",
        "CCX_NPROC_RESULTS",
    ):
        env[var] = str(threads)
    script, extra = SCRIPTS[code]
    cmd = ["/usr/bin/time", "-v", sys.executable, str(HERE / script)]
    cmd += ["--n", str(n), "--modes", str(modes), *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(
        cmd, capture_output=True, text=True, env=env, timeout=timeout, check=False
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{code} n={n} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}")
    record = json.loads(proc.stdout.strip().splitlines()[-1])
    record["code"] = code
    record["wall_s"] = _clock(_time_v(proc.stderr, "Elapsed (wall clock) time (h:mm:ss or m:ss)"))
    record["wall_s_runner"] = wall
    record["peak_rss_mb"] = int(_time_v(proc.stderr, "Maximum resident set size (kbytes)")) / 1024
    record["cpu_s"] = float(_time_v(proc.stderr, "User time (seconds)")) + float(
        _time_v(proc.stderr, "System time (seconds)")
    )
    freqs = np.array(record["frequencies_hz"][: NAFEMS_HZ.size])
    record["error_vs_nafems"] = (freqs / NAFEMS_HZ - 1.0).tolist()
    record["error_vs_barton"] = (freqs / BARTON_HZ - 1.0).tolist()
    return record


def environment(threads: int) -> dict:
    """What the numbers were measured on."""
    from importlib.metadata import PackageNotFoundError, version

    versions = {}
    for pkg in ("numpy", "scipy", "pypardiso", "mkl", "pyfe3d"):
        try:
            versions[pkg] = version(pkg)
        except PackageNotFoundError:
            versions[pkg] = None
    ccx = subprocess.run(["ccx", "-v"], capture_output=True, text=True, check=False)
    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in Path("/proc/cpuinfo").read_text().splitlines()
            if ln.startswith("model name")
        ),
        platform.processor(),
    )
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "threads_per_run": threads,
        "load_average_at_start": os.getloadavg(),
        "python": platform.python_version(),
        "calculix": ccx.stdout.strip().splitlines()[-1] if ccx.stdout.strip() else None,
        "packages": versions,
    }


def _phase(record: dict, *names: str) -> float | None:
    times = record["times_s"]
    picked = [times[k] for k in names if k in times]
    return sum(picked) if picked else None


def markdown(records: list[dict], env: dict) -> str:
    """The results table with one row per (mesh, code)."""

    def fmt(value: float | None, spec: str) -> str:
        return "-" if value is None else format(value, spec)

    lines = [
        "# FV16 benchmark results",
        "",
        f"Machine: {env['cpu']}, {env['cores']} cores, {env['threads_per_run']} threads per run, "
        f"load average at start {', '.join(f'{x:.1f}' for x in env['load_average_at_start'])}. "
        f"Python {env['python']}, {env['calculix']}, packages {env['packages']}.",
        "",
        "Times in seconds, memory in MB (peak resident set size of the process and its "
        "children, `/usr/bin/time -v`). `assembly` = element matrices + sparse assembly; "
        "`solve` = constraint elimination + factorisation + eigen-solution (CalculiX: the "
        "whole `ccx` run); `total` = process wall time including interpreter start and "
        "imports. Errors: largest |f / f_ref - 1| over modes 1-6, against the NAFEMS "
        "table and against Barton's semi-analytical values.",
        "",
        "| mesh | DOF | code | assembly | solve | total | peak RSS | max err NAFEMS "
        "| max err Barton | f1 ... f6 [Hz] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in records:
        f = ", ".join(f"{x:.4f}" for x in r["frequencies_hz"][:6])
        lines.append(
            f"| {r['n']}x{r['n']} | {r['ndof']} | {r['code']} "
            f"| {fmt(_phase(r, 'kernel', 'assembly'), '.2f')} | {fmt(_phase(r, 'solve'), '.2f')} "
            f"| {r['wall_s']:.2f} | {r['peak_rss_mb']:.0f} "
            f"| {max(map(abs, r['error_vs_nafems'])):.2%} "
            f"| {max(map(abs, r['error_vs_barton'])):.2%} | {f} |"
        )
    lines += ["", *target_lines(records)]
    return "\n".join(lines) + "\n"


def target_lines(records: list[dict]) -> list[str]:
    """Speed-up of cabdyn over the fastest peer at each mesh size."""
    out = []
    for n in sorted({r["n"] for r in records}):
        at = {r["code"]: r for r in records if r["n"] == n}
        peers = [r for c, r in at.items() if c in PEERS]
        if not peers:
            continue
        best = min(peers, key=lambda r: r["wall_s"])
        if "cabdyn" in at:
            ratio = at["cabdyn"]["wall_s"] / best["wall_s"]
            out.append(
                f"- {n}x{n}: cabdyn total {at['cabdyn']['wall_s']:.2f} s = {ratio:.3f} x the "
                f"fastest peer ({best['code']}, {best['wall_s']:.2f} s)."
            )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--codes", nargs="+", choices=CODES, default=list(DEFAULT_CODES))
    parser.add_argument("--modes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--timeout", type=float, default=3600.0)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    env = environment(args.threads)
    records = []
    for n in args.sizes:
        for code in args.codes:
            record = run_one(code, n, args.modes, args.threads, args.timeout)
            records.append(record)
            print(
                f"{code:9s} {n:4d}x{n:<4d} total {record['wall_s']:8.2f} s  "
                f"RSS {record['peak_rss_mb']:8.0f} MB  "
                f"max err {max(map(abs, record['error_vs_nafems'])):.3%}",
                flush=True,
            )
    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in (
        ("fv16.json", json.dumps({"environment": env, "runs": records}, indent=1)),
        ("fv16.md", markdown(records, env)),
    ):
        tmp = args.out / f".{name}.tmp"
        tmp.write_text(text)
        tmp.replace(args.out / name)


if __name__ == "__main__":
    main()
