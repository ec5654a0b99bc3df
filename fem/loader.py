"""Reading and validating finite-element model files (TOML plus a meshio mesh).

The layout (every key is checked; unknown keys are errors; see
``docs/model-file-fem.md``)::

    [mesh]              # file, unit? | scale?, tolerance?
    [axes]              # optional labels, as in the lumped model
    [materials.NAME]    # youngs_modulus, poisson_ratio, density, shear_modulus?
    [[shells]]          # set, material, thickness, mass_matrix?, nonstructural_mass?
    [[beams]]           # set, material, section, orientation
    [[point_masses]]    # name?, mass, position | set, inertia?, shared_node?
    [[surface_masses]]  # name?, file, density | mass, set?, scale?
    [[mounts]]          # as in the lumped model, + node | set, attach?, offset?, shared_node?
    [[springs]]         # name?, position, sets (two), stiffness, damping?, axes?, ...
    [[points]]          # response points, as in the lumped model, + set?
    [excitation]        # base excitation, as in the lumped model (read by the coupling)
    [[rigid_links]]     # set, reference?
    [[supports]]        # set, dofs?
    [modes]             # count?, zero_tolerance_hz?, max_iterations?, time_limit_s?

Every mesh cell must be claimed by a shell or beam property or by an item that
uses its set to select nodes (supports, rigid links, point and surface masses).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.core.mounts import AxisLabels, parse_axes
from cabdyn.core.schema import Table, load_toml
from cabdyn.fem.attachments import (
    parse_mounts_fe,
    parse_point_masses,
    parse_rigid_links,
    parse_springs,
    parse_supports,
    parse_surface_masses,
)
from cabdyn.fem.mesh import Mesh, read_mesh
from cabdyn.fem.model import (
    BeamProperty,
    FEModel,
    Material,
    ModeSettings,
    PointMass,
    ShellProperty,
)
from cabdyn.fem.placement import Locator, default_tolerance, missing_set_message
from cabdyn.fem.points import parse_points_fe

if TYPE_CHECKING:
    from cabdyn.fem.sections import Section, Shape

#: Shortest admissible beam as a fraction of the bounding-box diagonal.
MIN_BEAM_LENGTH = 1e-9
#: Largest |sin| between a beam axis and its orientation vector that counts as parallel.
PARALLEL_SIN = 1e-6
#: ``[mesh] unit``: metres per unit of the mesh file's coordinates.
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
#: Largest plausible extent of a cab mesh [m] when the file gives no unit: beyond it
#: the mesh was most likely drawn in millimetres.
PLAUSIBLE_EXTENT_M = 100.0


def load_fe_model(path: str | Path, units: str | None = None) -> FEModel:
    """Read and validate an FE model file and its mesh.

    Parameters
    ----------
    path : str or Path
        The TOML model file; its ``[mesh] file`` is relative to it.  A Nastran
        (``.bdf``, ``.dat``, ``.nas``) or Abaqus/CalculiX (``.inp``) deck is read
        directly (:mod:`cabdyn.fem.io`), and so is a deck named by ``[mesh] file``.
    units : str, optional
        The unit system of a deck (``m-kg-s`` default; see ``docs/decks.md``).

    Returns
    -------
    FEModel

    Raises
    ------
    ModelError
        Naming the file, key path, set, node or cell at fault.
    """
    path = Path(path)
    from cabdyn.fem.io import is_deck, is_model_deck

    if is_deck(path):
        from cabdyn.fem.io import read_deck

        return read_deck(path, units)
    data = load_toml(path)
    mesh = data.get("mesh")
    if isinstance(mesh, dict) and is_model_deck(path.parent / str(mesh.get("file", ""))):
        from cabdyn.fem.io.merge import deck_model_from_dict

        return deck_model_from_dict(data, str(path), path.parent, path, units)
    return model_from_dict(data, source=str(path), base_dir=path.parent, path=path)


def model_from_dict(
    data: dict[str, Any], source: str = "", base_dir: Path = Path("."), path: Path | None = None
) -> FEModel:
    """Build a validated :class:`FEModel` from parsed TOML data (see :func:`load_fe_model`).

    Parameters
    ----------
    data : dict
        The parsed model file.
    source : str
        File name put in front of every message.
    base_dir : Path
        Directory the mesh and surface files are relative to.
    path : Path, optional
        The model file, kept as :attr:`FEModel.source`.

    Raises
    ------
    ModelError
        Naming the key path, set, node or cell at fault.
    """
    if "mesh" not in data and "body" in data:
        raise ModelError(f"{source}: this is a lumped model file ([body], no [mesh]); expected "
                         "an FE model file with a [mesh] table (docs/model-file-fem.md). For "
                         "the lumped model use 'cabdyn lumped modes'")
    root = Table(data, "", source)
    mesh, tolerance = _parse_mesh(root.table("mesh"), base_dir)
    loc = Locator(mesh, tolerance)
    notes = () if "axes" in root else (_axes_note(source),)
    axes = parse_axes(root.table("axes", required=False))
    materials = parse_materials(root.table("materials", required=False))
    claimed = np.zeros(mesh.n_cells, dtype=bool)
    shells = tuple(_parse_shell(t, mesh, materials, claimed) for t in root.tables("shells"))
    beams = tuple(_parse_beam(t, mesh, materials, claimed) for t in root.tables("beams"))
    masses = parse_point_masses(root.tables("point_masses"), loc, claimed)
    links = parse_rigid_links(root.tables("rigid_links"), loc, claimed)
    surface, extra_links = parse_surface_masses(root.tables("surface_masses"), loc, claimed,
                                                base_dir, links)
    mounts, mount_links = parse_mounts_fe(root.tables("mounts"), loc, claimed,
                                          links + extra_links)
    extra_links += mount_links
    springs = parse_springs(root.tables("springs"), loc, claimed)
    supports = parse_supports(root.tables("supports"), loc, claimed, links + extra_links)
    attached = parse_points_fe(root.tables("points"), loc, claimed)
    excitation = root.table("excitation", required=False)
    modes = _parse_modes(root.table("modes", required=False))
    root.done()
    _check_claimed(mesh, claimed, source)
    _check_mass_names(source, shells, beams, masses + surface)
    model = FEModel(mesh, materials, shells, beams, masses + surface, mounts,
                    links + extra_links, supports, tuple(a.point for a in attached), axes,
                    modes, tolerance, path, springs, notes, attached,
                    None if excitation is None else excitation.data)
    _check_connected(model, source)
    return model


def _parse_mesh(t: Table, base_dir: Path) -> tuple[Mesh, float]:
    file = t.string("file")
    tolerance = t.number("tolerance", positive=True) if "tolerance" in t else None
    if "unit" in t and "scale" in t:
        raise t.error(None, "expected at most one of 'unit' and 'scale'")
    scale = UNITS[t.string("unit", "m", choices=tuple(UNITS))]
    scale = t.number("scale", scale, positive=True)
    stated = "unit" in t or "scale" in t
    t.done()
    try:
        mesh = read_mesh(base_dir / file)
    except ModelError as exc:
        raise t.error("file", str(exc)) from None
    if scale != 1.0:
        mesh = replace(mesh, points=mesh.points * scale)
    if not stated:
        _check_plausible_size(t, mesh)
    return mesh, default_tolerance(mesh.points) if tolerance is None else tolerance


def _check_plausible_size(t: Table, mesh: Mesh) -> None:
    """A mesh over :data:`PLAUSIBLE_EXTENT_M` without a stated unit is an error.

    Read as metres, a cab drawn in millimetres weighs 1e9 times too much and every
    attachment tolerance is 1000 times too large; a genuinely large structure says
    ``unit = "m"``.
    """
    extent = np.ptp(mesh.points, axis=0)
    if extent.max() <= PLAUSIBLE_EXTENT_M:
        return
    size = " x ".join(f"{v:.4g}" for v in extent)
    raise t.error("file", f"{mesh.source}: the mesh spans {size} (bounding box, read as "
                          f"metres), more than {PLAUSIBLE_EXTENT_M:g} m; is it drawn in "
                          "millimetres? Expected [mesh] unit = \"mm\" (or \"cm\", \"in\", "
                          "scale = factor to metres), or unit = \"m\" if the size is right")


def _axes_note(source: str) -> str:
    """The note for a model file without ``[axes]``: which axes are assumed."""
    d = AxisLabels()
    head = f"{source}: " if source else ""
    return (f"{head}no [axes] table; assuming {d.vertical} vertical, {d.lateral} lateral, "
            f"{d.longitudinal} longitudinal (mode names and ISO 2631 weightings follow them)")


def parse_materials(t: Table | None) -> dict[str, Material]:
    """The ``[materials.NAME]`` tables."""
    if t is None:
        return {}
    out = {}
    for name in list(t.data):
        m = t.table(name)
        E = m.number("youngs_modulus", positive=True)
        nu = m.number("poisson_ratio")
        if not -1.0 < nu < 0.5:
            raise m.error("poisson_ratio", f"expected -1 < nu < 0.5, found {nu}")
        rho = m.number("density", nonnegative=True)
        G = m.number("shear_modulus", E / (2.0 * (1.0 + nu)), positive=True)
        m.done()
        out[name] = Material(name, E, nu, rho, G)
    t.done()
    return out


def _material(t: Table, materials: dict[str, Material]) -> Material:
    name = t.string("material")
    if name not in materials:
        known = ", ".join(repr(n) for n in materials) or "none"
        raise t.error("material", f"unknown material {name!r}; [materials] defines {known}")
    return materials[name]


def _claim_cells(t: Table, mesh: Mesh, claimed: np.ndarray, allowed: tuple[str, ...],
                 exclusive: bool = True) -> tuple[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Cells of the cell set ``t.set``, split by type; marks them claimed."""
    name = t.string("set")
    if name not in mesh.cell_sets:
        if name in mesh.node_sets:
            raise t.error("set", f"{name!r} is a node set; expected a set of cells")
        raise t.error("set", missing_set_message(mesh, name))
    ids = mesh.cell_sets[name]
    if len(ids) == 0:
        raise t.error("set", f"set {name!r} has no cells")
    by_type = mesh.cells_of(ids)
    for kind, (cells, _) in by_type.items():
        if kind not in allowed:
            raise t.error("set", f"set {name!r} holds {kind} cells (cell {cells[0]}); "
                                 f"expected only {', '.join(allowed)} cells")
    if exclusive:
        twice = ids[claimed[ids]]
        if len(twice):
            raise t.error("set", f"cell {twice[0]} of set {name!r} already belongs to another "
                                 "shell or beam property")
        claimed[ids] = True
    return name, by_type


