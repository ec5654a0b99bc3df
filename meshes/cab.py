"""Parametric geometry and structured mesh of a cab-over-engine tilt cab.

The cab is a framed sheet-metal box: floor, roof, a front wall with the
windscreen opening, a rear wall with the rear-window opening and two side walls
with door openings (flat, axis-aligned panels), a beam frame along panel edges
and grid lines (pillars, roof and floor rails, cross members, opening frames),
two front brackets (triangular plates standing out of the front wall, each a
fan of triangles whose apex is the bushing node), a rear mount bracket (a flat
plate standing out of the rear wall) and node sets under the seats.

Every panel is meshed on one set of global grid lines per axis, so panels that
meet share their edge nodes exactly; coordinates are snapped to a
:data:`SNAP` grid and merged, and nodes are numbered in lexicographic order of
their coordinates, so the mesh is a deterministic function of the parameters.
All quadrilaterals are rectangles (never warped).

Axes as the thesis's FE model: x lateral (positive to the left), y vertical
(up), z longitudinal (positive forward).  Lengths in m.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from cabdyn.errors import ModelError

#: Coordinates are snapped to integer multiples of ``1 / SCALE`` m (1 um) before merging.
SCALE = 1_000_000
SNAP = 1.0 / SCALE

_INF = (-math.inf, math.inf)


@dataclass(frozen=True)
class Span:
    """An axis-aligned region given by its ranges along x, y and z [m]."""

    x: tuple[float, float] = _INF
    y: tuple[float, float] = _INF
    z: tuple[float, float] = _INF

    def ranges(self) -> tuple[tuple[float, float], ...]:
        """The three ranges in axis order."""
        return (self.x, self.y, self.z)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each point lies strictly inside: ``points (n, 3)`` -> ``(n,) bool``."""
        inside = np.ones(len(points), dtype=bool)
        for k, (lo, hi) in enumerate(self.ranges()):
            inside &= (points[:, k] > lo) & (points[:, k] < hi)
        return inside


@dataclass(frozen=True)
class BoxSection:
    """A square tube of outer width ``width`` and wall ``wall`` [m]."""

    width: float
    wall: float

    @property
    def area(self) -> float:
        """Cross-section area [m^2]."""
        inner = self.width - 2.0 * self.wall
        return self.width**2 - inner**2

    @property
    def second_moment(self) -> float:
        """Second moment of area about a centroidal axis parallel to a side [m^4]."""
        inner = self.width - 2.0 * self.wall
        return (self.width**4 - inner**4) / 12.0


