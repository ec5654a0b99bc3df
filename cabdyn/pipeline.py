"""The whole cross-check run: FE model -> mass properties -> lumped model ->
modes of both -> correlation -> images, ParaView files and report.

:func:`analyse` computes (no files); :func:`write_outputs` (from
:mod:`cabdyn.runfiles`) writes every file of a run into a directory, all or
nothing (:func:`cabdyn.outputs.staged_directory`); :func:`run` does both.
Progress goes to an optional ``progress(done, total, label)`` callback.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.core.progress import Progress, no_progress
from cabdyn.core.zero_modes import ZERO_RTOL, mode_scales
from cabdyn.crosscheck import RIGID_THRESHOLD, Comparison, compare
from cabdyn.fe_to_lumped import (
    lumped_from_fe,
    scale_stiffness,
    structure_stiffness,
    structure_strain_share,
)
from cabdyn.fem.analysis import (
    FEModes,
    MountFlexibility,
    modal_analysis,
    mount_flexibility,
    mount_unit_loads,
    stiffened_fe_modes,
)
from cabdyn.fem.loader import load_fe_model
from cabdyn.fem.massprops import MassProperties, mass_properties
from cabdyn.fem.model import FEModel
from cabdyn.fem.pencil import FreePencil
from cabdyn.fem.rigid import rigid_body_vectors
from cabdyn.fem.static import KrylovLoads, Loads, StaticSolution
from cabdyn.fem.stiffened import KRYLOV_DEPTH
from cabdyn.fem.sturm import StiffenedCount, stiffened_count
from cabdyn.fem.system import FESystem, build_system, stiffened_system
from cabdyn.lumped.model import LumpedModel
from cabdyn.lumped.modes import Modes, dominant_labels, energy_distribution, undamped_modes
from cabdyn.render import ModeSet
from cabdyn.runfiles import (  # the output half, re-exported: pipeline is the entry point
    MAX_HEATMAP_COLUMNS,
    RunResult,
    heatmap_columns,
    staged_output,
    submit_images,
    write_files,
    write_outputs,
)
from cabdyn.runfiles import STEPS as _STEPS
from cabdyn.scene import markers_of

if TYPE_CHECKING:
    from cabdyn.flexresponse import FlexResponse
    from cabdyn.renderpool import RenderPool

__all__ = [
    "BAND", "DEFAULT_FE_MODES", "LIMIT_MODES", "LIMIT_ROUNDING", "LIMIT_SCALE", "MAX_FE_MODES",
    "MAX_HEATMAP_COLUMNS", "MAX_RESPONSE_MODES", "RESPONSE_FACTOR", "STRUCTURAL_RENDERED",
    "CrossCheck", "ResponseCount", "RunResult", "analyse",
    "builtin_fe_model_path", "fe_mode_labels", "fe_modes", "heatmap_columns", "limit_count",
    "load_model",
    "response_mode_count", "response_modes", "run",
    "stiff_limit", "stiff_limit_scale", "write_files", "write_outputs",
]

#: FE modes computed at first; doubled until six modes pass the rigid threshold.
DEFAULT_FE_MODES = 24
#: Upper limit of that search.
MAX_FE_MODES = 192
#: The search also stops once the FE modes reach this multiple of the highest
#: lumped frequency.
BAND = 2.0
#: Stiffness factor of the stiff-cab limit shown in a run's report, and the FE
#: modes computed for it.
LIMIT_SCALE = 1e5
LIMIT_MODES = 12
#: Least ratio of a stiffened cab's mount-mode eigenvalue to its rounding scale
#: ``|x|^T |K| |x| / x^T M x`` (:mod:`cabdyn.core.zero_modes`) that the stiff-cab limit of
#: a run keeps: ten times the zero-mode tolerance.  The stiffened shells dominate ``|K|``
#: and their entries grow as the mesh is refined, so on fine meshes the factor is lowered
#: (:func:`stiff_limit_scale`); the BR-400 cab as shipped is at 3.4e-13 with ``LIMIT_SCALE``.
LIMIT_ROUNDING = 10.0 * ZERO_RTOL
#: Structural modes rendered in a run besides the paired (mount) modes.
STRUCTURAL_RENDERED = 2


def builtin_fe_model_path() -> Path:
    """The BR-400 cab model file shipped in the ``meshes`` package."""
    return Path(str(resources.files("cabdyn.meshes") / "br400" / "cab.toml"))


def load_model(path: str | Path, units: str | None = None) -> FEModel:
    """Read an FE model file or deck (:func:`cabdyn.fem.loader.load_fe_model`).

    Raises
    ------
    ModelError
        As :func:`cabdyn.fem.loader.load_fe_model`, which also names a lumped
        model file given instead (a ``[body]`` table and no ``[mesh]``).
    """
    return load_fe_model(path, units)


@dataclass(frozen=True, eq=False)
class CrossCheck:
    """Everything computed by a cross-check run.

    Attributes
    ----------
    model : FEModel
        The analysed model (after any stiffness scaling).
    system : FESystem
    mass : MassProperties
    lumped : LumpedModel
        FE mass properties on the FE model's mounts.
    lumped_modes : Modes
    fe_modes : FEModes
    comparison : Comparison
    fe_labels : tuple of str
        Dominant rigid-body motion of each FE mode, or ``"structural"``.
    strain_share : (n,) float
        Share of each FE mode's strain energy in the cab structure (not the
        mounts), :func:`cabdyn.fe_to_lumped.structure_strain_share`.
    stiffness_scale : float
        Factor applied to the moduli (1 = as modelled).
    requested_scale : float or None
        For a stiff-cab limit whose factor :func:`stiff_limit_scale` lowered, the factor
        asked for; ``None`` otherwise.
    solved_modes : FEModes or None
        Every FE mode the eigen-solve returned when it was asked for more than the
        cross-check uses (``fe_modes`` are the lowest of them): those of the point
        response (``analyse(..., response=True)``); ``None``: ``fe_modes`` are all.
    response_modes : int or None
        The modes the point response superposes (:func:`response_mode_count`), when
        counted by :func:`analyse`.
    mount_flexibility : MountFlexibility or None
        The static flexibility at the mounts from the eigen-solve's factor
        (``analyse(..., flexibility=True)``): with the modes it gives the stiff-cab
        limit's Sturm count without a factorisation (:func:`stiff_limit`).
    """

    model: FEModel
    system: FESystem
    mass: MassProperties
    lumped: LumpedModel
    lumped_modes: Modes
    fe_modes: FEModes
    comparison: Comparison
    fe_labels: tuple[str, ...]
    strain_share: np.ndarray
    stiffness_scale: float = 1.0
    requested_scale: float | None = None
    solved_modes: FEModes | None = None
    response_modes: int | None = None
    mount_flexibility: MountFlexibility | None = None

    def mode_set(self, indices: np.ndarray | None = None) -> ModeSet:
        """FE modes (all, or ``indices``) on the mesh, for drawing and export."""
        idx = np.arange(len(self.fe_modes.frequencies_hz)) if indices is None else indices
        idx = np.asarray(idx, dtype=int)
        n = self.model.n_nodes
        shapes = self.fe_modes.shapes[:, idx].T.reshape(len(idx), n, 6)
        # Eigenvector signs are arbitrary: make each mode's largest translation positive
        # so that images do not depend on the solver's start vector.
        flat = shapes[:, :, :3].reshape(len(idx), -1)
        big = flat[np.arange(len(idx)), np.argmax(np.abs(flat), axis=1)]
        shapes = shapes * np.where(big < 0, -1.0, 1.0)[:, None, None]
        cells = tuple((b.type, b.conn) for b in self.model.mesh.blocks)
        rf = self.comparison.rigid_fraction
        return ModeSet(points=self.model.coords, cells=cells,
                       displacements=shapes[:, :, :3], rotations=shapes[:, :, 3:],
                       frequencies_hz=self.fe_modes.frequencies_hz[idx],
                       labels=tuple(f"{self.fe_labels[i]} (rigid {100 * rf[i]:.0f} %)"
                                    for i in idx), numbers=idx + 1,
                       axes=self.model.axes, markers=markers_of(self.model))

    def lumped_mode_set(self) -> ModeSet:
        """The lumped modes drawn as rigid motions of the FE mesh about the centroid."""
        return lumped_mode_set(self.model, self.mass, self.lumped_modes)

    def rendered_modes(self, structural: int = STRUCTURAL_RENDERED) -> np.ndarray:
        """FE modes shown in a run: the paired ones and the first ``structural`` structural
        ones (structural modes are never paired), ascending.

        Returns
        -------
        (k,) int
            0-based FE mode indices.
        """
        c = self.comparison
        return np.unique(np.concatenate([c.paired_fe, c.structural[:structural]])).astype(int)

    def as_dict(self) -> dict:
        """Plain data for JSON: mass properties, both mode sets and the correlation."""
        out = self.comparison.as_dict()
        out.update({
            "model": str(self.model.source or self.model.mesh.source),
            "stiffness_scale": self.stiffness_scale,
            "mass_properties": self.mass.to_dict(),
            "lumped_dominant": list(self.lumped_modes.dominant),
            "lumped_shapes": self.lumped_modes.shapes.T,
            "fe_dominant": list(self.fe_labels),
            "fe_effective_mass_pct": self.fe_modes.effective_mass_pct,
            "structure_strain_share": self.strain_share,
            "fe_method": self.fe_modes.method,
            "fe_sturm": None if self.fe_modes.sturm is None else self.fe_modes.sturm.as_dict(),
        })
        return out


def lumped_mode_set(model: FEModel, mass: MassProperties, lumped_modes: Modes) -> ModeSet:
    """The lumped modes drawn as rigid motions of the FE mesh about the centroid.

    Parameters
    ----------
    model : FEModel
    mass : MassProperties
        The FE model's mass properties (its centroid is the centre of the motions).
    lumped_modes : Modes
        The lumped model's undamped modes.

    Returns
    -------
    ModeSet
    """
    R = rigid_body_vectors(model.coords, mass.centroid_m)
    n = model.n_nodes
    q = lumped_modes.shapes
    shapes = (R @ q).T.reshape(q.shape[1], n, 6)
    cells = tuple((b.type, b.conn) for b in model.mesh.blocks)
    return ModeSet(points=model.coords, cells=cells,
                   displacements=shapes[:, :, :3], rotations=shapes[:, :, 3:],
                   frequencies_hz=lumped_modes.frequencies_hz,
                   labels=tuple(lumped_modes.dominant),
                   numbers=np.arange(1, q.shape[1] + 1), axes=model.axes,
                   kind="Lumped mode", markers=markers_of(model))


def analyse(
    source: str | Path | FEModel,
    *,
    stiffness_scale: float = 1.0,
    count: int | None = None,
    threshold: float = RIGID_THRESHOLD,
    progress: Progress = no_progress,
    system: FESystem | None = None,
    response: bool = False,
    lumped_ready: Callable[[ModeSet], object] | None = None,
    flexibility: bool = False,
    count_below: Callable[[float], int | None] | None = None,
) -> CrossCheck:
    """Mass properties, lumped modes, FE modes and their correlation.

    Parameters
    ----------
    source : path or FEModel
        The FE model file (TOML) or an already loaded model.
    stiffness_scale : float
        Factor on every Young's and shear modulus (:func:`scale_stiffness`).
    count : int, optional
        FE modes to compute; by default :data:`DEFAULT_FE_MODES`, doubled (up to
        :data:`MAX_FE_MODES`, or until the highest reaches :data:`BAND` times the
        highest lumped frequency) until all six lumped modes are paired.
    threshold : float
        Rigid fraction above which an FE mode may be paired with a lumped mode.
    progress : callable
    system : FESystem, optional
        The assembled matrices of the model with ``stiffness_scale`` applied (as
        :func:`cabdyn.fem.system.stiffened_system` gives them); assembled when omitted.
    response : bool
        For a model with a point response (:func:`has_response`): solve the modes it
        superposes (:func:`response_mode_count`) in the same eigen-solve as the
        cross-check's, kept in ``solved_modes`` for :func:`point_response`; the
        cross-check uses the lowest of them, as it would have solved them.
    lumped_ready : callable, optional
        Called with :func:`lumped_mode_set` as soon as the lumped modes are known,
        before the FE eigen-solve (a run hands their pictures to its render worker).
    flexibility : bool
        Also solve the static flexibility at the mounts with the eigen-solve's factor
        (``mount_flexibility``, for :func:`stiff_limit`).
    count_below : callable, optional
        Eigenvalues of the reduced pencil below a point without a factorisation, for the
        eigen-solve's Sturm check (:func:`cabdyn.fem.modal.solve_modes`).

    Returns
    -------
    CrossCheck
    """
    model = source if isinstance(source, FEModel) else load_model(source)
    progress(0, _STEPS, "reading and assembling the FE model")
    if stiffness_scale != 1.0:
        model = scale_stiffness(model, stiffness_scale)
    if system is None:
        system = build_system(model)
    mass = mass_properties(system.M, system.coords, system.mass_parts)
    progress(1, _STEPS, "lumped model and its modes")
    lumped = lumped_from_fe(model, system, mass)
    lmodes = undamped_modes(lumped)
    if lumped_ready is not None:
        lumped_ready(lumped_mode_set(model, mass, lmodes))
    R = rigid_body_vectors(system.coords, mass.centroid_m)
    wanted = int(count or max(DEFAULT_FE_MODES, model.modes.count))
    at_least, known, loads, pencil = None, None, None, None
    if response and has_response(model):
        from cabdyn.flexresponse import fe_excitation, static_loads

        progress(2, _STEPS, "counting the response's FE modes (Sturm count)")
        pencil = system.free_pencil()  # made once for the count and the solve
        counted = response_modes(model, system, pencil)
        at_least, known = counted.modes, (counted.tau, counted.below)
        loads = static_loads(model, system, fe_excitation(model))
    mounts = mount_unit_loads(system) if flexibility and system.grounded else None
    on_mounts = None if mounts is None or loads is None else _on_mounts(loads, mounts[1])
    if mounts is None:
        rhs = loads
    else:  # the mounts' unit loads with the Krylov blocks the stiff-cab limit takes its
        # modes from; the response's loads as a block of their own unless they act on
        # mount unknowns only, when K^-1 E gives their solution (one block solved less)
        flex_loads = KrylovLoads(mounts[1], KRYLOV_DEPTH)
        rhs = (flex_loads,) if loads is None or on_mounts is not None else (loads, flex_loads)
    solved, solved_for, flex = None, 0, None
    while True:
        need = max(wanted, at_least or 0)
        if need > solved_for:  # one solve for the cross-check and the response
            progress(2, _STEPS, f"FE modes ({need})")
            solved = fe_modes(model, system, need, known_below=known, static_rhs=rhs,
                              count_below=count_below, pencil=pencil)
            solved_for = need
            if mounts is not None:
                flex = mount_flexibility(mounts[0], mounts[2], solved.static[-1])
                if on_mounts is not None:
                    response_static = _combined(solved.static[-1], on_mounts)
                else:
                    response_static = None if loads is None else solved.static[0]
                solved = replace(solved, static=response_static)
        fe = solved.lowest(wanted)
        comparison = compare(lmodes.frequencies_hz, lmodes.shapes, fe.frequencies_hz,
                             fe.shapes, system.M, R, threshold)
        if count or not _more_modes_needed(comparison, wanted, system.ndof):
            break
        wanted *= 2
    pencil = None  # not kept past the solves
    progress(3, _STEPS, "cross-check")
    labels = fe_mode_labels(comparison, lumped)
    share = structure_strain_share(structure_stiffness(model, system), fe.shapes,
                                   fe.eigenvalues)
    return CrossCheck(model, system, mass, lumped, lmodes, fe, comparison, labels, share,
                      stiffness_scale, solved_modes=None if solved is fe else solved,
                      response_modes=at_least, mount_flexibility=flex)


def _on_mounts(loads: np.ndarray, units: np.ndarray) -> np.ndarray | None:
    """``E^T B`` when the loads ``B`` act on the unknowns of the unit loads ``E`` alone
    (``B = E E^T B`` exactly: ``E`` selects unknowns), else ``None``."""
    loads = np.asarray(loads, dtype=float)
    rows = np.asarray(units).any(axis=1)
    if np.any(loads[~rows]):
        return None
    return np.asarray(units).T @ loads


def _combined(static: StaticSolution | None, c: np.ndarray) -> StaticSolution | None:
    """``K^-1 B = (K^-1 E) c`` from the first block of the mounts' static solution: the
    response's loads ``B = E c`` on mount unknowns (:func:`_on_mounts`).  Its backward error
    follows from that of ``K^-1 E``; the response checks it again on its own
    system (:mod:`cabdyn.fem.response`)."""
    if static is None:
        return None
    x = static.x[:, :c.shape[0]] @ c
    return replace(static, x=x)


def _more_modes_needed(comparison: Comparison, computed: int, ndof: int) -> bool:
    """Some lumped mode is unpaired and more FE modes could still supply a partner."""
    if len(comparison.pairs) >= len(comparison.lumped_frequencies_hz):
        return False
    # Past BAND times the highest lumped frequency more modes cannot add partners.
    beyond = comparison.fe_frequencies_hz[-1] > BAND * comparison.lumped_frequencies_hz.max()
    return not (beyond or computed >= MAX_FE_MODES or computed >= ndof // 2)


def fe_modes(model: FEModel, system: FESystem, count: int, *,
             known_below: tuple[float, int] | None = None,
             static_rhs: Loads | tuple[Loads, ...] | None = None,
             count_below: Callable[[float], int | None] | None = None,
             pencil: FreePencil | None = None) -> FEModes:
    """FE modes of the cab on its mounts; a floating part or a true zero mode is an error.

    The solver's zero-mode criterion is relative to each mode's rounding level
    (:mod:`cabdyn.core.zero_modes`), so it holds for a stiffened cab; modes are
    accepted unless a mesh part floats or more zero modes are found than expected.

    Parameters
    ----------
    model : FEModel
    system : FESystem
        The assembled matrices of ``model``.
    count : int
        Number of modes (lowest first).
    known_below, static_rhs, count_below, pencil
        For the eigen-solve (:func:`cabdyn.fem.analysis.modal_analysis`): a Sturm count
        of the same pencil made already, loads to solve statically with its factor, a
        count without a factorisation, ``system.free_pencil()`` made already.

    Returns
    -------
    FEModes

    Raises
    ------
    ModelError
        A mechanism: a floating mesh part or a mode below the zero tolerance.
    """
    fe = modal_analysis(model, count, system=system, strict=False, known_below=known_below,
                        static_rhs=static_rhs, count_below=count_below, pencil=pencil)
    if fe.mechanism is not None and (
        fe.mechanism.extra_modes == 0
        or fe.zero_modes > fe.expected_zero_modes
    ):
        raise ModelError(fe.mechanism.message)
    return fe


def fe_mode_labels(comparison: Comparison, lumped: LumpedModel) -> tuple[str, ...]:
    """Dominant rigid motion of each FE mode (as for lumped modes), else ``"structural"``.

    Parameters
    ----------
    comparison : Comparison
        Its projection's ``q`` (6, n) and ``M_r`` give each mode's kinetic-energy
        distribution over the six rigid DOF.
    lumped : LumpedModel
        For the axis labels (lateral, vertical, longitudinal).

    Returns
    -------
    tuple of str
        One label per FE mode; ``"structural"`` at or below the rigid threshold.
    """
    proj = comparison.projection
    energy = energy_distribution(proj.q, proj.M_r)
    rigid = dominant_labels(np.nan_to_num(energy), lumped.axes)
    return tuple(r if f > comparison.threshold else "structural"
                 for r, f in zip(rigid, proj.rigid_fraction))


def stiff_limit_scale(result: CrossCheck, scale: float = LIMIT_SCALE,
                rounding: float = LIMIT_ROUNDING) -> float:
    """The stiffness factor of a stiff-cab limit: ``scale``, or the largest power of ten
    below it at which the mount modes stay clear of the rounding level.

    With the moduli times ``S`` the rounding scale of a mode ``x`` is about
    ``S a + b``, ``a = |x|^T |K_s| |x| / x^T M x`` from the shells and beams and ``b``
    the same from the mounts and springs (:func:`cabdyn.core.zero_modes.mode_scales`),
    while its eigenvalue tends to the rigid cab's, which is above the flexible cab's
    ``lambda``.  For each paired (mount) FE mode of ``result`` (the six lowest when
    none is paired) ``lambda / (S a + b) >= rounding`` gives a bound on ``S``; below
    ``rounding`` the zero-mode test of :mod:`cabdyn.core.zero_modes` would soon take a
    mount mode of the stiffened cab for a rigid-body mode, and its frequency would carry
    rounding errors of ``eps / rounding`` and more.

    Parameters
    ----------
    result : CrossCheck
        The cross-check of the model as built.
    scale : float
        The factor asked for (:data:`LIMIT_SCALE`).
    rounding : float
        Least ratio of eigenvalue to rounding scale kept (:data:`LIMIT_ROUNDING`).

    Returns
    -------
    float
        ``scale`` when it is safe, else a power of ten (at least 1).
    """
    fe, system = result.fe_modes, result.system
    idx = [p.fe for p in result.comparison.pairs] or list(range(min(6, fe.eigenvalues.size)))
    if not idx or scale <= 1.0:
        return float(scale)
    x = fe.shapes[:, idx]
    lam = fe.eigenvalues[idx]
    k_s = system.K_structure
    a = mode_scales(k_s, system.M, x)
    b = mode_scales(system.K - k_s if system.K_mounts is None else system.K_mounts, system.M, x)
    with np.errstate(divide="ignore"):
        bound = float(np.min(np.where(a > 0, (lam / rounding - b) / a, np.inf)))
    if bound >= scale:
        return float(scale)
    return float(10.0 ** max(np.floor(np.log10(max(bound, 1.0))), 0.0))


def limit_count(result: CrossCheck, scale: float) -> StiffenedCount | None:
    """The Sturm count of the stiff-cab limit (moduli times ``scale``) from ``result``'s
    eigen-solve, without a factorisation (:class:`cabdyn.fem.sturm.StiffenedCount`).

    It needs ``result``'s static flexibility at the mounts (``analyse(...,
    flexibility=True)``) and its modes complete below its Sturm checkpoint, on a cab on
    its mounts as modelled (no zero modes); ``None`` otherwise.  At a point where it
    cannot decide it answers ``None`` and the limit's solve factorises as before.
    """
    flex = result.mount_flexibility
    solved = result.solved_modes or result.fe_modes
    check = solved.sturm
    if (flex is None or result.stiffness_scale != 1.0 or not scale > 1.0 or check is None
            or not check.passed or solved.expected_zero_modes or solved.zero_modes
            or int(np.sum(solved.eigenvalues < check.checkpoint)) != check.below_checkpoint):
        return None
    return stiffened_count(scale, check.checkpoint, solved.eigenvalues,
                           solved.shapes[flex.dofs], flex.flexibility, flex.stiffness)


def stiff_limit(result: CrossCheck, scale: float = LIMIT_SCALE) -> CrossCheck:
    """The same cross-check with the cab ``scale`` times stiffer (the rigid-cab limit).

    Only the lowest modes are needed: the mount modes come first once the cab's
    own modes have moved up by ``sqrt(scale)``.  The matrices are those of
    ``result`` with the structure's stiffness scaled
    (:func:`cabdyn.fem.system.stiffened_system`), not assembled again, and the mass
    properties, the lumped model and its modes are ``result``'s.  When ``result`` has its
    mount flexibility (``analyse(..., flexibility=True)``) the mount modes come from its
    modes and the flexibility's Krylov blocks, each with a bound and the count checked
    (:func:`cabdyn.fem.analysis.stiffened_fe_modes`: no factorisation, no eigen-solve,
    ``fe_modes.bounds`` set); when they cannot, or do not pair every lumped mode, the
    stiffened pencil is solved for :data:`LIMIT_MODES` modes, its Sturm check counted
    from ``result`` (:func:`limit_count`) when it can be, else by a factorisation.

    Parameters
    ----------
    result : CrossCheck
        The cross-check of the model as built.
    scale : float
        Factor on every Young's and shear modulus.

    Returns
    -------
    CrossCheck
    """
    system = result.system
    if system.K_mounts is None or scale == 1.0 or result.stiffness_scale != 1.0:
        return analyse(result.model, stiffness_scale=scale, count=LIMIT_MODES,
                       threshold=result.comparison.threshold)
    # What a stiffness scale leaves unchanged is taken from ``result`` (``analyse`` of the
    # scaled model would compute it again from the same mass matrix and mounts): the mass
    # properties, the lumped model and its modes, the rigid-body vectors.
    model = scale_stiffness(result.model, scale)
    system = stiffened_system(system, scale)
    count = limit_count(result, scale)
    lmodes = result.lumped_modes
    R = rigid_body_vectors(system.coords, result.mass.centroid_m)

    def compared(fe: FEModes) -> Comparison:
        return compare(lmodes.frequencies_hz, lmodes.shapes, fe.frequencies_hz, fe.shapes,
                       system.M, R, result.comparison.threshold)

    fe = None
    if count is not None:  # from the reduced basis, kept when it pairs every lumped mode
        fe, _ = stiffened_fe_modes(system, result.solved_modes or result.fe_modes,
                                   result.mount_flexibility, scale, count, LIMIT_MODES)
        comparison = None if fe is None else compared(fe)
        if comparison is not None and len(comparison.pairs) < lmodes.frequencies_hz.size:
            fe = None
    if fe is None:
        fe = fe_modes(model, system, LIMIT_MODES, count_below=count)
        comparison = compared(fe)
    share = structure_strain_share(system.K_structure, fe.shapes, fe.eigenvalues)
    return CrossCheck(model, system, result.mass, result.lumped, lmodes, fe, comparison,
                      fe_mode_labels(comparison, result.lumped), share, scale)


def has_response(model: FEModel) -> bool:
    """Whether ``model`` asks for the base-excited response: an ``[excitation]`` and
    ``[[points]]``."""
    return model.excitation is not None and bool(model.points)


#: Most FE modes the run's response superposes.
MAX_RESPONSE_MODES = 240
#: The run's response superposes every FE mode below this multiple of the excitation
#: band's top (at least ``cabdyn response``'s 30, at most :data:`MAX_RESPONSE_MODES`):
#: the modes above the top still add to the response inside the band beyond their
#: static part (the residual correction); the response checks that those between the
#: top and this frequency change ``a_v`` by less than
#: :data:`cabdyn.flexresponse.CONVERGENCE_RTOL` and reports what they change in the RMS
#: (:class:`cabdyn.flexresponse.ModeConvergence`).
#: On the BR-400 cab as shipped the 47 modes to 83.5 Hz give ``a_v`` within 2.6e-5 of
#: 240 modes.
RESPONSE_FACTOR = 1.25


def point_response(result: CrossCheck) -> FlexResponse:
    """FE (modal superposition with the residual correction) against lumped response at
    the points of ``result``'s model, on the system already assembled.

    It superposes :func:`response_mode_count` modes (counted by :func:`analyse` with
    ``response=True``, else here). When the run's eigen-solve returned that many
    (``solved_modes``, or ``fe_modes``) they are superposed
    (:func:`cabdyn.flexresponse.response_from_modes`, no second eigen-solve, the residual
    correction from the eigen-solve's factor when :func:`analyse` gave it the loads), with
    the convergence check of the modes up to the band's top against all of them;
    otherwise :func:`cabdyn.flexresponse.fe_response` solves them once. The response's
    notes say when the modes stop below the top or have not converged.
    """
    from cabdyn.flexresponse import fe_excitation, fe_response, response_from_modes

    model = result.model
    exc = fe_excitation(model)
    n = result.response_modes
    counted = n is not None  # analyse then solved at least n modes: all there are
    if not counted:
        n = response_mode_count(model, result.system)
    solved = result.solved_modes or result.fe_modes
    if counted or solved.frequencies_hz.size >= n:
        return response_from_modes(model, result.system, solved.lowest(n), result.lumped, exc,
                                   check_hz=float(exc.frequencies[-1]))
    return fe_response(model, modes=n, system=result.system, excitation=exc)


@dataclass(frozen=True)
class ResponseCount:
    """The FE modes of the run's response and the Sturm count they come from.

    Attributes
    ----------
    modes : int
        Modes to superpose.
    tau : float [rad^2/s^2]
        Where counted: ``(2 pi RESPONSE_FACTOR f_top)^2`` (or 1e-6 beside it).
    below : int
        Eigenvalues below ``tau`` (the inertia of ``K - tau M``).
    """

    modes: int
    tau: float
    below: int


def response_modes(model: FEModel, system: FESystem,
                   pencil: FreePencil | None = None) -> ResponseCount:
    """Every FE mode below :data:`RESPONSE_FACTOR` times the top of the excitation's band,
    at least ``cabdyn response``'s 30 and at most :data:`MAX_RESPONSE_MODES`, from a Sturm
    count there (:func:`cabdyn.fem.modal.sturm_count` on the unknowns of the modal
    analysis, which then checks its solve against the same count; ``pencil``:
    ``system.free_pencil()``, for the count and that solve)."""
    from cabdyn.fem.modal import sturm_count
    from cabdyn.flexresponse import DEFAULT_MODES, fe_excitation

    top = float(fe_excitation(model).frequencies[-1])
    K, M, fixed = system.reduced(pencil)
    tau, below = sturm_count(K, M, RESPONSE_FACTOR * top, fixed, pencil=pencil)
    return ResponseCount(int(min(max(below, DEFAULT_MODES), MAX_RESPONSE_MODES)), tau, below)


def response_mode_count(model: FEModel, system: FESystem) -> int:
    """The number of FE modes :func:`point_response` superposes (:func:`response_modes`)."""
    return response_modes(model, system).modes


def run(
    source: str | Path | None,
    out: str | Path,
    *,
    stiffness_scale: float = 1.0,
    limit_scale: float | None = LIMIT_SCALE,
    gif: bool = False,
    thesis: bool | None = None,
    progress: Progress = no_progress,
    units: str | None = None,
    opaque: bool = False,
    workers: int | None = None,
    quiet_vtk: bool = False,
    command: str = "",
    pool: RenderPool | None = None,
    pdf: bool = False,
) -> tuple[CrossCheck, RunResult]:
    """The whole pipeline on ``source`` (the built-in BR-400 cab when ``None``).

    The output directory is checked before the analysis starts, and nothing is
    written to it unless every step succeeds.  The mode pictures are drawn by
    worker process(es) (:mod:`cabdyn.renderpool`) started first, so that they
    load the renderer while the modes are computed and draw while the stiff-cab
    limit, the charts and the ParaView files are made.

    Parameters
    ----------
    source : path or None
        FE model file; ``None`` for the built-in BR-400 cab.
    out : path
        Output directory (written all or nothing).
    stiffness_scale : float
        Factor on the cab's moduli for the main analysis.
    limit_scale : float or None
        Also run the stiff-cab limit with this factor and show it in the report
        (skipped when ``None`` or when the main analysis is already scaled); on a
        mesh fine enough for the mount modes to reach the rounding level at this
        factor, with the power of ten :func:`stiff_limit_scale` gives instead, which
        the report and ``results.json`` state.
    gif : bool
    thesis : bool or None
        Thesis values in the report; default: only for the BR-400 model itself
        (:func:`cabdyn.thesis.is_thesis_model`).
    progress : callable
    units : str, optional
        Unit system of a deck (``docs/decks.md``).
    opaque : bool
        Mode pictures without the translucent walls of the undeformed cab.
    workers : int or None
        Render processes (default :data:`cabdyn.renderpool.DEFAULT_WORKERS`; 0
        renders in this process).
    quiet_vtk : bool
        Silence VTK's console warnings in the render processes.
    command : str
        The command line, for the report's inputs.
    pool : RenderPool, optional
        Render processes started by the caller (``workers``, ``quiet_vtk`` and
        ``opaque`` then only apply to the pictures, not to the pool).
    pdf : bool
        Also write the report as ``report.pdf`` (A4 pages, :mod:`cabdyn.reportpdf`).

    Returns
    -------
    (CrossCheck, RunResult)

    Raises
    ------
    ModelError
        A bad model file, or an output path that is a file or cannot be created.
    """
    from contextlib import nullcontext

    from cabdyn.inputs import run_inputs
    from cabdyn.renderpool import DEFAULT_WORKERS, Pending, RenderPool
    from cabdyn.runfiles import preload_charts, submit_lumped_overview
    from cabdyn.thesis import is_thesis_model

    path = builtin_fe_model_path() if source is None else Path(source)
    if pool is None:
        n = DEFAULT_WORKERS if workers is None else workers
        owned = RenderPool(n, quiet_vtk=quiet_vtk, opaque=opaque)
    with staged_output(out) as stage, owned if pool is None else nullcontext(pool) as pool:
        overview = Pending()  # drawn by the render worker while the FE modes are solved

        def lumped_ready(modes: ModeSet) -> None:
            overview.items.extend(
                submit_lumped_overview(modes, stage, pool=pool, opaque=opaque).items)
            preload_charts()

        images = None
        try:
            result = analyse(load_model(path, units), stiffness_scale=stiffness_scale,
                             progress=progress, response=True, lumped_ready=lumped_ready,
                             flexibility=bool(limit_scale) and stiffness_scale == 1.0)
            images = submit_images(result, stage, pool=pool, gif=gif, opaque=opaque,
                                   overview=overview)
            limit = None
            if limit_scale and stiffness_scale == 1.0:
                scale = stiff_limit_scale(result, limit_scale)
                progress(3, _STEPS, f"stiff-cab limit (E x {scale:g})")
                limit = stiff_limit(result, scale)
                if scale != limit_scale:
                    limit = replace(limit, requested_scale=float(limit_scale))
            response = None
            if has_response(result.model):
                progress(3, _STEPS, "response at the points (FE and lumped)")
                response = point_response(result)
            show = is_thesis_model(path) if thesis is None else thesis
            files = write_files(result, stage, thesis=show, limit=limit, progress=progress,
                                opaque=opaque, images=images,
                                inputs=run_inputs(result.model, command), pdf=pdf,
                                response=response)
        except BaseException:
            # no worker may write into the staging folder once it goes
            (overview if images is None else images[0]).cancel()
            raise
    notes = () if response is None else tuple(response.notes)
    return result, RunResult(Path(out), files, notes)