def _parse_shell(t: Table, mesh: Mesh, materials: dict[str, Material],
                 claimed: np.ndarray) -> ShellProperty:
    name, by_type = _claim_cells(t, mesh, claimed, ("quad", "triangle"))
    material = _material(t, materials)
    thickness = t.number("thickness", positive=True)
    lumped = t.string("mass_matrix", "consistent", choices=("consistent", "lumped")) == "lumped"
    nsm = t.number("nonstructural_mass", 0.0, nonnegative=True)
    t.done()
    q_ids, quads = by_type.get("quad", (np.empty(0, int), np.empty((0, 4), int)))
    t_ids, trias = by_type.get("triangle", (np.empty(0, int), np.empty((0, 3), int)))
    _check_shells(t, mesh, quads, q_ids)
    _check_shells(t, mesh, trias, t_ids)
    return ShellProperty(name, material, thickness, lumped, quads, trias, q_ids, t_ids, nsm)


def _check_shells(t: Table, mesh: Mesh, conn: np.ndarray, ids: np.ndarray) -> None:
    if len(conn) == 0:
        return
    from cabdyn.fem.elements.shell import check_shell_geometry

    try:
        check_shell_geometry(mesh.points[conn], ids, nodes=conn)
    except ModelError as exc:
        raise t.error("set", f"{exc}") from None


