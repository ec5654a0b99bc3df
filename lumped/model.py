"""The data of a lumped cab model: a rigid body on N spring-damper mounts.

Everything here is plain, immutable data in SI units.  The physics (stiffness,
damping and mass matrices) lives in :mod:`lumped.assembly`; reading and
validating model files in :mod:`lumped.loader`.

The rigid-body state is the 6-vector ``q = [x, y, z, rx, ry, rz]`` (:data:`DOFS`):
small translations of the body's centroid and small rotations about the global
axes through it.  The physical meaning of the axes (which one is vertical) is a
label only, held by :class:`AxisLabels`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # lumped.excitation imports this module
    from lumped.excitation import Excitation

#: Storage order of the rigid-body degrees of freedom.
DOFS: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")

_AXES = ("x", "y", "z")


def _frozen_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """A read-only float copy of ``value`` with exactly ``shape``."""
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, found {arr.shape}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class RigidBody:
    """Mass properties of the rigid cab.

    Parameters
    ----------
    mass : float [kg]
    centroid : (3,) float [m]
        Centre of mass in the global frame; the reference point of the 6 DOF.
    inertia : (3, 3) float [kg m^2]
        Inertia tensor about the centroid in global axes.  Off-diagonal entries
        are the tensor components ``-int x y dm`` (not the products of inertia).
    """

    mass: float
    centroid: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "centroid", _frozen_array(self.centroid, (3,), "centroid"))
        object.__setattr__(self, "inertia", _frozen_array(self.inertia, (3, 3), "inertia"))


@dataclass(frozen=True, eq=False)
class Mount:
    """One spring-damper mount between the body and the base (chassis).

    Parameters
    ----------
    name : str
    position : (3,) float [m]
        Attachment point on the body, global frame.
    stiffness : (3,) float [N/m]
        Along the mount's local axes.
    damping : (3,) float [N s/m]
        Viscous, along the local axes.
    axes : (3, 3) float
        Rows are the local x, y, z axes written in global coordinates
        (orthonormal, right-handed).  Default: the global axes.
    rotational_stiffness : (3,) float [N m/rad]
        About the local axes.
    rotational_damping : (3,) float [N m s/rad]
    loss_factor : float
        Hysteretic loss factor ``eta``: complex stiffness ``k (1 + j eta)``.
    group : str
        Free label used to select mounts in parametric studies ("front").
    """

    name: str
    position: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axes: np.ndarray = field(default_factory=lambda: np.eye(3))
    rotational_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotational_damping: np.ndarray = field(default_factory=lambda: np.zeros(3))
    loss_factor: float = 0.0
    group: str = ""

    def __post_init__(self) -> None:
        for name in ("position", "stiffness", "damping", "rotational_stiffness",
                     "rotational_damping"):
            object.__setattr__(self, name, _frozen_array(getattr(self, name), (3,), name))
        object.__setattr__(self, "axes", _frozen_array(self.axes, (3, 3), "axes"))
        object.__setattr__(self, "loss_factor", float(self.loss_factor))

    def replace(self, **changes: object) -> Mount:
        """A copy with some fields changed (``mount.replace(stiffness=...)``)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, eq=False)
class Point:
    """A named response point fixed to the body (a seat, a floor location).

    Parameters
    ----------
    name : str
    position : (3,) float [m]
    """

    name: str
    position: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen_array(self.position, (3,), "position"))


