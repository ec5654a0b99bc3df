"""From a validated :class:`~cabdyn.fem.model.FEModel` to sparse system matrices.

Each contributor (a shell or beam property, a point or surface mass, the
mounts) is assembled with its own :class:`cabdyn.fem.assembly.Assembler`; the mass
matrix is kept per contributor too, so mass properties can be broken down by
set, and so is the stiffness of the structure (each shell or beam set), so that
the strain energy in the cab can be told from the strain energy in its mounts.
Rigid links and supports become a :class:`cabdyn.fem.constraints.Reduction`.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from cabdyn.core.errors import ModelError
from cabdyn.fem.assembly import Assembler
from cabdyn.fem.constraints import Reduction, build_reduction
from cabdyn.fem.dofs import NDOF_PER_NODE, element_dofs
from cabdyn.fem.elements.point_mass import point_mass_matrices
from cabdyn.fem.elements.spring import grounded_spring_matrices, spring_matrices
from cabdyn.fem.model import BeamProperty, FEModel, PointMass, ShellProperty
from cabdyn.fem.pencil import FreePencil, free_pencil


@dataclass(frozen=True, eq=False)
class FESystem:
    """Assembled matrices of an FE model.

    Attributes
    ----------
    coords : (n_nodes, 3) float [m]
    K, M, C : (ndof, ndof) csr_matrix
        Stiffness [N/m...], mass [kg...] and viscous damping, full DOF numbering
        ``6 * node + k``, before constraints.
    H : (ndof, ndof) csr_matrix
        Hysteretic damping of the mounts: ``sum eta_i K_i`` (complex stiffness
        ``K + j H``).
    mass_parts : dict of str to csr_matrix
        The mass matrix of each contributor (shell or beam set, point mass,
        surface mass); they sum to ``M``.
    reduction : Reduction
        Rigid links (``u = T u_r``) and supports (``reduction.fixed``).
    grounded : bool
        True when supports or mounts tie the model to ground.
    stiffness_parts : dict of str to csr_matrix
        The stiffness matrix of each structural set (shells and beams, by set
        name).  ``K`` minus their sum is the stiffness of the mounts and the
        node-to-node springs.
    structure_sum : csr_matrix or None
        The sum of ``stiffness_parts`` as assembled (:attr:`K_structure`), kept by
        :func:`build_system` so that it is not summed again; ``None``: summed on use.
    K_mounts : csr_matrix or None
        The stiffness of the mounts and node-to-node springs (``K`` is
        ``K_structure + K_mounts``); ``None`` when not kept.
    """

    coords: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    C: sp.csr_matrix
    H: sp.csr_matrix
    mass_parts: dict[str, sp.csr_matrix]
    reduction: Reduction
    grounded: bool
    stiffness_parts: dict[str, sp.csr_matrix] = field(default_factory=dict)
    structure_sum: sp.csr_matrix | None = None
    K_mounts: sp.csr_matrix | None = None

    @property
    def K_structure(self) -> sp.csr_matrix:
        """``(ndof, ndof)`` stiffness of the shells and beams alone (no mounts, no springs)."""
        if self.structure_sum is not None:
            return self.structure_sum
        total = sp.csr_matrix(self.K.shape)
        for part in self.stiffness_parts.values():
            total = total + part
        return sp.csr_matrix(total)

    @property
    def ndof(self) -> int:
        """Total DOFs, six per node."""
        return self.K.shape[0]

    @property
    def fixed(self) -> np.ndarray:
        """DOFs fixed by supports, (ndof,) bool on the full numbering."""
        mask = np.zeros(self.ndof, dtype=bool)
        mask[self.reduction.kept[self.reduction.fixed]] = True
        return mask

    def reduced(self, pencil: FreePencil | None = None
                ) -> tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray]:
        """``T^T K T``, ``T^T M T`` and the fixed mask of the reduced unknowns.

        With ``pencil`` (:meth:`free_pencil` of this system) the matrices it was made of,
        not reduced again; ``ValueError`` for a pencil of another system (a stiffened
        copy's, say).
        """
        if pencil is not None:
            if pencil.source is not self:
                raise ValueError("pencil: made of another system's matrices (expected "
                                 "this system's free_pencil())")
            return pencil.K, pencil.M, pencil.fixed
        r = self.reduction
        return r.reduce(self.K), r.reduce(self.M), r.fixed

    def free_pencil(self) -> FreePencil:
        """The eigen-solve's free-DOF problem of :meth:`reduced` (made anew at each call).

        Given to a Sturm count and the eigen-solve after it
        (:func:`cabdyn.fem.modal.sturm_count`, :func:`cabdyn.fem.analysis.modal_analysis`),
        the reduced matrices, their free-DOF submatrices and their pencil are made once
        for both; it lives as long as the caller keeps it.
        """
        return free_pencil(*self.reduced(), source=self)


#: Assemblers kept for re-use (parametric studies rebuild the same mesh).  One model
#: needs one per shell block (quads, triangles), beam set, point mass, and one for the
#: mounts and one for the springs: the BR-400 cab 22; at 16 an LRU cache cycled through
#: by such a model never hits.
_CACHE_SIZE = 128
_assemblers: OrderedDict[tuple, Assembler] = OrderedDict()


def assembler_for(conn: np.ndarray, ndof: int) -> Assembler:
    """An :class:`Assembler` for connectivity ``conn``, built once and then re-used.

    The index arrays of the sparse structure depend on the connectivity only, so a
    study that rebuilds a model with new thicknesses, moduli or masses finds them
    here (keyed by a digest of ``conn``; the last :data:`_CACHE_SIZE` are kept).
    """
    conn = np.ascontiguousarray(conn, dtype=np.int64)
    key = (ndof, conn.shape, hashlib.blake2b(conn.tobytes(), digest_size=16).digest())
    if key in _assemblers:
        _assemblers.move_to_end(key)
        return _assemblers[key]
    asm = Assembler(element_dofs(conn), ndof)
    _assemblers[key] = asm
    if len(_assemblers) > _CACHE_SIZE:
        _assemblers.popitem(last=False)
    return asm


def build_system(model: FEModel) -> FESystem:
    """Assemble ``K``, ``M``, ``C``, ``H`` and the constraint reduction of ``model``.

    Parameters
    ----------
    model : FEModel
        A validated model (:func:`cabdyn.fem.loader.load_fe_model`).

    Returns
    -------
    FESystem
        Matrices ``(6 n_nodes, 6 n_nodes)`` on the full DOF numbering
        ``6 * node + k``, the mass of each contributor, the rigid-link
        transformation and the supported DOFs.
    """
    coords = model.coords
    ndof = NDOF_PER_NODE * len(coords)
    zero = sp.csr_matrix((ndof, ndof))
    K, M, C, H = zero, zero, zero, zero
    parts: dict[str, sp.csr_matrix] = {}
    stiff_parts: dict[str, sp.csr_matrix] = {}
    for prop in model.shells:
        for conn, ids, k_e, m_e in _shell_matrices(prop, coords):
            _check_finite(model, prop.set, ids, k_e, m_e)
            asm = assembler_for(conn, ndof)
            _add_part(stiff_parts, prop.set, asm.matrix(k_e))
            _add_part(parts, prop.set, asm.matrix(m_e))
    for prop in model.beams:
        asm = assembler_for(prop.lines, ndof)
        k_e, m_e = _beam_matrices(prop, coords)
        _check_finite(model, prop.set, prop.line_ids, k_e, m_e)
        _add_part(stiff_parts, prop.set, asm.matrix(k_e))
        _add_part(parts, prop.set, asm.matrix(m_e))
    for part in stiff_parts.values():
        K = K + part
    structure = sp.csr_matrix(K)  # what K_structure sums, in the same order
    supports = zero
    for pm in model.point_masses:
        _add_part(parts, pm.name, _point_mass_matrix(pm, coords, ndof))
    if model.mounts:
        Km, Cm, Hm = _mount_matrices(model, ndof)
        K, C, H = K + Km, C + Cm, H + Hm
        supports = supports + Km
    if model.springs:
        Ks, Cs = _spring_matrices(model, ndof)
        K, C = K + Ks, C + Cs
        supports = supports + Ks
    for part in parts.values():
        M = M + part
    reduction = build_reduction(coords, model.rigid_links, model.supports, model.constraints)
    grounded = bool(model.mounts) or bool(model.supports)
    return FESystem(coords, sp.csr_matrix(K), sp.csr_matrix(M), sp.csr_matrix(C),
                    sp.csr_matrix(H), parts, reduction, grounded, stiff_parts, structure,
                    sp.csr_matrix(supports))


def stiffened_system(system: FESystem, factor: float) -> FESystem:
    """The system of the model with every Young's and shear modulus ``factor`` times
    larger (:func:`cabdyn.fe_to_lumped.scale_stiffness`), from the assembled one.

    Shell and beam stiffness is linear in the moduli (the mass and the mounts do not
    depend on them), so ``K = factor K_structure + K_mounts`` and the other matrices
    are shared: the same as assembling the scaled model, to rounding (one product per
    stored entry instead of one per element entry), without assembling it again.

    Parameters
    ----------
    system : FESystem
        From :func:`build_system` (it keeps ``K_mounts``).
    factor : float
        Positive finite scale of the moduli.

    Returns
    -------
    FESystem

    Raises
    ------
    ValueError
        ``factor`` is not positive and finite, or ``system`` does not keep ``K_mounts``.
    """
    if not (0.0 < factor < float("inf")):
        raise ValueError(f"stiffness factor: expected a positive finite number, found {factor}")
    if system.K_mounts is None:
        raise ValueError("the system does not keep K_mounts (build it with build_system)")
    structure = sp.csr_matrix(factor * system.K_structure)
    parts = {name: sp.csr_matrix(factor * part) for name, part in system.stiffness_parts.items()}
    return replace(system, K=sp.csr_matrix(structure + system.K_mounts), stiffness_parts=parts,
                   structure_sum=structure)


def _check_finite(model: FEModel, name: str, ids: np.ndarray, *mats: np.ndarray) -> None:
    """Element matrices ``(n, d, d)`` must be finite: absurd magnitudes overflow."""
    for mat in mats:
        bad = ~np.isfinite(mat.reshape(len(mat), -1)).all(axis=1)
        if bad.any():
            first = int(np.flatnonzero(bad)[0])
            raise ModelError(
                f"{model.source or model.mesh.source}: set {name!r}: the matrices of cell "
                f"{ids[first]} are not finite ({int(bad.sum())} cell(s) alike); expected "
                "thickness, section and material values of a real structure in SI units "
                "(m, Pa, kg/m^3)")


def _add_part(parts: dict[str, sp.csr_matrix], name: str, matrix: sp.csr_matrix) -> None:
    parts[name] = parts[name] + matrix if name in parts else matrix


def _shell_matrices(
    prop: ShellProperty, coords: np.ndarray
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """``(conn, cell ids, K_e, M_e)`` of the quadrilaterals, then the triangles, of ``prop``."""
    from cabdyn.fem.elements import shell

    mat = prop.material
    for conn, ids, stiff, mass in ((prop.quads, prop.quad_ids, shell.quad_stiffness,
                                    shell.quad_mass),
                                   (prop.trias, prop.tria_ids, shell.tri_stiffness,
                                    shell.tri_mass)):
        if len(conn) == 0:
            continue
        n = len(conn)
        xyz = coords[conn]
        t, E = np.full(n, prop.thickness), np.full(n, mat.youngs_modulus)
        nu, rho = np.full(n, mat.poisson_ratio), np.full(n, mat.density)
        with np.errstate(over="ignore", invalid="ignore"):  # reported by _check_finite
            k_e = stiff(xyz, t, E, nu, shear_modulus=np.full(n, mat.shear_modulus))
            m_e = mass(xyz, t, rho, lumped=prop.lumped_mass,
                       nonstructural=prop.nonstructural_mass)
        yield conn, ids, k_e, m_e


def _beam_matrices(prop: BeamProperty, coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from cabdyn.fem.elements import beam

    n = len(prop.lines)
    xyz = coords[prop.lines]
    orient = np.broadcast_to(prop.orientation, (n, 3))
    mat = prop.material
    E, G = np.full(n, mat.youngs_modulus), np.full(n, mat.shear_modulus)
    with np.errstate(over="ignore", invalid="ignore"):  # reported by _check_finite
        k_e = beam.beam_stiffness(xyz, orient, prop.section, E, G)
        m_e = beam.beam_mass(xyz, orient, prop.section, np.full(n, mat.density), E, G)
    return k_e, m_e


def _point_mass_matrix(pm: PointMass, coords: np.ndarray, ndof: int) -> sp.csr_matrix:
    k = len(pm.nodes)
    if pm.position is not None:
        m_e = point_mass_matrices([pm.mass], pm.inertia[None], (pm.position - coords[pm.nodes])[:1])
    else:
        shares = np.broadcast_to(pm.inertia / k, (k, 3, 3))
        m_e = point_mass_matrices(np.full(k, pm.mass / k), shares)
    return assembler_for(pm.nodes[:, None], ndof).matrix(m_e)


def _mount_matrices(
    model: FEModel, ndof: int
) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """Stiffness, viscous and hysteretic damping of the grounded mounts."""
    mounts = [a.mount for a in model.mounts]
    nodes = np.array([a.node for a in model.mounts])
    k6 = np.array([np.concatenate([m.stiffness, m.rotational_stiffness]) for m in mounts])
    c6 = np.array([np.concatenate([m.damping, m.rotational_damping]) for m in mounts])
    axes = np.array([m.axes for m in mounts])
    offsets = np.array([m.position for m in mounts]) - model.coords[nodes]
    eta = np.array([m.loss_factor for m in mounts])
    K_e, C_e = grounded_spring_matrices(k6, axes, c6, offsets)
    asm = assembler_for(nodes[:, None], ndof)
    return asm.matrix(K_e), asm.matrix(C_e), asm.matrix(eta[:, None, None] * K_e)


def _spring_matrices(model: FEModel, ndof: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Stiffness and damping of the node-to-node springs."""
    springs = model.springs
    K_e, C_e = spring_matrices(np.array([s.stiffness for s in springs]),
                               np.array([s.axes for s in springs]),
                               np.array([s.damping for s in springs]))
    asm = assembler_for(np.array([s.nodes for s in springs]), ndof)
    return asm.matrix(K_e), asm.matrix(C_e)
