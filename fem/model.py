"""The data of a finite-element model, as read and validated by :mod:`cabdyn.fem.loader`.

Plain, immutable data in SI units; node and cell numbers index the
:class:`cabdyn.fem.mesh.Mesh` (0-based).  Physics lives in :mod:`cabdyn.fem.system`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cabdyn.core.mounts import AxisLabels, Mount, Point
from cabdyn.fem.mesh import Mesh

if TYPE_CHECKING:
    from cabdyn.fem.sections import Section, Shape


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material.

    Attributes
    ----------
    name : str
    youngs_modulus : float [Pa]
    poisson_ratio : float
    density : float [kg/m^3]
    shear_modulus : float [Pa]
        ``E / (2 (1 + nu))`` unless given.
    """

    name: str
    youngs_modulus: float
    poisson_ratio: float
    density: float
    shear_modulus: float


@dataclass(frozen=True, eq=False)
class ShellProperty:
    """Shell elements on the 2D cells of one set.

    Attributes
    ----------
    set : str
    material : Material
    thickness : float [m]
    lumped_mass : bool
        Row-sum lumped mass matrix instead of the consistent one.
    quads, trias : (n, 4) and (m, 3) int
        Connectivity of the quadrilateral and triangular cells of the set.
    quad_ids, tria_ids : (n,) and (m,) int
        Their global cell indices (used in messages).
    nonstructural_mass : float [kg/m^2]
        Non-structural mass per unit area (trim, insulation, glazing) on the
        mid-surface: translational mass only, no stiffness.
    """

    set: str
    material: Material
    thickness: float
    lumped_mass: bool
    quads: np.ndarray
    trias: np.ndarray
    quad_ids: np.ndarray
    tria_ids: np.ndarray
    nonstructural_mass: float = 0.0


@dataclass(frozen=True, eq=False)
class BeamProperty:
    """Beam elements on the line cells of one set.

    Attributes
    ----------
    set : str
    material : Material
    section : cabdyn.fem.sections.Section
    orientation : (3,) or (n, 3) float
        A vector in the section's local x-y plane (not parallel to any beam);
        one per element when read from a deck.
    lines : (n, 2) int
        Connectivity.
    line_ids : (n,) int
        Global cell indices.
    shape : cabdyn.fem.sections.Shape or None
        The standard shape the section was made from (a model file's ``section.shape``,
        an Abaqus ``*BEAM SECTION``); ``None`` for a section given by its properties.
    """

    set: str
    material: Material
    section: Section
    orientation: np.ndarray
    lines: np.ndarray
    line_ids: np.ndarray
    shape: Shape | None = None


@dataclass(frozen=True, eq=False)
class PointMass:
    """A rigid mass on one node (at ``position``) or shared by the nodes of a set.

    Attributes
    ----------
    name : str
    mass : float [kg]
    inertia : (3, 3) float [kg m^2]
        About ``position`` (single node) or shared equally by the set's nodes.
    nodes : (k,) int
        The carrying node (k = 1) or the set's nodes (mass shared equally).
    position : (3,) float or None [m]
        The mass's position, rigidly offset from its single node; ``None`` for a
        set, whose share sits on each node.
    """

    name: str
    mass: float
    inertia: np.ndarray
    nodes: np.ndarray
    position: np.ndarray | None


@dataclass(frozen=True, eq=False)
class MountAttachment:
    """A lumped-model mount acting at its position, rigidly offset from ``node``."""

    mount: Mount
    node: int


@dataclass(frozen=True, eq=False)
class PointAttachment:
    """How a response point follows the mesh.

    The point is carried rigidly from each node of ``nodes`` (a 6 x 6 rigid offset from
    the node to the point) and the motions so carried are averaged with equal weights:
    one node (``how = "nearest"``, the node nearest the point) or every node of a named
    set (``how = "set"``).  A rigid motion of the cab therefore moves the point exactly
    as the lumped model's point.

    Attributes
    ----------
    point : cabdyn.core.mounts.Point
    nodes : (k,) int
    how : {"nearest", "set"}
    set : str or None
        The node set (``how = "set"``).
    distance : float [m]
        Distance from the point to the nearest node used.
    """

    point: Point
    nodes: np.ndarray
    how: str
    set: str | None = None
    distance: float = 0.0


@dataclass(frozen=True, eq=False)
class Spring:
    """A zero-length spring-damper between two nodes, six components in local axes.

    Attributes
    ----------
    name : str
    nodes : (2,) int
    stiffness : (6,) float [N/m, N m/rad]
        ``[kx, ky, kz, krx, kry, krz]`` along and about the local axes.
    damping : (6,) float [N s/m, N m s/rad]
    axes : (3, 3) float
        Rows are the local axes in global coordinates.
    """

    name: str
    nodes: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    axes: np.ndarray