@dataclass(frozen=True)
class CabParameters:
    """Dimensions of the cab (all in m; see ``meshes/br400/README.md``).

    The box spans ``0 <= x <= width``, ``floor_y <= y <= roof_y`` and
    ``rear_z <= z <= front_z``.  Openings are :class:`Span` regions; a cell is
    removed when its centre lies inside one.  The left wall is at ``x = width``.
    """

    width: float
    floor_y: float
    roof_y: float
    front_z: float
    rear_z: float
    windscreen: Span
    rear_window: Span
    door: Span
    front_bushings: tuple[tuple[float, float, float], ...]
    rear_bracket: Span
    rear_mount_x: tuple[float, ...]
    seats: Mapping[str, tuple[float, float]]
    seat_footprint: tuple[float, float]
    floor_rail_x: tuple[float, ...] = ()
    floor_cross_z: tuple[float, ...] = ()
    roof_bow_z: tuple[float, ...] = ()
    roof_stiffener_x: tuple[float, ...] = ()
    front_stiffener_x: tuple[float, ...] = ()
    rear_stiffener_x: tuple[float, ...] = ()
    side_stiffener_y: tuple[float, ...] = ()
    element_size: float = 0.1
    min_spacing: float = 0.03
    extra_lines: Mapping[str, tuple[float, ...]] = field(default_factory=dict)

    @property
    def rear_mount_y(self) -> float:
        """Height of the rear bracket plate [m]."""
        return self.rear_bracket.y[0]

    @property
    def rear_mount_z(self) -> float:
        """Longitudinal position of the rear bracket's outer edge [m]."""
        return self.rear_bracket.z[0]

    def rear_mount_positions(self) -> np.ndarray:
        """Rear mount nodes on the bracket's outer edge: ``(k, 3)`` [m]."""
        return np.array([(x, self.rear_mount_y, self.rear_mount_z) for x in self.rear_mount_x])

    def seat_nodes(self, name: str) -> np.ndarray:
        """The four floor nodes carrying seat ``name``: ``(4, 3)`` [m]."""
        xc, zc = self.seats[name]
        dx, dz = 0.5 * self.seat_footprint[0], 0.5 * self.seat_footprint[1]
        return np.array([(xc + sx * dx, self.floor_y, zc + sz * dz)
                         for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


@dataclass(frozen=True, eq=False)
class CellSet:
    """One named set of cells of a single kind.

    Parameters
    ----------
    name : str
    kind : {"quad", "triangle", "line", "vertex"}
    cells : (n, k) int
        Node indices (``k`` = 4, 3, 2 or 1).
    """

    name: str
    kind: str
    cells: np.ndarray


@dataclass(frozen=True, eq=False)
class CabMesh:
    """The merged cab mesh.

    Parameters
    ----------
    points : (n_nodes, 3) float [m]
    sets : tuple of CellSet
        In a fixed order: shells, then beams, then node sets.
    """

    points: np.ndarray
    sets: tuple[CellSet, ...]

    def set(self, name: str) -> CellSet:
        """The set called ``name``."""
        for s in self.sets:
            if s.name == name:
                return s
        raise KeyError(name)


# -- grid lines -----------------------------------------------------------------
def grid_lines(breakpoints: Iterable[float], size: float, min_spacing: float) -> np.ndarray:
    """Sorted grid coordinates through every breakpoint, intervals at most ``size``.

    Each interval between consecutive distinct breakpoints is split into
    ``ceil(length / size)`` equal parts.

    Raises
    ------
    ModelError
        Two breakpoints closer than ``min_spacing`` (they would make slivers).
    """
    snapped = np.unique(np.round(np.asarray(list(breakpoints), dtype=float) * SCALE)) / SCALE
    gaps = np.diff(snapped)
    if np.any(gaps < min_spacing):
        i = int(np.argmin(gaps))
        raise ModelError(f"cab geometry: grid breakpoints {snapped[i]:.6g} and {snapped[i + 1]:.6g}"
                         f" are closer than {min_spacing} m")
    parts = [np.linspace(a, b, math.ceil(round((b - a) / size, 9)) + 1)[:-1]
             for a, b in itertools.pairwise(snapped)]
    return np.concatenate([*parts, snapped[-1:]])


def _breakpoints(p: CabParameters) -> tuple[list[float], list[float], list[float]]:
    """Coordinates that must be grid lines, per axis."""
    x = [0.0, p.width, *p.windscreen.x, *p.rear_window.x, *p.rear_bracket.x, *p.rear_mount_x,
         *p.floor_rail_x, *(b[0] for b in p.front_bushings), *p.roof_stiffener_x,
         *p.front_stiffener_x, *p.rear_stiffener_x]
    y = [p.floor_y, p.roof_y, *p.windscreen.y, *p.rear_window.y, *p.door.y, p.rear_mount_y,
         *p.side_stiffener_y]
    z = [p.front_z, p.rear_z, *p.door.z, *p.rear_bracket.z, *p.floor_cross_z, *p.roof_bow_z]
    for name in p.seats:
        nodes = p.seat_nodes(name)
        x += list(nodes[:, 0])
        z += list(nodes[:, 2])
    x += list(p.extra_lines.get("x", ()))
    y += list(p.extra_lines.get("y", ()))
    z += list(p.extra_lines.get("z", ()))
    return x, y, z


def cab_grid(p: CabParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The global grid lines along x, y and z [m]."""
    return tuple(grid_lines(b, p.element_size, p.min_spacing) for b in _breakpoints(p))


def _within(lines: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Grid coordinates inside ``[lo, hi]`` (with the snapping tolerance)."""
    return lines[(lines >= lo - 0.5 * SNAP) & (lines <= hi + 0.5 * SNAP)]


# -- cells in coordinates -------------------------------------------------------
def panel_quads(axis: int, value: float, extent: Span, grid: Sequence[np.ndarray],
                openings: Sequence[Span] = (), outward: int = 1) -> np.ndarray:
    """Rectangular cells of a flat panel ``x[axis] = value``: ``(n, 4, 3)`` corners [m].

    The in-plane axes are the next two in cyclic order, so the corner order
    gives the normal ``+e_axis``; ``outward=-1`` reverses it.  Cells whose
    centre lies in an opening are left out.
    """
    ua, va = (axis + 1) % 3, (axis + 2) % 3
    u = _within(grid[ua], *extent.ranges()[ua])
    v = _within(grid[va], *extent.ranges()[va])
    iu, iv = np.meshgrid(np.arange(len(u) - 1), np.arange(len(v) - 1), indexing="ij")
    iu, iv = iu.ravel(), iv.ravel()
    corners = np.zeros((len(iu), 4, 3))
    corners[:, :, axis] = value
    for c, (du, dv) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1))):
        corners[:, c, ua] = u[iu + du]
        corners[:, c, va] = v[iv + dv]
    if outward < 0:
        corners = corners[:, ::-1]
    centres = corners.mean(axis=1)
    keep = np.ones(len(corners), dtype=bool)
    for opening in openings:
        keep &= ~opening.contains(centres)
    return corners[keep]


