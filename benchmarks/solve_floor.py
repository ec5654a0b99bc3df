"""The least a Sturm-checked shift-invert eigen-solve costs on a model, measured piece by piece.

In one process on an FE model file: start-up and imports, reading and assembling, the
free-DOF problem, then the pieces any verified solve of the lowest ``--modes`` modes with a
sparse direct factor needs, each timed once (wall and CPU):

- the inertia count at the top of the wanted band (one ``L D L^T`` of ``K - tau M``, the
  Sturm check; the run makes it first, for the response);
- the Cholesky factorisation of ``K - sigma M`` (the shift-invert operator);
- solves with that factor: one right-hand side, blocks of 8 and 16 (per right-hand side).

The floor printed is their sum with the fewest right-hand sides a Krylov method could use,
one per mode in blocks of 16 (unattainable: ARPACK needs about 2.6 per mode, the block
method about 4 at this size), and with what the block method needed (392 for 99 modes at
979 152 DOF, ``benchmarks/results/block_lanczos_2026-12-17.md``), nothing else counted
(no orthogonalisation, no restart, no response, no pictures).

Usage: ``python benchmarks/solve_floor.py MODEL.toml [--modes 99] [--top-hz 80] [--json F]``
"""

from __future__ import annotations

import time

T_START = time.perf_counter()

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402

import numpy as np  # noqa: E402

from cabdyn.fem.linalg import factorize, inertia, solver_threads  # noqa: E402
from cabdyn.fem.modal import _reduced  # noqa: E402
from cabdyn.fem.shift_invert import default_shift  # noqa: E402
from cabdyn.fem.system import build_system  # noqa: E402
from cabdyn.pipeline import load_model  # noqa: E402

T_IMPORTS = time.perf_counter() - T_START


def _timed(fn):
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t, time.process_time() - c


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--modes", type=int, default=99)
    ap.add_argument("--top-hz", type=float, default=80.0,
                    help="the Sturm count's point (the run's: 1.25 x the band's top)")
    ap.add_argument("--json")
    args = ap.parse_args()
    rows: dict[str, tuple[float, float]] = {"start-up and imports": (T_IMPORTS, T_IMPORTS)}

    system, w, c = _timed(lambda: build_system(load_model(args.model)))
    rows["reading and assembling"] = (w, c)
    (kf, mf, pencil), w, c = _timed(lambda: _free(system))
    rows["free-DOF problem and pencil"] = (w, c)
    n = kf.shape[0]
    tau = (2 * np.pi * args.top_hz) ** 2
    with solver_threads():
        below, w, c = _timed(lambda: inertia(pencil.at(tau)).negative)
        rows[f"inertia count at {args.top_hz:g} Hz (L D L^T)"] = (w, c)
        sigma = default_shift(kf, mf)
        factor, w, c = _timed(lambda: factorize(pencil.at(sigma)))
        rows["Cholesky of K - sigma M"] = (w, c)
        rng = np.random.default_rng(0)
        per_rhs = {}
        for b in (1, 8, 16):
            rhs = rng.standard_normal((n, b))
            factor(rhs)  # warm: the first solve allocates PARDISO's work arrays
            _, w, c = _timed(lambda rhs=rhs: factor(rhs))
            per_rhs[b] = (w / b, c / b)
            rows[f"solve, block of {b} (per right-hand side)"] = per_rhs[b]
        factor.release()
    fixed = sum(v[0] for k, v in rows.items() if not k.startswith("solve"))
    least = fixed + args.modes * per_rhs[16][0]
    block = fixed + 392 * per_rhs[8][0] * args.modes / 99
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"model {args.model}: {n} unknowns, {below} eigenvalues below {args.top_hz:g} Hz, "
          f"load {os.getloadavg()[0]:.2f}, peak RSS {peak:.0f} MiB")
    print("| piece | wall [s] | CPU [s] |\n|---|---|---|")
    for k, (w, c) in rows.items():
        print(f"| {k} | {w:.3f} | {c:.3f} |")
    print(f"floor, one right-hand side per mode in blocks of 16: {least:.1f} s wall")
    print(f"floor, the block method's right-hand sides (392 for 99 modes, blocks of 8): "
          f"{block:.1f} s wall")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"model": args.model, "unknowns": n, "below": below,
                       "pieces": rows, "floor_least_s": least, "floor_block_s": block,
                       "peak_rss_mib": peak, "load": os.getloadavg()[0]}, fh, indent=1)


def _free(system):
    K, M, fixed = system.reduced()
    _, kf, mf, pencil = _reduced(K, M, fixed)
    return kf, mf, pencil


if __name__ == "__main__":
    main()