@dataclass(frozen=True, eq=False)
class RigidLink:
    """Nodes tied rigidly to a reference node (eliminated exactly).

    Attributes
    ----------
    name : str
        The set name (or the item that made the link).
    reference : int
        The master node.
    nodes : (k,) int
        The slave nodes (the reference excluded).
    """

    name: str
    reference: int
    nodes: np.ndarray


@dataclass(frozen=True, eq=False)
class Support:
    """Fixed DOFs of the nodes of a set.

    Attributes
    ----------
    set : str
    nodes : (k,) int
    dofs : tuple of int
        Components 0..5 of ``[ux, uy, uz, rx, ry, rz]``.
    """

    set: str
    nodes: np.ndarray
    dofs: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class MultiPointConstraint:
    """Dependent DOFs as linear combinations of other DOFs (eliminated exactly).

    ``u[dependent] = coefficients @ u[independent]`` on the global DOF numbering
    ``6 * node + k``: an RBE3 interpolation, an RBE2 on some components, an
    Abaqus ``*EQUATION``.  A dependent DOF may appear among the independent DOFs
    of another constraint (chains are resolved), not as dependent twice.

    Attributes
    ----------
    name : str
        The card or item that made it (used in messages).
    dependent : (k,) int
    independent : (m,) int
    coefficients : (k, m) float
    """

    name: str
    dependent: np.ndarray
    independent: np.ndarray
    coefficients: np.ndarray


@dataclass(frozen=True)
class ModeSettings:
    """The ``[modes]`` table: how many modes, the zero-mode threshold, the solver's limits.

    Attributes
    ----------
    count : int
    zero_tolerance_hz : float or None [Hz]
        Frequencies below this count as zero modes as well; ``None``: the
        scale-relative criterion of :mod:`cabdyn.core.zero_modes` alone.
    max_iterations : int
        Lanczos restarts allowed (:class:`cabdyn.fem.lanczos.SolveLimits`).
    time_limit_s : float or None [s]
        Wall-time limit of the eigen-solve.
    """

    count: int = 12
    zero_tolerance_hz: float | None = None
    max_iterations: int = 1000
    time_limit_s: float | None = 600.0


@dataclass(frozen=True, eq=False)
class FEModel:
    """A validated finite-element model.

    Attributes
    ----------
    mesh : Mesh
    materials : dict of str to Material
    shells, beams : tuples of ShellProperty / BeamProperty
    point_masses : tuple of PointMass
        Including the rigid bodies of ``[[surface_masses]]``.
    mounts : tuple of MountAttachment
    springs : tuple of Spring
        Node-to-node spring-dampers.
    rigid_links : tuple of RigidLink
    supports : tuple of Support
    points : tuple of cabdyn.core.mounts.Point
        Response points (carried through for later analyses).
    axes : AxisLabels
    modes : ModeSettings
    tolerance : float [m]
        Largest distance from a given position to its node.
    source : Path or None
    notes : tuple of str
        Assumptions the reader made that a user should hear of (no ``[axes]``
        table); the command line prints them on stderr.
    point_attachments : tuple of PointAttachment
        The node(s) each of ``points`` follows (same order).
    excitation : dict or None
        The ``[excitation]`` table as read (the same table as in a lumped model file);
        validated by the coupling that uses it (:mod:`cabdyn.flexresponse`), since its
        reader belongs to the lumped engine.
    constraints : tuple of MultiPointConstraint
        General linear constraints besides the rigid links.
    deck : object or None
        What an input deck said beyond the model (:class:`cabdyn.fem.io.deck.DeckInfo`):
        units, ids, reference grid; ``None`` for a TOML model.
    """

    mesh: Mesh
    materials: dict[str, Material]
    shells: tuple[ShellProperty, ...]
    beams: tuple[BeamProperty, ...]
    point_masses: tuple[PointMass, ...]
    mounts: tuple[MountAttachment, ...]
    rigid_links: tuple[RigidLink, ...]
    supports: tuple[Support, ...]
    points: tuple[Point, ...]
    axes: AxisLabels
    modes: ModeSettings
    tolerance: float
    source: Path | None = None
    springs: tuple[Spring, ...] = ()
    notes: tuple[str, ...] = ()
    point_attachments: tuple[PointAttachment, ...] = ()
    excitation: dict | None = None
    constraints: tuple[MultiPointConstraint, ...] = ()
    deck: Any = None

    @property
    def coords(self) -> np.ndarray:
        """Node coordinates, (n_nodes, 3) float [m]."""
        return self.mesh.points

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.mesh.points)