def line_segments(axis: int, fixed: Sequence[float], lo: float, hi: float,
                  grid: Sequence[np.ndarray]) -> np.ndarray:
    """Two-node segments along ``axis`` between consecutive grid lines: ``(n, 2, 3)`` [m].

    ``fixed`` gives the other two coordinates in increasing axis order.
    """
    s = _within(grid[axis], lo, hi)
    seg = np.zeros((len(s) - 1, 2, 3))
    others = [k for k in range(3) if k != axis]
    for k, value in zip(others, fixed):
        seg[:, :, k] = value
    seg[:, 0, axis], seg[:, 1, axis] = s[:-1], s[1:]
    return seg


def fan_triangles(apex: Sequence[float], axis: int, fixed: Sequence[float], lo: float,
                  hi: float, grid: Sequence[np.ndarray]) -> np.ndarray:
    """Triangles from ``apex`` to each grid segment of a base line: ``(n, 3, 3)`` [m]."""
    base = line_segments(axis, fixed, lo, hi, grid)
    tips = np.broadcast_to(np.asarray(apex, dtype=float), (len(base), 1, 3))
    return np.concatenate([base, tips], axis=1)


def opening_frame(opening: Span, axis: int, value: float,
                  grid: Sequence[np.ndarray]) -> np.ndarray:
    """Segments around the edge of a rectangular opening in the panel ``x[axis] = value``."""
    ua, va = sorted({0, 1, 2} - {axis})
    (u0, u1), (v0, v1) = opening.ranges()[ua], opening.ranges()[va]
    segs = []
    for along, across, (lo, hi), positions in ((ua, va, (u0, u1), (v0, v1)),
                                               (va, ua, (v0, v1), (u0, u1))):
        for pos in positions:
            fixed = {axis: value, across: pos}
            segs.append(line_segments(along, [fixed[k] for k in sorted(fixed)], lo, hi, grid))
    return np.concatenate(segs)


# -- the cab --------------------------------------------------------------------
#: Shell sets in output order.
SHELL_SETS = ("floor", "roof", "front-wall", "rear-wall", "left-wall", "right-wall",
              "rear-bracket", "front-bracket-left", "front-bracket-right")
#: Beam sets in output order, which is also the priority when two claim a segment.
BEAM_SETS = ("pillars", "roof-rails", "floor-rails", "front-cross-member", "rear-cross-member",
             "floor-cross-members", "roof-bows", "window-frames", "door-frames", "stiffeners")


def _shells(p: CabParameters, g: Sequence[np.ndarray]) -> list[tuple[str, str, np.ndarray]]:
    """Shell cells of every panel and bracket, in coordinates."""
    box = Span((0.0, p.width), (p.floor_y, p.roof_y), (p.rear_z, p.front_z))
    left, right = sorted(p.front_bushings, key=lambda b: -b[0])
    out = [
        ("floor", "quad", panel_quads(1, p.floor_y, box, g, outward=-1)),
        ("roof", "quad", panel_quads(1, p.roof_y, box, g)),
        ("front-wall", "quad", panel_quads(2, p.front_z, box, g, [p.windscreen])),
        ("rear-wall", "quad", panel_quads(2, p.rear_z, box, g, [p.rear_window], outward=-1)),
        ("left-wall", "quad", panel_quads(0, p.width, box, g, [p.door])),
        ("right-wall", "quad", panel_quads(0, 0.0, box, g, [p.door], outward=-1)),
        ("rear-bracket", "quad", panel_quads(1, p.rear_mount_y, p.rear_bracket, g)),
    ]
    for name, bushing in (("front-bracket-left", left), ("front-bracket-right", right)):
        tri = fan_triangles(bushing, 1, (bushing[0], p.front_z), p.floor_y, p.windscreen.y[0], g)
        out.append((name, "triangle", tri))
    return out