def _parse_beam(t: Table, mesh: Mesh, materials: dict[str, Material],
                claimed: np.ndarray) -> BeamProperty:
    name, by_type = _claim_cells(t, mesh, claimed, ("line",))
    material = _material(t, materials)
    section, shape = parse_shaped_section(t.table("section"), material.poisson_ratio)
    orientation = t.array("orientation", (3,))
    t.done()
    ids, lines = by_type["line"]
    xyz = mesh.points[lines]
    axis = xyz[:, 1] - xyz[:, 0]
    length = np.linalg.norm(axis, axis=1)
    scale = float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0
    short = np.flatnonzero(length <= MIN_BEAM_LENGTH * scale)
    if len(short):
        e = short[0]
        raise t.error("set", f"beam cell {ids[e]} of set {name!r} has zero length (nodes "
                             f"{lines[e, 0]} and {lines[e, 1]}, both at "
                             f"{np.round(xyz[e, 0], 6).tolist()}); expected a length above "
                             f"{MIN_BEAM_LENGTH:g} x the mesh size")
    norm = np.linalg.norm(orientation)
    if norm == 0.0:
        raise t.error("orientation", "expected a non-zero vector")
    sin = np.linalg.norm(np.cross(axis / length[:, None], orientation / norm), axis=1)
    par = np.flatnonzero(sin <= PARALLEL_SIN)
    if len(par):
        e = par[0]
        direction = np.round(axis[e] / length[e], 6).tolist()
        raise t.error("orientation", f"orientation is parallel to beam cell {ids[e]} of set "
                                     f"{name!r} (nodes {lines[e, 0]}-{lines[e, 1]}, axis "
                                     f"{direction}); expected a vector not along any beam axis")
    return BeamProperty(name, material, section, orientation / norm, lines, ids, shape)


