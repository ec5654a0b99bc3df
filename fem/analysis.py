"""Modal analysis of an FE model: modes, effective masses and zero-mode checks.

The eigenproblem is solved on the unknowns left by rigid links and supports
(``K_r = T^T K T``, ``M_r = T^T M T``, :mod:`cabdyn.fem.constraints`); shapes are
returned on the full DOF numbering.  A free model must have exactly 6 zero
modes and a model on supports or mounts none; more, or parts of the mesh that
no element connects to the rest, are a modelling error reported with the
nodes and sets involved (:class:`Mechanism`), never returned silently.

References
----------
.. [1] Craig, R. R., Kurdila, A. J., *Fundamentals of Structural Dynamics*,
   2nd ed., Wiley, 2006, sec. 10.4 (participation factors, effective mass).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from cabdyn.core.errors import ModelError
from cabdyn.core.progress import Progress
from cabdyn.core.zero_modes import zero_mask, zero_threshold
from cabdyn.fem.lanczos import SolveLimits
from cabdyn.fem.massprops import mass_properties
from cabdyn.fem.modal import mechanism_report, solve_modes
from cabdyn.fem.model import FEModel
from cabdyn.fem.pencil import FreePencil
from cabdyn.fem.rigid import participation, rigid_body_vectors
from cabdyn.fem.static import Loads, StaticSolution
from cabdyn.fem.stiffened import stiffened_modes
from cabdyn.fem.sturm import SturmCheck
from cabdyn.fem.system import FESystem, build_system


@dataclass(frozen=True, eq=False)
class Mechanism:
    """Zero modes beyond those expected, or mesh parts left unconnected.

    Attributes
    ----------
    message : str
        One paragraph naming the nodes and sets involved.
    extra_modes : int
        Zero modes beyond the expected number (0 when found from connectivity only).
    nodes : (m,) int
        Nodes involved, most involved first (0-based mesh node indices).
    sets : tuple of str
        Mesh sets holding any of those nodes.
    """

    message: str
    extra_modes: int
    nodes: np.ndarray
    sets: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class FEModes:
    """Natural modes of an FE model.

    Attributes
    ----------
    frequencies_hz : (k,) float [Hz]
        Ascending, zero modes included (as ~0).
    eigenvalues : (k,) float [rad^2/s^2]
    shapes : (ndof_total, k) float
        Mass-normalised, on the full DOF numbering (rigid-link slaves filled in,
        zeros on supported DOFs).
    zero_modes : int
        Modes below the zero tolerance.
    expected_zero_modes : int
        6 for a free model, 0 for a model on supports or mounts.
    reference_m : (3,) float [m]
        Centroid: the reference point of the rigid-body directions.
    participation : (k, 6) float
        ``phi_i^T M r_j`` (mass-normalised modes) for ``[x, y, z, rx, ry, rz]``.
    effective_mass : (k, 6) float [kg, kg m^2]
    effective_mass_pct : (k, 6) float [%]
        Of the total mass (translations) or of the inertia about the axis
        through the centroid (rotations).
    rigid_totals : (6,) float [kg, kg m^2]
        ``diag(R^T M R)``: the 100 % of each direction.
    ndof : int
        Unknowns of the eigenproblem (after rigid links and supports).
    ndof_total : int
        Six per node.
    mechanism : Mechanism or None
        Set when the zero-mode count or the connectivity is wrong.
    sturm : SturmCheck or None
        The solver's inertia count confirming that no mode below the returned
        ones was missed (:mod:`cabdyn.fem.sturm`).
    zero_thresholds : (k,) float [rad^2/s^2]
        A mode is a zero mode when ``|eigenvalue|`` is at most its threshold
        (:mod:`cabdyn.core.zero_modes`).
    static : StaticSolution, tuple of them, or None
        ``K^-1 B`` of the ``static_rhs`` given to :func:`modal_analysis`, on the full DOF
        numbering (as ``shapes``), from the eigen-solve's factor
        (:mod:`cabdyn.fem.static`); a tuple for a tuple of load blocks.
    bounds : (k,) float or None
        For modes from a reduced basis (:func:`stiffened_fe_modes`): an eigenvalue lies
        within ``theta / (1 +- bound)`` of each (:mod:`cabdyn.fem.stiffened`);
        ``None`` for modes of an eigen-solve, converged to its own tolerance.
    method : str
        How the modes were computed: the eigen-solver's method
        (:attr:`cabdyn.fem.modal.ModalResult.method`) or ``"reduced basis"``.
    """

    frequencies_hz: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    zero_modes: int
    expected_zero_modes: int
    reference_m: np.ndarray
    participation: np.ndarray
    effective_mass: np.ndarray
    effective_mass_pct: np.ndarray
    rigid_totals: np.ndarray
    ndof: int
    ndof_total: int
    mechanism: Mechanism | None
    sturm: SturmCheck | None = None
    zero_thresholds: np.ndarray | None = None
    static: StaticSolution | tuple[StaticSolution | None, ...] | None = None
    bounds: np.ndarray | None = None
    method: str = ""

    def lowest(self, k: int) -> FEModes:
        """The lowest ``k`` of these modes (all when there are fewer), sharing the arrays.

        They are what a solve for ``k`` modes returns, to the rounding of the solve:
        the modes come ascending, zero modes first, and ``sturm`` (when set) confirmed
        that none below the last of the whole set was missed, so none below the ``k``-th
        either.
        """
        k = min(int(k), self.frequencies_hz.size)
        if k == self.frequencies_hz.size:
            return self
        thresholds = None if self.zero_thresholds is None else self.zero_thresholds[:k]
        return replace(self, frequencies_hz=self.frequencies_hz[:k],
                       eigenvalues=self.eigenvalues[:k], shapes=self.shapes[:, :k],
                       zero_modes=min(self.zero_modes, k), participation=self.participation[:k],
                       effective_mass=self.effective_mass[:k],
                       effective_mass_pct=self.effective_mass_pct[:k],
                       zero_thresholds=thresholds,
                       bounds=None if self.bounds is None else self.bounds[:k])


def modal_analysis(
    model: FEModel,
    count: int | None = None,
    *,
    system: FESystem | None = None,
    strict: bool = True,
    progress: Progress | None = None,
    known_below: tuple[float, int] | None = None,
    static_rhs: Loads | tuple[Loads, ...] | None = None,
    count_below: Callable[[float], int | None] | None = None,
    pencil: FreePencil | None = None,
) -> FEModes:
    """Lowest natural modes of ``model`` with participation and zero-mode checks.

    Parameters
    ----------
    model : FEModel
    count : int, optional
        Modes wanted (default ``[modes] count``).
    system : FESystem, optional
        Already assembled matrices of ``model``.
    strict : bool
        Raise on a mechanism instead of returning it in ``FEModes.mechanism``.
    progress : callable, optional
        ``progress(done, total, label)`` during a long eigen-solve.
    known_below : (tau, below), optional
        A Sturm count of the reduced pencil (``system.reduced()``,
        :func:`cabdyn.fem.modal.sturm_count`) for the solve to check against
        (:func:`cabdyn.fem.modal.solve_modes`).
    static_rhs : (n_r, r) float, or a tuple of them, optional
        Loads on the reduced unknowns (``T^T B``) whose static solution the solve makes
        with its own factor (``FEModes.static``; a tuple of solutions for a tuple of
        blocks, each solved as if alone).
    count_below : callable, optional
        Eigenvalues of the reduced pencil below a point without a factorisation, or
        ``None`` (:func:`cabdyn.fem.modal.solve_modes`).
    pencil : FreePencil, optional
        ``system.free_pencil()``, e.g. the one ``known_below`` was counted with: the
        reduced matrices and their free-DOF problem are not made again.  ``ValueError``
        for another system's.

    Raises
    ------
    ModelError
        With ``strict``, when the model has unexpected zero modes or unconnected
        parts (naming the nodes and sets).
    """
    system = system or build_system(model)
    if not system.M.diagonal().sum() > 0.0:
        raise ModelError(f"{_where(model)}: the model has no mass (every "
                         "density and point mass is zero); expected a positive mass for "
                         "natural modes")
    count = int(count or model.modes.count)
    expected = 0 if system.grounded else 6
    mechanism = connectivity_mechanism(model, system)
    if mechanism is not None and strict:
        raise ModelError(mechanism.message)
    red = system.reduction
    K_r, M_r, fixed = system.reduced(pencil)
    wanted = max(count, expected + 1)
    settings = model.modes
    res = solve_modes(K_r, M_r, wanted, fixed=fixed, zero_tol_hz=settings.zero_tolerance_hz,
                      limits=SolveLimits(settings.max_iterations, settings.time_limit_s),
                      progress=progress, known_below=known_below, static_rhs=static_rhs,
                      count_below=count_below, pencil=pencil)
    shapes = np.asarray(red.expand(res.shapes))
    if mechanism is None and res.zero_modes > expected:
        mechanism = _zero_mode_mechanism(model, system, shapes[:, : res.zero_modes], expected)
        if strict:
            raise ModelError(mechanism.message)
    centroid = mass_properties(system.M, system.coords).centroid_m
    R = rigid_body_vectors(system.coords, centroid)
    k = min(count, len(res.frequencies_hz))
    gamma, eff = participation(shapes[:, :k], system.M, R)  # mass-normalised: phi^T M r
    totals = np.einsum("ij,ij->j", R, np.asarray(system.M @ R))
    pct = 100.0 * eff / np.where(totals > 0, totals, 1.0)
    return FEModes(res.frequencies_hz[:k], res.eigenvalues[:k], shapes[:, :k],
                   min(res.zero_modes, k), expected, centroid, gamma, eff, pct, totals,
                   red.n_free, system.ndof, mechanism, res.sturm, res.zero_thresholds[:k],
                   tuple(_expanded(red, b) for b in res.static)
                   if isinstance(res.static, tuple) else _expanded(red, res.static),
                   method=res.method)


def stiffened_fe_modes(system: FESystem, modes: FEModes, flexibility: MountFlexibility,
                       scale: float, count: Callable[[float], int | None], wanted: int
                       ) -> tuple[FEModes | None, str]:
    """The lowest modes of the cab with its structure ``scale`` times stiffer, from the
    modes and mount flexibility of the cab as built (:mod:`cabdyn.fem.stiffened`): no
    factorisation, each eigenvalue bounded and the count checked.

    Parameters
    ----------
    system : FESystem
        The stiffened system (:func:`cabdyn.fem.system.stiffened_system`).
    modes : FEModes
        The cab as built on its mounts, Sturm-checked; the modes below its checkpoint are
        used (all of them: the check confirmed none is missing).
    flexibility : MountFlexibility
        Of the same solve, with its Krylov blocks
        (:data:`cabdyn.fem.stiffened.KRYLOV_DEPTH`).
    scale : float
    count : callable
        Eigenvalues of the stiffened pencil below a point
        (:class:`cabdyn.fem.sturm.StiffenedCount`).
    wanted : int

    Returns
    -------
    (FEModes or None, str)
        ``None`` and the reason when the basis cannot give them; then the stiffened
        pencil is solved as usual (:func:`modal_analysis`).
    """
    check = modes.sturm
    if check is None or not check.passed or modes.expected_zero_modes or modes.zero_modes:
        return None, "the cab's modes are not a Sturm-checked set on its mounts"
    use = modes.eigenvalues < check.checkpoint
    found, why = stiffened_modes(scale, system.K, system.M, modes.eigenvalues[use],
                                 modes.shapes[:, use], flexibility.dofs,
                                 flexibility.stiffness, flexibility.krylov, count, wanted)
    if found is None:
        return None, why
    lam, x = found.eigenvalues, found.shapes
    thresholds = zero_threshold(found.scales)
    if np.any(zero_mask(lam, thresholds)):
        return None, "a stiffened mode is at the rounding level (a zero mode)"
    R = rigid_body_vectors(system.coords, modes.reference_m)
    gamma, eff = participation(x, system.M, R)
    totals = modes.rigid_totals
    pct = 100.0 * eff / np.where(totals > 0, totals, 1.0)
    return FEModes(np.sqrt(lam) / (2 * np.pi), lam, x, 0, 0, modes.reference_m, gamma, eff,
                   pct, totals, modes.ndof, modes.ndof_total, None, found.sturm, thresholds,
                   None, found.bounds, "reduced basis"), why


def _expanded(red, static: StaticSolution | None) -> StaticSolution | None:
    """A static solution on the reduced unknowns on the full DOF numbering."""
    return None if static is None else replace(static, x=np.asarray(red.expand(static.x)))


def node_graph(model: FEModel) -> sp.csr_matrix:
    """Node adjacency through shells, beams, springs and rigid links, (n, n) sparse."""
    pairs = []
    for s in model.shells:
        for conn in (s.quads, s.trias):
            pairs += [conn[:, [0, j]] for j in range(1, conn.shape[1])]
    pairs += [b.lines for b in model.beams]
    pairs += [s.nodes[None] for s in model.springs]
    for link in model.rigid_links:
        pairs.append(np.column_stack([np.full(len(link.nodes), link.reference), link.nodes]))
    edges = np.concatenate(pairs) if pairs else np.empty((0, 2), dtype=int)
    n = model.n_nodes
    return sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()


def connectivity_mechanism(model: FEModel, system: FESystem) -> Mechanism | None:
    """Parts of the model that float: more than one part in a free model, or a
    part with no support or mount in a grounded one."""
    n_parts, label = connected_components(node_graph(model), directed=False)
    if n_parts == 1:
        return None
    grounded = np.zeros(n_parts, dtype=bool)
    for m in model.mounts:
        grounded[label[m.node]] = True
    for s in model.supports:
        grounded[label[s.nodes]] = True
    if system.grounded:
        floating = np.flatnonzero(~grounded)
    else:  # free model: every part but the largest floats relative to it
        floating = np.argsort(np.bincount(label))[::-1][1:]
    if len(floating) == 0:
        return None
    nodes = np.flatnonzero(np.isin(label, floating))
    sets = _sets_of(model, nodes)
    kind = "unconnected to the rest" if not system.grounded else "with no support or mount"
    message = (f"{_where(model)}: the model has {n_parts} separate parts; "
               f"{len(floating)} part(s) {kind} ({len(nodes)} nodes: "
               f"{_list(nodes)}; sets {', '.join(map(repr, sets)) or 'none'}) would give "
               f"{6 * len(floating)} extra zero-frequency modes")
    return Mechanism(message, 0, nodes, sets)


def _zero_mode_mechanism(model: FEModel, system: FESystem, zero_shapes: np.ndarray,
                         expected: int) -> Mechanism:
    if expected:
        R = rigid_body_vectors(system.coords, np.zeros(3))
        report = mechanism_report(zero_shapes, system.M, R)
        nodes = report.nodes
    else:
        share = np.abs(zero_shapes * np.asarray(system.M @ zero_shapes)).sum(axis=1)
        share = share.reshape(-1, 6).sum(axis=1)
        nodes = np.argsort(share)[::-1][:10]
    sets = _sets_of(model, nodes)
    found = zero_shapes.shape[1]
    state = "free" if expected else "supported or mounted"
    message = (f"{_where(model)}: the {state} model has {found} zero-frequency modes, "
               f"expected {expected}: a mechanism or a missing restraint; nodes most "
               f"involved: {_list(nodes)}; sets {', '.join(map(repr, sets)) or 'none'}")
    return Mechanism(message, found - expected, np.asarray(nodes), sets)


def _where(model: FEModel) -> str:
    """``model.toml (mesh cab.msh)`` for messages (the mesh alone for a model built in code)."""
    mesh = model.mesh.source
    return f"{model.source} (mesh {mesh})" if model.source is not None else mesh


def _sets_of(model: FEModel, nodes: np.ndarray) -> tuple[str, ...]:
    mesh = model.mesh
    return tuple(n for n in mesh.set_names if np.isin(mesh.set_nodes(n), nodes).any())


def _list(nodes: np.ndarray, limit: int = 10) -> str:
    shown = ", ".join(str(int(n)) for n in nodes[:limit])
    return shown + (f" and {len(nodes) - limit} more" if len(nodes) > limit else "")


@dataclass(frozen=True, eq=False)
class MountFlexibility:
    """The static flexibility of a model at the unknowns its mounts and springs act on.

    With ``E`` the unit vectors of those ``r`` reduced unknowns, ``K_m = E k E^T`` is the
    stiffness of the mounts and springs on the reduced unknowns and ``E^T K^-1 E`` the
    flexibility there; a stiffened cab's Sturm count follows from them and the modes
    (:class:`cabdyn.fem.sturm.StiffenedCount`).

    Attributes
    ----------
    dofs : (r,) int
        The unknowns on the full DOF numbering.
    stiffness : (r, r) float
        ``k``.
    flexibility : (r, r) float
        ``E^T K^-1 E``.
    static : StaticSolution
        The solution it is taken from (backward error, convergence): ``K^-1 E``, followed
        by the further blocks ``K^-1 M`` of the one before when the loads were
        :class:`cabdyn.fem.static.KrylovLoads` (``krylov``).
    """

    dofs: np.ndarray
    stiffness: np.ndarray
    flexibility: np.ndarray
    static: StaticSolution

    @property
    def krylov(self) -> np.ndarray:
        """``[K^-1 E | K^-1 M K^-1 E | ...]`` on the full numbering, ``(ndof, depth r)``."""
        return self.static.x


def mount_unit_loads(system: FESystem) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The reduced unknowns that the mounts and springs act on, unit loads on them and
    their stiffness there: ``(dofs, loads (n_r, r), k (r, r))``, ``dofs`` on the full
    numbering; ``None`` without mounts or when a reduced unknown there is not a plain DOF
    of the full numbering.  :func:`mount_flexibility` takes the static solution."""
    if system.K_mounts is None:
        return None
    red = system.reduction
    km = sp.csr_matrix(red.reduce(system.K_mounts))
    km.eliminate_zeros()
    on = np.flatnonzero((np.diff(km.indptr) > 0) & ~red.fixed)
    if on.size == 0:
        return None
    dofs = red.kept[on]
    rows = sp.csr_matrix(red.T)[dofs]  # T maps a kept unknown to its own DOF alone
    if rows.nnz != on.size or not np.array_equal(rows.indices, on) \
            or not np.all(rows.data == 1.0):
        return None
    loads = np.zeros((red.T.shape[1], on.size))
    loads[on, np.arange(on.size)] = 1.0
    return dofs, loads, km[on][:, on].toarray()


def mount_flexibility(dofs: np.ndarray, stiffness: np.ndarray,
                      static: StaticSolution | None) -> MountFlexibility | None:
    """:class:`MountFlexibility` from the static solution of :func:`mount_unit_loads`'
    loads on the full numbering (``None`` when it is missing or did not converge); its
    first ``len(dofs)`` columns are ``K^-1 E``, any further ones the Krylov blocks of
    :class:`cabdyn.fem.static.KrylovLoads`."""
    if static is None or not static.converged:
        return None
    return MountFlexibility(dofs, stiffness, np.asarray(static.x[dofs, :len(dofs)]), static)