def _beam_lines(p: CabParameters, g: Sequence[np.ndarray]) -> dict[str, list[np.ndarray]]:
    """Beam segments per set (before removing segments claimed by two sets)."""
    w, fy, ry, fz, rz = p.width, p.floor_y, p.roof_y, p.front_z, p.rear_z
    b_pillar = p.door.z[0]
    pillars = [line_segments(1, (x, z), fy, ry, g)
               for x in (0.0, w) for z in (fz, rz, b_pillar)]
    rails = {
        "roof-rails": [line_segments(0, (ry, z), 0.0, w, g) for z in (fz, rz)]
        + [line_segments(2, (x, ry), rz, fz, g) for x in (0.0, w)],
        "floor-rails": [line_segments(0, (fy, z), 0.0, w, g) for z in (fz, rz)]
        + [line_segments(2, (x, fy), rz, fz, g) for x in (0.0, w, *p.floor_rail_x)],
    }
    cross = {
        "floor-cross-members": [line_segments(0, (fy, z), 0.0, w, g) for z in p.floor_cross_z],
        "roof-bows": [line_segments(0, (ry, z), 0.0, w, g) for z in p.roof_bow_z],
    }
    mount_members = {
        # carries the top of the front brackets; the rear bracket's root
        "front-cross-member": [line_segments(0, (p.windscreen.y[0], fz), 0.0, w, g)],
        "rear-cross-member": [line_segments(0, (p.rear_mount_y, rz), 0.0, w, g)],
    }
    windows = [opening_frame(p.windscreen, 2, fz, g), opening_frame(p.rear_window, 2, rz, g)]
    doors = [opening_frame(p.door, 0, x, g) for x in (0.0, w)]
    stiffeners = ([line_segments(2, (x, ry), rz, fz, g) for x in p.roof_stiffener_x]
                  + [line_segments(1, (x, fz), fy, p.windscreen.y[0], g)
                     for x in p.front_stiffener_x]
                  + [line_segments(1, (x, rz), fy, p.rear_window.y[0], g)
                     for x in p.rear_stiffener_x]
                  + [line_segments(2, (x, y), rz, p.door.z[0], g)
                     for x in (0.0, w) for y in p.side_stiffener_y])
    return {"pillars": pillars, **rails, **mount_members, **cross,
            "window-frames": windows,
            "door-frames": doors, "stiffeners": stiffeners}


def _unique_segments(lines: dict[str, list[np.ndarray]]) -> list[tuple[str, str, np.ndarray]]:
    """One owner per segment: the first set in :data:`BEAM_SETS` order that claims it."""
    seen: set[tuple[int, ...]] = set()
    out = []
    for name in BEAM_SETS:
        if not lines[name]:
            continue
        segs = np.concatenate(lines[name])
        keys = np.round(segs * SCALE).astype(np.int64)
        keep = []
        for k, key in enumerate(keys):
            ends = sorted((tuple(key[0]), tuple(key[1])))
            ident = (*ends[0], *ends[1])
            if ident not in seen:
                seen.add(ident)
                keep.append(k)
        out.append((name, "line", segs[keep]))
    return out


def _seat_sets(p: CabParameters) -> list[tuple[str, str, np.ndarray]]:
    """The four floor nodes under each seat, as vertex cells."""
    return [(name, "vertex", p.seat_nodes(name)[:, None, :]) for name in p.seats]


def merge_cells(groups: Sequence[tuple[str, str, np.ndarray]]) -> CabMesh:
    """Merge coincident corners of cells given in coordinates into one node list.

    Coordinates are snapped to :data:`SNAP`; the nodes are numbered in
    lexicographic order of (x, y, z).
    """
    flat = np.concatenate([c.reshape(-1, 3) for _, _, c in groups])
    keys = np.round(flat * SCALE).astype(np.int64)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    sets, start = [], 0
    for name, kind, coords in groups:
        n, k = coords.shape[:2]
        sets.append(CellSet(name, kind, inverse[start:start + n * k].reshape(n, k)))
        start += n * k
    return CabMesh(points=unique / SCALE, sets=tuple(sets))


def build_cab_mesh(p: CabParameters) -> CabMesh:
    """The cab's shells, beams and seat node sets on one merged node list.

    Raises
    ------
    ModelError
        A beam or seat node that is not a shell node, a degenerate cell, or a
        node shared by no shell or beam (the parameters are inconsistent).
    """
    g = cab_grid(p)
    shells = _shells(p, g)
    mesh = merge_cells(shells + _unique_segments(_beam_lines(p, g)) + _seat_sets(p))
    _check_mesh(mesh)
    return mesh


def _check_mesh(mesh: CabMesh) -> None:
    """Every node on a shell; no cell with repeated nodes."""
    shell_nodes = np.zeros(len(mesh.points), dtype=bool)
    for s in mesh.sets:
        if s.kind in ("quad", "triangle"):
            shell_nodes[s.cells.ravel()] = True
        if s.kind != "vertex" and any(len(set(c)) < len(c) for c in s.cells.tolist()):
            raise ModelError(f"cab geometry: set {s.name!r} has a degenerate cell")
    for s in mesh.sets:
        missing = ~shell_nodes[s.cells.ravel()]
        if np.any(missing):
            where = mesh.points[s.cells.ravel()[missing][0]]
            raise ModelError(f"cab geometry: set {s.name!r} has a node at {where.tolist()} "
                             "that lies on no shell (not on a grid line of a panel)")
