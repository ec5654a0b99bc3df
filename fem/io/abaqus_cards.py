"""The Abaqus/CalculiX keyword interpreters: blocks of :mod:`cabdyn.fem.io.abaqus` to a model."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.core.mounts import Mount
from cabdyn.fem import sections
from cabdyn.fem.dofs import NDOF_PER_NODE
from cabdyn.fem.io.deck import DeckInfo, Parts, build_model
from cabdyn.fem.io.units import UnitSystem
from cabdyn.fem.model import (
    BeamProperty,
    FEModel,
    Material,
    ModeSettings,
    MountAttachment,
    MultiPointConstraint,
    PointMass,
    RigidLink,
    ShellProperty,
    Spring,
    Support,
)

if TYPE_CHECKING:
    from cabdyn.fem.io.abaqus import Block

SHELLS = {"S3": 3, "S4": 4, "S4R": 4}
OTHER = {"B31": 2, "MASS": 1, "ROTARYI": 1, "SPRING1": 1, "SPRING2": 2, "SPRINGA": 2,
         "DASHPOT1": 1, "DASHPOT2": 2, "DASHPOTA": 2}


def _num(b: Block, row: int, values: list[str], what: str) -> list[float]:
    try:
        return [float(v.replace("d", "e").replace("D", "E")) for v in values if v != ""]
    except ValueError:
        raise b.error(f"expected numbers ({what}), found {values}", row) from None


def _ints(b: Block, row: int, values: list[str], what: str) -> list[int]:
    try:
        return [int(v) for v in values if v != ""]
    except ValueError:
        raise b.error(f"expected integers ({what}), found {values}", row) from None


class _Model:
    """Everything read from the blocks, before it becomes :class:`Parts`."""

    def __init__(self, units: UnitSystem, source: str) -> None:
        self.u = units
        self.source = source
        self.node_ids: list[int] = []
        self.node_xyz: list[list[float]] = []
        self.elements: dict[int, tuple[str, list[int], Block]] = {}
        self.elsets: dict[str, list[int]] = {}
        self.nsets: dict[str, list[int]] = {}
        self.materials: dict[str, dict[str, float]] = {}
        self.orientations: dict[str, np.ndarray] = {}
        self.sections: list[tuple[str, Block]] = []
        self.modes = ModeSettings()
        self.warnings: list[str] = []

    def set_add(self, table: dict[str, list[int]], name: str, ids: list[int]) -> None:
        table.setdefault(name.upper(), []).extend(ids)


def _generate(b: Block, row: int, values: list[str]) -> list[int]:
    start, stop, *step = _ints(b, row, values, "start, stop, step")
    return list(range(start, stop + 1, step[0] if step else 1))


def _collect(blocks: list[Block], m: _Model) -> None:
    material = None
    for b in blocks:
        k = b.keyword
        if k == "NODE":
            for r, row in enumerate(b.data):
                vals = _num(b, r, row, "id, x, y, z")
                m.node_ids.append(int(vals[0]))
                m.node_xyz.append((vals[1:4] + [0.0] * 3)[:3])
            if "NSET" in b.options:
                m.set_add(m.nsets, b.options["NSET"], [int(float(r[0])) for r in b.data])
        elif k == "ELEMENT":
            _elements(b, m)
        elif k in ("ELSET", "NSET"):
            table = m.elsets if k == "ELSET" else m.nsets
            name = b.option(k)
            for r, row in enumerate(b.data):
                if "GENERATE" in b.options:
                    m.set_add(table, name, _generate(b, r, row))
                else:
                    for v in row:
                        if v and not v.lstrip("-").isdigit():
                            m.set_add(table, name, table.get(v.upper(), []))
                        elif v:
                            m.set_add(table, name, [int(v)])
        elif k == "MATERIAL":
            material = b.option("NAME").upper()
            m.materials[material] = {}
        elif k in ("ELASTIC", "DENSITY"):
            if material is None:
                raise b.error("expected inside a *MATERIAL")
            vals = _num(b, 0, b.data[0] if b.data else [], k)
            if k == "ELASTIC":
                if b.options.get("TYPE", "ISOTROPIC").upper() != "ISOTROPIC" or len(vals) < 2:
                    raise b.error("expected TYPE=ISOTROPIC with E, nu")
                m.materials[material].update(E=vals[0], nu=vals[1])
            else:
                m.materials[material]["rho"] = vals[0]
        elif k == "ORIENTATION":
            m.orientations[b.option("NAME").upper()] = _orientation(b)
        elif k == "FREQUENCY":
            if b.data and b.data[0] and b.data[0][0]:
                m.modes = ModeSettings(_ints(b, 0, b.data[0][:1], "number of modes")[0])
        elif k in ("SHELL SECTION", "BEAM SECTION", "BEAM GENERAL SECTION", "MASS",
                   "ROTARY INERTIA", "SPRING", "DASHPOT", "BOUNDARY", "RIGID BODY", "EQUATION",
                   "TRANSVERSE SHEAR STIFFNESS"):
            m.sections.append((k, b))


def _elements(b: Block, m: _Model) -> None:
    kind = b.option("TYPE").upper()
    if kind == "B32":
        raise b.error("B32 (3-node beams) is not supported; expected B31")
    n = SHELLS.get(kind) or OTHER.get(kind)
    if n is None:
        raise b.error(f"element type {kind} is not supported; expected one of "
                      f"{', '.join([*SHELLS, *OTHER])}")
    ids = []
    for r, row in enumerate(b.data):
        vals = _ints(b, r, row, "element id and nodes")
        if len(vals) != n + 1:
            raise b.error(f"{kind} element needs {n} nodes, found {len(vals) - 1}", r)
        if vals[0] in m.elements:
            raise b.error(f"element {vals[0]} is defined twice", r)
        m.elements[vals[0]] = (kind, vals[1:], b)
        ids.append(vals[0])
    if "ELSET" in b.options:
        m.set_add(m.elsets, b.options["ELSET"], ids)


def _orientation(b: Block) -> np.ndarray:
    if b.options.get("SYSTEM", "RECTANGULAR").upper() != "RECTANGULAR":
        raise b.error("expected SYSTEM=RECTANGULAR")
    vals = _num(b, 0, [v for row in b.data for v in row], "a and b points")
    a, c = np.array(vals[0:3]), np.array(vals[3:6])
    origin = np.array(vals[6:9]) if len(vals) >= 9 else np.zeros(3)
    x = a - origin
    y = c - origin - (c - origin) @ x / (x @ x) * x
    if np.linalg.norm(x) == 0 or np.linalg.norm(y) == 0:
        raise b.error("points a and b do not define axes")
    x, y = x / np.linalg.norm(x), y / np.linalg.norm(y)
    return np.array([x, y, np.cross(x, y)])


class _Index:
    def __init__(self, m: _Model) -> None:
        ids = np.array(m.node_ids, dtype=np.int64)
        order = np.argsort(ids, kind="stable")
        self.ids = ids[order]
        if len(np.unique(self.ids)) != len(self.ids):
            dup = self.ids[np.flatnonzero(np.diff(self.ids) == 0)[0]]
            raise ModelError(f"{m.source}: node {dup} is defined twice")
        self.xyz = np.array(m.node_xyz, dtype=float).reshape(-1, 3)[order] * m.u.length

    def __call__(self, b: Block, ids: list[int] | np.ndarray) -> np.ndarray:
        g = np.asarray(ids, dtype=np.int64)
        pos = np.searchsorted(self.ids, g)
        ok = (pos < len(self.ids)) & (self.ids[np.minimum(pos, len(self.ids) - 1)] == g)
        if not ok.all():
            raise b.error(f"node {g[~ok][0]} is not defined")
        return pos


def _elset(m: _Model, b: Block, name: str, kinds: tuple[str, ...]) -> list[int]:
    key = name.upper()
    if key not in m.elsets:
        raise b.error(f"element set {name!r} is not defined")
    ids = m.elsets[key]
    for e in ids:
        if e not in m.elements:
            raise b.error(f"element {e} of set {name!r} is not defined")
        if m.elements[e][0] not in kinds:
            raise b.error(f"element {e} of set {name!r} is {m.elements[e][0]}; expected "
                          f"{'/'.join(kinds)}")
    return ids


def _material(m: _Model, b: Block) -> Material:
    name = b.option("MATERIAL")
    props = m.materials.get(name.upper())
    if props is None:
        raise b.error(f"material {name!r} is not defined")
    if "E" not in props:
        raise b.error(f"material {name!r} has no *ELASTIC")
    E, nu, rho = props["E"] * m.u.stress, props["nu"], props.get("rho", 0.0) * m.u.density
    if not (E > 0 and -1 < nu < 0.5):
        raise b.error(f"material {name!r}: expected E > 0 and -1 < nu < 0.5")
    return Material(name, E, nu, rho, E / (2 * (1 + nu)))


def _beam_section(m: _Model, b: Block, nu: float
                  ) -> tuple[sections.Section, np.ndarray, sections.Shape]:
    kind = b.option("SECTION").upper()
    L = m.u.length
    if not b.data:
        raise b.error("expected the section dimensions")
    d = [v * L for v in _num(b, 0, b.data[0], "dimensions")]
    n1 = np.array(_num(b, 1, b.data[1], "n1")) if len(b.data) > 1 else np.array([0, 0, -1.0])

    def shaped(name: str, **sizes: float) -> sections.Shape:
        return sections.Shape(name, tuple(sizes.items()))

    try:
        if kind == "RECT":
            return (sections.rectangle(d[0], d[1], nu=nu), n1,
                    shaped("rectangle", width=d[0], height=d[1]))
        if kind == "CIRC":
            return sections.circle(2 * d[0], nu=nu), n1, shaped("circle", diameter=2 * d[0])
        if kind == "PIPE":
            return (sections.round_tube(2 * d[0], d[1], nu=nu), n1,
                    shaped("round_tube", diameter=2 * d[0], wall=d[1]))
        if kind == "BOX" and len(set(d[2:6])) == 1:
            return (sections.box(d[0], d[1], d[2]), n1,
                    shaped("box", width=d[0], height=d[1], wall=d[2]))
        if kind == "I" and d[2] == d[3] and d[4] == d[5] and abs(d[0] - d[1] / 2) <= 1e-12 * d[1]:
            return (sections.i_beam(d[1], d[2], d[6], d[4]), n1,
                    shaped("i", height=d[1], width=d[2], web=d[6], flange=d[4]))
    except (ModelError, IndexError) as exc:
        raise b.error(f"SECTION={kind}: {exc}") from None
    raise b.error(f"SECTION={kind} with {d}: expected RECT, CIRC, PIPE, BOX (equal walls) or a "
                  "doubly symmetric I (l = h/2)")


def _general_section(m: _Model, b: Block, shear: Block | None
                     ) -> tuple[sections.Section, np.ndarray, Material]:
    if b.options.get("SECTION", "GENERAL").upper() != "GENERAL" or len(b.data) < 3:
        raise b.error("expected SECTION=GENERAL with A, I11, I12, I22, J; n1; E, G")
    L, u = m.u.length, m.u
    A, i11, i12, i22, j = _num(b, 0, b.data[0], "A, I11, I12, I22, J")[:5]
    if i12 != 0.0:
        raise b.error("I12 must be 0 (give n1 along a principal axis)")
    n1 = np.array(_num(b, 1, b.data[1], "n1"))
    E, G = (v * u.stress for v in _num(b, 2, b.data[2], "E, G")[:2])
    rho = float(b.options.get("DENSITY", "0")) * u.density
    say = saz = np.inf
    if shear is not None:
        k23, k13 = (v * u.force for v in _num(shear, 0, shear.data[0], "K23, K13")[:2])
        saz, say = k23 / G, k13 / G
    section = sections.Section(A * L**2, i11 * L**4, i22 * L**4, j * L**4, say, saz)
    return section, n1, Material(f"{b.option('ELSET')} material", E, E / (2 * G) - 1, rho, G)


def interpret(blocks: list[Block], units: UnitSystem, source: str,
              warnings: list[str]) -> FEModel:
    """The model of the blocks (see :mod:`cabdyn.fem.io.abaqus`)."""
    m = _Model(units, source)
    m.warnings = list(warnings)
    _collect(blocks, m)
    if not m.node_ids:
        raise ModelError(f"{source}: the deck has no *NODE")
    index = _Index(m)
    parts = Parts(source, index.xyz.copy(), index.ids.copy())
    parts.modes = m.modes
    claimed: set[int] = set()
    pending_shear = None
    for pos, (k, b) in enumerate(m.sections):
        if k == "BEAM GENERAL SECTION":
            nxt = m.sections[pos + 1] if pos + 1 < len(m.sections) else None
            pending_shear = nxt[1] if nxt and nxt[0] == "TRANSVERSE SHEAR STIFFNESS" else None
        _section(m, k, b, parts, index, claimed, pending_shear)
    loose = sorted(set(m.elements) - claimed)
    if loose:
        kind = m.elements[loose[0]][0]
        raise ModelError(f"{source}: {len(loose)} element(s) have no section or property "
                         f"(first: {kind} element {loose[0]}); expected every element in a "
                         "section, *MASS or *SPRING set")
    info = DeckInfo("abaqus", units.name, 1.0, parts.grid_ids, None, np.zeros(3),
                    tuple(m.warnings))
    return build_model(parts, info)


def _section(m: _Model, k: str, b: Block, parts: Parts, index: _Index, claimed: set[int],
             shear: Block | None) -> None:
    if k == "SHELL SECTION":
        if "OFFSET" in b.options:
            raise b.error("shell offsets are not supported")
        ids = _elset(m, b, b.option("ELSET"), tuple(SHELLS))
        mat = _material(m, b)
        t = _num(b, 0, b.data[0] if b.data else [], "thickness")[0] * m.u.length
        quads = [m.elements[e][1] for e in ids if SHELLS[m.elements[e][0]] == 4]
        trias = [m.elements[e][1] for e in ids if SHELLS[m.elements[e][0]] == 3]
        parts.materials[mat.name] = mat
        parts.shells.append(ShellProperty(
            b.option("ELSET"), mat, t, False,
            index(b, np.array(quads, dtype=np.int64).reshape(-1, 4)),
            index(b, np.array(trias, dtype=np.int64).reshape(-1, 3)),
            np.empty(0, int), np.empty(0, int)))
        parts.shell_eids.append((np.array([e for e in ids if SHELLS[m.elements[e][0]] == 4]),
                                 np.array([e for e in ids if SHELLS[m.elements[e][0]] == 3])))
        claimed.update(ids)
    elif k in ("BEAM SECTION", "BEAM GENERAL SECTION"):
        ids = _elset(m, b, b.option("ELSET"), ("B31",))
        shape = None
        if k == "BEAM SECTION":
            mat = _material(m, b)
            section, n1, shape = _beam_section(m, b, mat.poisson_ratio)
        else:
            section, n1, mat = _general_section(m, b, shear)
        lines = index(b, np.array([m.elements[e][1] for e in ids], dtype=np.int64))
        parts.materials[mat.name] = mat
        parts.beams.append(BeamProperty(b.option("ELSET"), mat, section,
                                        np.tile(n1 / np.linalg.norm(n1), (len(ids), 1)),
                                        lines, np.array(ids), shape))
        claimed.update(ids)
    elif k in ("MASS", "ROTARY INERTIA"):
        _mass(m, k, b, parts, index, claimed)
    elif k in ("SPRING", "DASHPOT"):
        _spring(m, k, b, parts, index, claimed)
    elif k == "BOUNDARY":
        _boundary(m, b, parts, index)
    elif k == "RIGID BODY":
        ref = int(index(b, [int(b.option("REF NODE"))])[0])
        if "NSET" in b.options:
            nodes = m.nsets.get(b.options["NSET"].upper())
            if nodes is None:
                raise b.error(f"node set {b.options['NSET']!r} is not defined")
        else:
            kinds = tuple({v[0] for v in m.elements.values()})
            nodes = [n for e in _elset(m, b, b.option("ELSET"), kinds) for n in m.elements[e][1]]
        slaves = np.unique(index(b, nodes))
        parts.links.append(RigidLink(f"*RIGID BODY at line {b.line}", ref, slaves[slaves != ref]))
    elif k == "EQUATION":
        _equations(b, parts, index)


def _mass(m: _Model, k: str, b: Block, parts: Parts, index: _Index, claimed: set[int]) -> None:
    kind = "MASS" if k == "MASS" else "ROTARYI"
    ids = _elset(m, b, b.option("ELSET"), (kind,))
    vals = _num(b, 0, b.data[0] if b.data else [], k)
    nodes = index(b, [m.elements[e][1][0] for e in ids])
    if k == "MASS":
        mass, J = vals[0] * m.u.mass, np.zeros((3, 3))
    else:
        i11, i22, i33, i12, i13, i23 = (vals + [0.0] * 6)[:6]
        mass = 0.0
        J = np.array([[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]]) * m.u.inertia
    for n in nodes:
        parts.masses.append(PointMass(b.option("ELSET"), mass, J, np.array([n]),
                                      parts.coords[n].copy()))
    claimed.update(ids)


def _spring(m: _Model, k: str, b: Block, parts: Parts, index: _Index, claimed: set[int]) -> None:
    prefix = "SPRING" if k == "SPRING" else "DASHPOT"
    ids = _elset(m, b, b.option("ELSET"), tuple(f"{prefix}{s}" for s in ("1", "2", "A")))
    kind = m.elements[ids[0]][0]
    axial = kind.endswith("A")
    rows = b.data if not axial else [[], *b.data]
    dofs = [] if axial else _ints(b, 0, rows[0], "DOFs")
    value = _num(b, 1, rows[1] if len(rows) > 1 else [], "value")[0]
    axes = np.eye(3)
    if "ORIENTATION" in b.options:
        name = b.options["ORIENTATION"].upper()
        if name not in m.orientations:
            raise b.error(f"orientation {name!r} is not defined")
        axes = m.orientations[name]
    for e in ids:
        nodes = index(b, m.elements[e][1])
        six = np.zeros(6)
        if axial:
            x = parts.coords[nodes[1]] - parts.coords[nodes[0]]
            from cabdyn.fem.io.nastran_elements import _rod_axes

            axes_e, c = _rod_axes(x[None])[0], 0
        else:
            if len(nodes) == 2 and dofs[0] != dofs[-1]:
                raise b.error("a spring between different DOFs of two nodes is not supported")
            axes_e, c = axes, dofs[0] - 1
        rot = c >= 3
        scale = (m.u.rotational_stiffness if rot else m.u.stiffness) if prefix == "SPRING" \
            else (m.u.rotational_damping if rot else m.u.damping)
        six[c] = value * scale
        k6, c6 = (six, np.zeros(6)) if prefix == "SPRING" else (np.zeros(6), six)
        name = f"{b.option('ELSET')} {e}"
        if len(nodes) == 1:
            mount = Mount(name, parts.coords[nodes[0]], k6[:3], c6[:3], axes_e, k6[3:], c6[3:])
            parts.mounts.append(MountAttachment(mount, int(nodes[0])))
        else:
            parts.springs.append(Spring(name, nodes, k6, c6, axes_e))
    claimed.update(ids)


def _boundary(m: _Model, b: Block, parts: Parts, index: _Index) -> None:
    for r, row in enumerate(b.data):
        target = row[0]
        if target.lstrip("-").isdigit():
            nodes = index(b, [int(target)])
        elif target.upper() in m.nsets:
            nodes = index(b, m.nsets[target.upper()])
        else:
            raise b.error(f"node or node set {target!r} is not defined", r)
        word = row[1].upper() if len(row) > 1 else ""
        if word in ("ENCASTRE", "PINNED"):
            dofs = tuple(range(6 if word == "ENCASTRE" else 3))
        else:
            vals = _ints(b, r, row[1:3], "first and last DOF")
            first, last = vals[0], vals[-1]
            if not 1 <= first <= last <= 6:
                raise b.error(f"expected DOFs 1 <= first <= last <= 6, found {vals}", r)
            dofs = tuple(range(first - 1, last))
            if len(row) > 3 and row[3] and float(row[3]) != 0.0:
                m.warnings.append(f"{b.where()}: prescribed value {row[3]} ignored (modes fix "
                                  "it to zero)")
        parts.supports.append(Support(f"*BOUNDARY line {b.line}", np.unique(nodes), dofs))


def _equations(b: Block, parts: Parts, index: _Index) -> None:
    r = 0
    while r < len(b.data):
        n = _ints(b, r, b.data[r][:1], "number of terms")[0]
        flat: list[str] = []
        r += 1
        while len(flat) < 3 * n and r < len(b.data):
            flat += [v for v in b.data[r] if v != ""]
            r += 1
        if len(flat) < 3 * n:
            raise b.error(f"expected {n} terms (node, DOF, coefficient)")
        terms = [(int(index(b, [int(flat[3 * i])])[0]), int(flat[3 * i + 1]) - 1,
                  float(flat[3 * i + 2])) for i in range(n)]
        (g0, c0, a0), rest = terms[0], terms[1:]
        if a0 == 0.0:
            raise b.error("the first (dependent) coefficient must not be zero")
        parts.constraints.append(MultiPointConstraint(
            f"*EQUATION at line {b.line}", np.array([NDOF_PER_NODE * g0 + c0]),
            np.array([NDOF_PER_NODE * g + c for g, c, _ in rest], dtype=np.int64),
            np.array([[-a / a0 for _, _, a in rest]])))
