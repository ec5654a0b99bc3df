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

With ``--fv16 N`` the model is the FV16 plate on an ``N x N`` grid instead (the mesh, the
element kernels and the assembly of ``benchmarks/fv16_cabdyn.py`` as "reading and
assembling", the clamped edge eliminated), for its 10 modes (13 with the solver's guard)
and a count at 14 Hz, above the 13th.

Usage: ``python benchmarks/solve_floor.py MODEL.toml [--modes 99] [--top-hz 80] [--json F]``
or ``python benchmarks/solve_floor.py --fv16 256 --modes 13 --top-hz 14``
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
    ap.add_argument("model", nargs="?")
    ap.add_argument("--fv16", type=int, metavar="N", help="the FV16 plate on an N x N grid")
    ap.add_argument("--modes", type=int, default=99)
    ap.add_argument("--top-hz", type=float, default=80.0,
                    help="the Sturm count's point (the run's: 1.25 x the band's top)")
    ap.add_argument("--used", default=None, metavar="RHS:BLOCK",
                    help="right-hand sides a run of the solver used and their block size "
                         "(default 392:8, the block method at 979 152 DOF, scaled to --modes; "
                         "44:1 with --fv16, ARPACK at 256 x 256)")
    ap.add_argument("--json")
    args = ap.parse_args()
    if (args.model is None) == (args.fv16 is None):
        ap.error("give a model file or --fv16 N")
    rows: dict[str, tuple[float, float]] = {"start-up and imports": (T_IMPORTS, T_IMPORTS)}

    if args.fv16 is None:
        system, w, c = _timed(lambda: build_system(load_model(args.model)))
        rows["reading and assembling"] = (w, c)
        (kf, mf, pencil), w, c = _timed(lambda: _free(*system.reduced()))
    else:
        args.model = f"FV16 {args.fv16} x {args.fv16}"
        (K, M, fixed), w, c = _timed(lambda: _fv16(args.fv16))
        rows["mesh, element kernels and assembly"] = (w, c)
        (kf, mf, pencil), w, c = _timed(lambda: _free(K, M, fixed))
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
    pieces = sum(v[0] for k, v in rows.items() if not k.startswith("solve"))
    least = pieces + args.modes * per_rhs[16][0]
    used = args.used or ("44:1" if args.fv16 else None)
    if used is None:
        rhs, size = 392 * args.modes / 99, 8
    else:
        rhs, size = (float(v) for v in used.split(":"))
    block = pieces + rhs * per_rhs[int(size)][0]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"model {args.model}: {n} unknowns, {below} eigenvalues below {args.top_hz:g} Hz, "
          f"load {os.getloadavg()[0]:.2f}, peak RSS {peak:.0f} MiB")
    print("| piece | wall [s] | CPU [s] |\n|---|---|---|")
    for k, (w, c) in rows.items():
        print(f"| {k} | {w:.3f} | {c:.3f} |")
    print(f"floor, one right-hand side per mode in blocks of 16: {least:.1f} s wall")
    print(f"floor, the right-hand sides a run used ({rhs:.0f}, blocks of {int(size)}): "
          f"{block:.1f} s wall")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"model": args.model, "unknowns": n, "below": below,
                       "pieces": rows, "floor_least_s": least, "floor_block_s": block,
                       "peak_rss_mib": peak, "load": os.getloadavg()[0]}, fh, indent=1)


def _free(K, M, fixed):
    _, kf, mf, pencil = _reduced(K, M, fixed)
    return kf, mf, pencil


def _fv16(n: int):
    """``K``, ``M`` and the clamped DOFs of the FV16 plate, as ``fv16_cabdyn.py`` makes them."""
    from fv16_common import NU, RHO, THICKNESS, E, clamped_nodes, plate_mesh

    from cabdyn.fem.assembly import Assembler
    from cabdyn.fem.dofs import NDOF_PER_NODE, element_dofs
    from cabdyn.fem.elements.shell import quad_mass, quad_stiffness

    coords, conn = plate_mesh(n)
    xyz, n_el = coords[conn], len(conn)
    ke = quad_stiffness(xyz, np.full(n_el, THICKNESS), np.full(n_el, E), np.full(n_el, NU))
    me = quad_mass(xyz, np.full(n_el, THICKNESS), np.full(n_el, RHO))
    assembler = Assembler(element_dofs(conn), NDOF_PER_NODE * len(coords))
    K, M = assembler.matrix(ke), assembler.matrix(me)
    fixed = (NDOF_PER_NODE * clamped_nodes(coords)[:, None] + np.arange(NDOF_PER_NODE)).ravel()
    return K, M, fixed


if __name__ == "__main__":
    main()
