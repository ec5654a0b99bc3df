"""FV16 with pyfe3d (Quad4 element, consistent mass), one mesh size per process.

Assembly: the element loop over :class:`pyfe3d.Quad4` filling COO triplets, then CSR.
Solve: partition of the clamped DOF and pyfe3d's own ``natural_frequency`` (diagonal
preconditioning, shift-invert ARPACK on scipy's SuperLU), without its optional
post-verification of the eigenpairs so that only the eigen-solution is timed.

Usage: ``python benchmarks/fv16_pyfe3d.py --n 64``
"""

from __future__ import annotations

import numpy as np
from fv16_common import (
    NU,
    RHO,
    THICKNESS,
    E,
    Timer,
    clamped_nodes,
    emit,
    parse_args,
    plate_mesh,
)
from scipy.sparse import coo_matrix


def assemble(coords: np.ndarray, conn: np.ndarray) -> tuple:
    from pyfe3d import DOF, INT, Quad4, Quad4Data, Quad4Probe
    from pyfe3d.shellprop_utils import isotropic_plate

    data, probe = Quad4Data(), Quad4Probe()
    prop = isotropic_plate(thickness=THICKNESS, E=E, nu=NU, rho=RHO)
    n_el, ndof = len(conn), DOF * len(coords)
    kr = np.zeros(data.KC0_SPARSE_SIZE * n_el, dtype=INT)
    kc = np.zeros_like(kr)
    kv = np.zeros(kr.size)
    mr = np.zeros(data.M_SPARSE_SIZE * n_el, dtype=INT)
    mc = np.zeros_like(mr)
    mv = np.zeros(mr.size)
    x = np.ascontiguousarray(coords.ravel())
    for e, (n1, n2, n3, n4) in enumerate(conn):
        quad = Quad4(probe)
        quad.n1, quad.n2, quad.n3, quad.n4 = n1, n2, n3, n4
        quad.c1, quad.c2, quad.c3, quad.c4 = DOF * n1, DOF * n2, DOF * n3, DOF * n4
        quad.init_k_KC0 = e * data.KC0_SPARSE_SIZE
        quad.init_k_M = e * data.M_SPARSE_SIZE
        quad.update_rotation_matrix(x)
        quad.update_probe_xe(x)
        quad.update_KC0(kr, kc, kv, prop)
        quad.update_M(mr, mc, mv, prop)
    k = coo_matrix((kv, (kr, kc)), shape=(ndof, ndof)).tocsr()
    m = coo_matrix((mv, (mr, mc)), shape=(ndof, ndof)).tocsr()
    return k, m


def main() -> None:
    from pyfe3d import DOF
    from pyfe3d.solver.eigen import natural_frequency

    args = parse_args(__doc__.splitlines()[0])
    timer = Timer()
    coords, conn = plate_mesh(args.n)
    with timer.phase("assembly"):
        k, m = assemble(coords, conn)
    with timer.phase("solve"):
        free = np.ones(k.shape[0], dtype=bool)
        fixed = clamped_nodes(coords)
        free[(DOF * fixed[:, None] + np.arange(DOF)).ravel()] = False
        kuu = k[free][:, free]
        muu = m[free][:, free]
        omega, _ = natural_frequency(kuu, muu, num_eigvalues=args.modes, check=False)
    emit("pyfe3d", args.n, k.shape[0], np.sort(omega.real) / (2 * np.pi), timer)


if __name__ == "__main__":
    main()