@dataclass(frozen=True)
class AxisLabels:
    """Which global axis is lateral, vertical and longitudinal (labels only).

    Rotation about the lateral axis is pitch, about the vertical axis yaw and
    about the longitudinal axis roll.
    """

    lateral: str = "x"
    vertical: str = "y"
    longitudinal: str = "z"

    def __post_init__(self) -> None:
        found = (self.lateral, self.vertical, self.longitudinal)
        if sorted(found) != list(_AXES):
            raise ValueError(f"axes labels must be a permutation of x, y, z, found {found}")

    def _meaning(self) -> dict[str, tuple[str, str, str]]:
        """Axis -> (translation name, motion name, rotation name)."""
        return {
            self.lateral: ("lateral", "lateral", "pitch"),
            self.vertical: ("vertical", "bounce", "yaw"),
            self.longitudinal: ("longitudinal", "longitudinal", "roll"),
        }

    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names of the 6 DOF in :data:`DOFS` order ("lateral", ..., "roll")."""
        meaning = self._meaning()
        return tuple(meaning[a][0] for a in _AXES) + tuple(meaning[a][2] for a in _AXES)

    @property
    def motion_names(self) -> tuple[str, ...]:
        """As :attr:`dof_names` but vertical translation called "bounce"."""
        meaning = self._meaning()
        return tuple(meaning[a][1] for a in _AXES) + tuple(meaning[a][2] for a in _AXES)

    @property
    def thesis_order(self) -> tuple[int, ...]:
        """DOF indices in the thesis's presentation order (y, phi, theta, z, x, psi).

        That is: vertical, pitch, roll, longitudinal, lateral, yaw; for the
        default labels ``(1, 3, 5, 2, 0, 4)``.
        """
        i = {a: k for k, a in enumerate(_AXES)}
        lat, ver, lon = i[self.lateral], i[self.vertical], i[self.longitudinal]
        return (ver, 3 + lat, 3 + lon, lon, lat, 3 + ver)


@dataclass(frozen=True, eq=False)
class LumpedModel:
    """A rigid body on mounts, with optional response points and excitation.

    Parameters
    ----------
    body : RigidBody
    mounts : tuple of Mount
    points : tuple of Point
    axes : AxisLabels
    excitation : Excitation or None
        The random base excitation (:func:`lumped.excitation.parse_excitation`).
    source : Path or None
        The model file it was read from.
    """

    body: RigidBody
    mounts: tuple[Mount, ...]
    points: tuple[Point, ...] = ()
    axes: AxisLabels = AxisLabels()
    excitation: Excitation | None = None
    source: Path | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "mounts", tuple(self.mounts))
        object.__setattr__(self, "points", tuple(self.points))

    @property
    def mount_names(self) -> tuple[str, ...]:
        """Names of the mounts in model order."""
        return tuple(m.name for m in self.mounts)

    def mount_index(self, name: str) -> int:
        """Index of the mount called ``name`` (``KeyError`` if absent)."""
        for i, mount in enumerate(self.mounts):
            if mount.name == name:
                return i
        raise KeyError(f"no mount named {name!r}; mounts are {', '.join(self.mount_names)}")

    def mount(self, name: str) -> Mount:
        """The mount called ``name``."""
        return self.mounts[self.mount_index(name)]

    def point(self, name: str) -> Point:
        """The response point called ``name`` (``KeyError`` if absent)."""
        for point in self.points:
            if point.name == name:
                return point
        names = ", ".join(p.name for p in self.points) or "none"
        raise KeyError(f"no point named {name!r}; points are {names}")

    def replace(self, **changes: object) -> LumpedModel:
        """A copy with some fields changed (``model.replace(body=...)``)."""
        return dataclasses.replace(self, **changes)

    def replace_mounts(self, mounts: Iterable[Mount]) -> LumpedModel:
        """A copy with a new set of mounts."""
        return dataclasses.replace(self, mounts=tuple(mounts))

    def map_mounts(
        self,
        change: Callable[[Mount], Mount],
        group: str | None = None,
    ) -> LumpedModel:
        """A copy with ``change`` applied to every mount (of ``group`` when given).

        Examples
        --------
        >>> stiffer = model.map_mounts(lambda m: m.replace(stiffness=2 * m.stiffness),
        ...                            group="rear")  # doctest: +SKIP
        """
        mounts = (
            change(m) if group is None or m.group == group else m for m in self.mounts
        )
        return self.replace_mounts(mounts)

    def groups(self) -> tuple[str, ...]:
        """The distinct mount groups, in order of first appearance."""
        return tuple(dict.fromkeys(m.group for m in self.mounts))
