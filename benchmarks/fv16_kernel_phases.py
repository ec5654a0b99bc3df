"""FV16 element kernels and sparse assembly only: CPU and wall time of each phase.

Phases, in one process: ``kernel: stiffness`` (:func:`quad_stiffness` of the n x n plate),
``kernel: mass`` (:func:`quad_mass`), ``assembly: structure`` (:class:`Assembler` on the
element DOF map), ``assembly: K`` and ``assembly: M`` (:meth:`Assembler.matrix`).  CPU is
``time.process_time`` (all threads of the process), wall ``time.perf_counter``; ``sys`` is
the system part of the CPU time (``getrusage``: mostly the kernel zeroing the fresh pages
of new arrays, which on a shared machine varies several-fold with its free memory) and
``faults`` the minor page faults of the phase.

``--save FILE.npz`` keeps K and M (CSR arrays); ``--compare FILE.npz`` checks this run's
K and M against a saved pair: same pattern, and prints the largest entry difference
relative to the largest entry of each matrix.

Usage: ``python benchmarks/fv16_kernel_phases.py --n 256 [--save K.npz | --compare K.npz]``
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from collections.abc import Callable

import numpy as np
from fv16_common import NU, RHO, THICKNESS, E, plate_mesh

from cabdyn.fem.assembly import Assembler
from cabdyn.fem.dofs import NDOF_PER_NODE, element_dofs
from cabdyn.fem.elements.shell import quad_mass, quad_stiffness


def timed(record: dict, name: str, fn: Callable, *args):
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args)
    c1, t1 = time.process_time(), time.perf_counter()
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    record[name] = (c1 - c0, t1 - t0, r1.ru_stime - r0.ru_stime, r1.ru_minflt - r0.ru_minflt)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=64, help="elements per side")
    parser.add_argument("--save", help="write K and M to this .npz")
    parser.add_argument("--compare", help="compare K and M with this .npz")
    args = parser.parse_args()
    coords, conn = plate_mesh(args.n)
    xyz, n_el = coords[conn], len(conn)
    t, e, nu, rho = (np.full(n_el, v) for v in (THICKNESS, E, NU, RHO))
    rec: dict[str, tuple[float, float, float, int]] = {}
    ke = timed(rec, "kernel: stiffness", quad_stiffness, xyz, t, e, nu)
    me = timed(rec, "kernel: mass", quad_mass, xyz, t, rho)
    asm = timed(rec, "assembly: structure", Assembler, element_dofs(conn),
                NDOF_PER_NODE * len(coords))
    k = timed(rec, "assembly: K", asm.matrix, ke)
    m = timed(rec, "assembly: M", asm.matrix, me)
    out: dict = {"n": args.n, "ndof": k.shape[0], "nnz": k.nnz}
    for i, part in enumerate(("cpu", "wall", "sys", "faults")):
        out[part] = {name: round(v[i], 3) for name, v in rec.items()}
        out[f"total_{part}"] = round(sum(v[i] for v in rec.values()), 3)
    if args.save:
        np.savez(args.save, **{f"{name}_{part}": getattr(mat, part)
                               for name, mat in (("k", k), ("m", m))
                               for part in ("data", "indices", "indptr")})
    if args.compare:
        ref = np.load(args.compare)
        for name, mat in (("k", k), ("m", m)):
            same = all(np.array_equal(getattr(mat, p), ref[f"{name}_{p}"])
                       for p in ("indices", "indptr"))
            data = ref[f"{name}_data"]
            diff = np.abs(mat.data - data).max() / np.abs(data).max() if same else None
            out[f"{name}_same_pattern"] = same
            out[f"{name}_max_rel_diff"] = None if diff is None else float(f"{diff:.3g}")
            out[f"{name}_nonzero"] = [int(np.count_nonzero(mat.data)), int(np.count_nonzero(data))]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