#: Standard section shapes: constructor in :mod:`cabdyn.fem.sections` and its size keys.
_SHAPES: dict[str, tuple[str, tuple[str, ...]]] = {
    "rectangle": ("rectangle", ("width", "height")),
    "box": ("box", ("width", "height", "wall")),
    "round_tube": ("round_tube", ("diameter", "wall")),
    "circle": ("circle", ("diameter",)),
    "i": ("i_beam", ("height", "width", "web", "flange")),
}
_TAKES_NU = ("rectangle", "round_tube", "circle")


def parse_section(t: Table, nu: float = 0.3) -> Section:
    """A beam ``section`` table: a standard ``shape`` or explicit ``area, iy, iz, j``
    (:func:`parse_shaped_section` without the shape)."""
    return parse_shaped_section(t, nu)[0]


def parse_shaped_section(t: Table, nu: float = 0.3) -> tuple[Section, Shape | None]:
    """A beam ``section`` table: a standard ``shape`` or explicit ``area, iy, iz, j``.

    Parameters
    ----------
    t : Table
        The ``section`` table (sizes in m, ``area`` m^2, ``iy, iz, j`` m^4).
    nu : float
        The material's Poisson ratio, which enters the shear coefficients of
        the solid and round shapes.

    Returns
    -------
    cabdyn.fem.sections.Section
    cabdyn.fem.sections.Shape or None
        The shape and its sizes; ``None`` for explicit properties.
    """
    from cabdyn.fem import sections

    if "shape" in t:
        shape = t.string("shape", choices=tuple(_SHAPES))
        func, keys = _SHAPES[shape]
        sizes = {k: t.number(k, positive=True) for k in keys}
        t.done()
        extra = {"nu": nu} if shape in _TAKES_NU else {}
        try:
            section = getattr(sections, func)(**sizes, **extra, key=t.path)
        except ModelError as exc:
            raise ModelError(f"{t.source}: {exc}") from None
        except ArithmeticError:  # the closed forms overflow or underflow for absurd sizes
            section = None
        _check_section(t, section, sizes)
        return section, sections.Shape(shape, tuple(sizes.items()))
    values = {k: t.number(k, positive=True) for k in ("area", "iy", "iz", "j")}
    for k in ("shear_area_y", "shear_area_z"):
        if k in t:
            values[k] = t.number(k, positive=True)
    t.done()
    return sections.Section(**values), None


def _check_section(t: Table, section: Section | None, sizes: dict[str, float]) -> None:
    """The properties of a standard shape must be finite and positive (float range)."""
    keys = ("area", "iy", "iz", "j")
    found = {} if section is None else {k: float(getattr(section, k)) for k in keys}
    if section is None or not all(np.isfinite(v) and v > 0.0 for v in found.values()):
        shown = (", ".join(f"{k} = {v:.3g}" for k, v in found.items())
                 or "no number (overflow or underflow)")
        raise t.error(None, f"sizes {sizes} give {shown}; expected finite section "
                            "properties > 0 (sizes in m)")


def _parse_modes(t: Table | None) -> ModeSettings:
    if t is None:
        return ModeSettings()
    default = ModeSettings()
    count = t.integer("count", default.count, minimum=1)
    tol = t.number("zero_tolerance_hz", positive=True) if "zero_tolerance_hz" in t else None
    iterations = t.integer("max_iterations", default.max_iterations, minimum=1)
    time_limit = t.number("time_limit_s", default.time_limit_s, positive=True)
    t.done()
    return ModeSettings(count, tol, iterations, time_limit)


def _check_mass_names(source: str, shells: tuple[ShellProperty, ...],
                      beams: tuple[BeamProperty, ...],
                      masses: tuple[PointMass, ...]) -> None:
    """Point and surface mass names label the mass breakdown: unique, and no set's name."""
    taken = {p.set: "a shell or beam set" for p in (*shells, *beams)}
    for pm in masses:
        if pm.name in taken:
            raise ModelError(f"{source}: mass name {pm.name!r} is already used by "
                             f"{taken[pm.name]}; expected unique names")
        taken[pm.name] = "another point or surface mass"


def _check_claimed(mesh: Mesh, claimed: np.ndarray, source: str = "") -> None:
    free = np.flatnonzero(~claimed)
    if len(free) == 0:
        return
    types = mesh.cell_types()
    sets = [n for n, ids in mesh.cell_sets.items() if np.isin(free, ids).any()]
    where = f" (in set(s) {', '.join(repr(s) for s in sets)})" if sets else " (in no set)"
    shown = _first_few([f"{c} ({types[c]})" for c in free[:5]], len(free))
    head = f"{source}: " if source else ""
    raise ModelError(f"{head}{mesh.source}: {len(free)} cell(s) claimed by no shell, beam or "
                     f"support{where}: {shown}; expected every cell in a [[shells]] or "
                     "[[beams]] set, or in a set that [[supports]], [[rigid_links]], "
                     "[[point_masses]], [[surface_masses]] or [[springs]] use")


def _check_connected(model: FEModel, source: str = "") -> None:
    """Every node must belong to an element, a mount or a rigid link (or be fully fixed)."""
    used = np.zeros(model.n_nodes, dtype=bool)
    for s in model.shells:
        used[s.quads.ravel()] = used[s.trias.ravel()] = True
    for b in model.beams:
        used[b.lines.ravel()] = True
    for m in model.mounts:
        used[m.node] = True
    for sp in model.springs:
        used[sp.nodes] = True
    for link in model.rigid_links:
        used[link.nodes] = used[link.reference] = True
    for s in model.supports:
        if len(set(s.dofs)) == 6:
            used[s.nodes] = True
    loose = np.flatnonzero(~used)
    if len(loose):
        pts = model.mesh.points
        shown = _first_few([f"{n} at [{', '.join(f'{v:.4g}' for v in pts[n])}]"
                            for n in loose[:5]], len(loose))
        head = f"{source}: " if source else ""
        raise ModelError(f"{head}{model.mesh.source}: {len(loose)} node(s) not connected to "
                         f"any element, mount or rigid link: {shown}; expected every "
                         "node on an element, mount, spring or rigid link, or all six of its "
                         "DOFs supported")


def _first_few(shown: list[str], total: int) -> str:
    """``"a, b, c and 7 more"``: the items shown out of ``total``."""
    more = f" and {total - len(shown)} more" if total > len(shown) else ""
    return ", ".join(shown) + more
