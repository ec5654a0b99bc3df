"""Writing an :class:`FEModel` as an Abaqus/CalculiX deck with a ``*FREQUENCY`` step (SI).

- shells: ``*ELEMENT, TYPE=S4`` / ``S3`` per set, ``*SHELL SECTION``; a set's
  non-structural mass goes into the density of a copy of its material,
  ``rho + nsm / t`` (CalculiX has no ``*NONSTRUCTURAL MASS``: it skips the card
  with a warning), which keeps the translational mass exact and adds the shell's
  rotary inertia of that mass, ``nsm t^2 / 12`` per area;
- beams: ``B31`` with ``*BEAM GENERAL SECTION, SECTION=GENERAL`` (``A, I11 =
  iy, I12 = 0, I22 = iz, J``; the first section axis ``n1`` is cabdyn's local y,
  so ``n2 = t x n1`` is local z; then ``E, G``);
- point masses: ``MASS`` (and ``ROTARYI`` with ``*ROTARY INERTIA`` when the
  inertia is not zero: ``I11, I22, I33, I12, I13, I23`` as tensor components,
  off-diagonal ``-int x y dm``) on a node at the mass position, rigidly tied to
  its node;
- mounts and springs: ``SPRING1``/``SPRING2`` per component, along the axes of an
  ``*ORIENTATION``; a grounded translational damper component as ``DASHPOTA`` to a
  new node 1 m away along its axis, fixed in all 6 DOF (CalculiX reads no
  ``DASHPOT1``); other damper components as ``DASHPOT1``/``DASHPOT2`` (Abaqus
  only, noted); a mount acts on a node at its position rigidly tied to its node;
- rigid links: ``*RIGID BODY, NSET=..., REF NODE=...``; constraints:
  ``*EQUATION``; supports: ``*BOUNDARY``.

Reals are written as ``repr(float(x))`` (the shortest text that reads back to the same
double; never a numpy scalar's ``repr``). The file is written to a temporary file
beside it and renamed: complete or absent.

CalculiX (2.20) reads no ``ROTARYI`` and no ``*BEAM GENERAL SECTION``: the notes
returned say so when the model has rotary inertia or beams.  The ``calculix`` dialect
(``cabdyn fem export --format ccx``) writes what CalculiX 2.20 runs: each beam element a
``B32R`` (a new node at its middle) with a ``*BEAM SECTION`` of the set's shape (BOX,
PIPE, RECT, CIRC); a beam without a shape (CalculiX's general section is only for its
static U1 element), an I shape, rotary inertia or a rotational spring is a
:class:`ModelError` naming it; damper components other than grounded translational ones
are left out (noted: the ``*FREQUENCY`` step is undamped).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.core.files import write_whole
from cabdyn.fem.io.nastran_write import _grid_ids
from cabdyn.fem.model import FEModel


def label(name: str) -> str:
    """An Abaqus label for a cabdyn name (letters, digits, ``_`` and ``-``)."""
    text = re.sub(r"[^A-Za-z0-9_-]", "_", name)
    return text if text[:1].isalpha() else f"S_{text}"


def _real(value: float) -> str:
    """``value`` as the shortest decimal text that reads back to the same double (``-0.0``
    as ``0.0``)."""
    return repr(float(value) + 0.0)


def _rows(values: list, per_line: int = 8) -> str:
    return "\n".join(", ".join(str(v) for v in values[k:k + per_line])
                     for k in range(0, len(values), per_line)) + "\n"


class _Writer:
    def __init__(self, model: FEModel, calculix: bool = False) -> None:
        self.model = model
        self.calculix = calculix
        self.gid = _grid_ids(model)
        self.next_node = int(self.gid.max()) + 1
        self.next_elem = 1
        self.extra_nodes: list[tuple[int, np.ndarray]] = []
        self.out: list[str] = []
        self.ties: list[tuple[int, list[int]]] = []
        self.n_orient = 0
        self.grounds: list[int] = []

    def node_at(self, node: int, position: np.ndarray) -> int:
        """``node`` itself when at ``position``, else a new node there tied rigidly to it."""
        here = self.model.coords[node]
        if np.array_equal(here, position):
            return int(self.gid[node])
        new = self.next_node
        self.next_node += 1
        self.extra_nodes.append((new, np.asarray(position, float)))
        self.ties.append((int(self.gid[node]), [new]))
        return new

    def new_node(self, position: np.ndarray) -> int:
        """A new node at ``position``."""
        new = self.next_node
        self.next_node += 1
        self.extra_nodes.append((new, np.asarray(position, float)))
        return new

    def elements(self, kind: str, elset: str, conn: list[list[int]]) -> None:
        if not conn:
            return
        self.out.append(f"*ELEMENT, TYPE={kind}, ELSET={elset}\n")
        for c in conn:
            self.out.append(f"{self.next_elem}, " + ", ".join(str(v) for v in c) + "\n")
            self.next_elem += 1

    def ground_along(self, position: np.ndarray, axis: np.ndarray) -> int:
        """A new node 1 m from ``position`` along ``axis``, fixed in all 6 DOF (the far end
        of a ``DASHPOTA``, which acts along the line between its nodes)."""
        new = self.next_node
        self.next_node += 1
        self.extra_nodes.append((new, np.asarray(position, float) + np.asarray(axis, float)))
        self.grounds.append(new)
        return new

    def orientation(self, axes: np.ndarray) -> str:
        self.n_orient += 1
        name = f"OR{self.n_orient}"
        a, b = axes[0], axes[1]
        self.out.append(f"*ORIENTATION, NAME={name}\n"
                        + ", ".join(_real(v) for v in (*a, *b)) + "\n")
        return name


def _materials(w: _Writer) -> dict[int, str]:
    """``*MATERIAL`` cards by ``id`` of the material, and of each shell with
    non-structural mass (its own copy, the mass folded into the density)."""
    names: dict[int, str] = {}

    def add(key: int, name: str, m, density: float) -> None:
        names[key] = name if name not in names.values() else f"{name}_{len(names) + 1}"
        w.out.append(f"*MATERIAL, NAME={names[key]}\n*ELASTIC\n{_real(m.youngs_modulus)}, "
                     f"{_real(m.poisson_ratio)}\n*DENSITY\n{_real(density)}\n")

    for p in (*w.model.shells, *w.model.beams):
        if id(p.material) not in names:
            add(id(p.material), label(p.material.name), p.material, p.material.density)
    for s in w.model.shells:
        if s.nonstructural_mass:
            add(id(s), f"{label(s.material.name)}_{label(s.set)}_NSM", s.material,
                s.material.density + s.nonstructural_mass / s.thickness)
    return names


def _structure(w: _Writer, mats: dict[int, str]) -> list[str]:
    notes = []
    for s in w.model.shells:
        name = label(s.set)
        w.elements("S4", name, w.gid[s.quads].tolist())
        w.elements("S3", name, w.gid[s.trias].tolist())
        mat = mats[id(s) if s.nonstructural_mass else id(s.material)]
        w.out.append(f"*SHELL SECTION, ELSET={name}, MATERIAL={mat}\n{_real(s.thickness)}\n")
        if s.nonstructural_mass:
            notes.append(f"shell set {s.set!r}: non-structural mass "
                         f"{s.nonstructural_mass:.6g} kg/m^2 written into the density of "
                         f"material {mat} (the solver adds its rotary inertia, "
                         f"nsm t^2/12 = {s.nonstructural_mass * s.thickness**2 / 12:.3g} "
                         "kg m^2/m^2)")
        if s.lumped_mass:
            notes.append(f"shell set {s.set!r}: written with the solver's shell mass, not "
                         "cabdyn's lumped shell mass")
    for b in w.model.beams:
        sec = b.section
        if any(np.ndim(getattr(sec, k)) for k in ("area", "iy", "iz", "j")):
            raise ModelError(f"beam set {b.set!r}: per-element sections cannot be written")
        kind = _ccx_kind(b) if w.calculix else None
        orient = np.broadcast_to(b.orientation, (len(b.lines), 3))
        groups: dict[tuple, list[int]] = {}
        for e, v in enumerate(orient):
            groups.setdefault(tuple(v.tolist()), []).append(e)
        for k, (v, rows) in enumerate(groups.items()):
            name = label(b.set) if len(groups) == 1 else f"{label(b.set)}_O{k + 1}"
            m = b.material
            n1 = ", ".join(_real(x) for x in v) + "\n"
            if kind is not None:
                _ccx_beams(w, b, kind, name, rows, mats[id(m)], n1)
                continue
            w.elements("B31", name, w.gid[b.lines[rows]].tolist())
            w.out.append(f"*BEAM GENERAL SECTION, ELSET={name}, SECTION=GENERAL, "
                         f"DENSITY={_real(m.density)}\n"
                         f"{_real(sec.area)}, {_real(sec.iy)}, 0., {_real(sec.iz)}, "
                         f"{_real(sec.j)}\n" + n1
                         + f"{_real(m.youngs_modulus)}, {_real(m.shear_modulus)}\n")
            say, saz = float(sec.shear_area_y), float(sec.shear_area_z)
            if np.isfinite(say) and np.isfinite(saz):
                w.out.append(f"*TRANSVERSE SHEAR STIFFNESS\n{_real(m.shear_modulus * saz)}, "
                             f"{_real(m.shear_modulus * say)}\n")
    return notes


#: CalculiX 2.20's ``*BEAM SECTION`` kind of each cabdyn shape and its data line from the
#: shape's sizes (``a`` along the first section axis n1, cabdyn's local y; CIRC takes the
#: diameters along n1 and n2, unlike Abaqus's radius; PIPE the outer radius and the wall).
#: All on the quadratic B32R: CalculiX takes BOX and PIPE only on B32R and CIRC only on a
#: quadratic beam; RECT is written the same way for one element type.
_CCX_SECTIONS = {
    "rectangle": ("RECT", lambda s: (s.size("width"), s.size("height"))),
    "circle": ("CIRC", lambda s: (s.size("diameter"),) * 2),  # CalculiX: the two diameters
    "round_tube": ("PIPE", lambda s: (s.size("diameter") / 2, s.size("wall"))),
    "box": ("BOX", lambda s: (s.size("width"), s.size("height"), *[s.size("wall")] * 4)),
}


def _ccx_kind(b) -> str:
    """The CalculiX section kind of beam set ``b``, or a :class:`ModelError` saying why
    there is none."""
    if b.shape is None:
        raise ModelError(
            f"beam set {b.set!r}: its section is given by its properties (area, iy, iz, j), "
            "which CalculiX 2.20 cannot take for a beam in a *FREQUENCY step (its *BEAM "
            "SECTION, SECTION=GENERAL is only for the static U1 element); CalculiX needs the "
            "section's shape: give the beam set a section = { shape = \"box\" | "
            "\"round_tube\" | \"rectangle\" | \"circle\", ... } in the model file, or "
            "export --format inp (Abaqus)")
    if b.shape.kind not in _CCX_SECTIONS:
        raise ModelError(
            f"beam set {b.set!r}: section shape {b.shape.kind!r} has no CalculiX 2.20 *BEAM "
            "SECTION (it knows RECT, CIRC, PIPE and BOX: shapes rectangle, circle, "
            "round_tube, box); export --format inp (Abaqus) for this model")
    return b.shape.kind


def _ccx_beams(w: _Writer, b, kind: str, name: str, rows: list[int], material: str,
               n1: str) -> None:
    """The beams ``rows`` of set ``b`` as B32R elements with a CalculiX ``*BEAM SECTION`` of
    their shape, each with a new node at its middle (node order: end, middle, end)."""
    section, dims = _CCX_SECTIONS[kind]
    ends = b.lines[rows]
    mid = 0.5 * (w.model.coords[ends[:, 0]] + w.model.coords[ends[:, 1]])
    conn = [[a, w.new_node(p), c] for (a, c), p in zip(w.gid[ends].tolist(), mid)]
    w.elements("B32R", name, conn)
    w.out.append(f"*BEAM SECTION, ELSET={name}, MATERIAL={material}, SECTION={section}\n"
                 + ", ".join(_real(x) for x in dims(b.shape)) + "\n" + n1)


def _masses(w: _Writer) -> list[str]:
    rotary = []
    for pm in w.model.point_masses:
        if pm.position is not None:
            rows = [(w.node_at(int(pm.nodes[0]), pm.position), pm.mass, pm.inertia)]
        else:
            k = len(pm.nodes)
            rows = [(int(w.gid[n]), pm.mass / k, pm.inertia / k) for n in pm.nodes]
        name = label(pm.name)
        w.elements("MASS", name, [[r[0]] for r in rows])
        w.out.append(f"*MASS, ELSET={name}\n{_real(rows[0][1])}\n")
        for r in rows[1:]:
            if r[1] != rows[0][1]:
                raise ModelError(f"point mass {pm.name!r}: unequal shares")
        J = rows[0][2]
        if np.any(J != 0) and w.calculix:
            raise ModelError(f"point mass {pm.name!r}: its rotary inertia cannot be written "
                             "for CalculiX 2.20, which reads no ROTARYI element; export "
                             "--format inp (Abaqus) for this model")
        if np.any(J != 0):
            rotary.append(pm.name)
            w.elements("ROTARYI", f"{name}_J", [[r[0]] for r in rows])
            w.out.append(f"*ROTARY INERTIA, ELSET={name}_J\n" + ", ".join(
                _real(J[i, j]) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
                + "\n")
    if rotary:
        return [f"point mass(es) {', '.join(map(repr, rotary))}: rotary inertia written as "
                "ROTARYI with *ROTARY INERTIA (Abaqus); CalculiX reads no ROTARYI"]
    return []


def _springs(w: _Writer) -> list[str]:
    items = [(a.mount.name, [w.node_at(a.node, a.mount.position)],
              np.r_[a.mount.stiffness, a.mount.rotational_stiffness],
              np.r_[a.mount.damping, a.mount.rotational_damping], np.asarray(a.mount.axes),
              np.asarray(a.mount.position, float)) for a in w.model.mounts]
    items += [(s.name, [int(w.gid[n]) for n in s.nodes], s.stiffness, s.damping,
               np.asarray(s.axes), w.model.coords[s.nodes[0]]) for s in w.model.springs]
    abaqus_only = 0
    for k, (name, nodes, k6, c6, axes, where) in enumerate(items):
        if w.calculix and np.any(np.asarray(k6[3:]) != 0):
            raise ModelError(f"{name!r}: its rotational stiffness cannot be written for "
                             "CalculiX 2.20, whose SPRING1/SPRING2 elements act on "
                             "translations only; export --format inp (Abaqus) for this model")
        orient = None if np.array_equal(axes, np.eye(3)) else w.orientation(axes)
        opt = f", ORIENTATION={orient}" if orient else ""
        kind = "1" if len(nodes) == 1 else "2"
        for c in range(6):
            dof = f"{c + 1}" if kind == "1" else f"{c + 1}, {c + 1}"
            if k6[c]:
                elset = f"{label(name)}_S{c + 1}_{k + 1}"
                w.elements(f"SPRING{kind}", elset, [nodes])
                w.out.append(f"*SPRING, ELSET={elset}{opt}\n{dof}\n{_real(k6[c])}\n")
            if not c6[c]:
                continue
            elset = f"{label(name)}_D{c + 1}_{k + 1}"
            if kind == "1" and c < 3:
                w.elements("DASHPOTA", elset, [[nodes[0], w.ground_along(where, axes[c])]])
                w.out.append(f"*DASHPOT, ELSET={elset}\n\n{_real(c6[c])}\n")
            elif w.calculix:
                abaqus_only += 1
            else:
                abaqus_only += 1
                w.elements(f"DASHPOT{kind}", elset, [nodes])
                w.out.append(f"*DASHPOT, ELSET={elset}{opt}\n{dof}\n{_real(c6[c])}\n")
    if abaqus_only and w.calculix:
        return [f"{abaqus_only} damper component(s) (between two nodes or rotational) are "
                "left out: CalculiX reads only DASHPOTA, and its *FREQUENCY step computes "
                "undamped modes"]
    if abaqus_only:
        return [f"{abaqus_only} damper component(s) (between two nodes or rotational) are "
                "written as DASHPOT1/DASHPOT2 (Abaqus); CalculiX reads only DASHPOTA"]
    return []


def _constraints(w: _Writer) -> None:
    ties = [(int(w.gid[k.reference]), w.gid[k.nodes].tolist()) for k in w.model.rigid_links]
    for k, (ref, nodes) in enumerate(ties + w.ties):
        w.out.append(f"*NSET, NSET=RIGID{k + 1}\n" + _rows(nodes, 16))
        w.out.append(f"*RIGID BODY, NSET=RIGID{k + 1}, REF NODE={ref}\n")
    for c in w.model.constraints:
        w.out.append(f"** {c.name}\n")
        for row, dof in enumerate(np.asarray(c.dependent).tolist()):
            terms = [(int(w.gid[dof // 6]), dof % 6 + 1, 1.0)]
            terms += [(int(w.gid[d // 6]), d % 6 + 1, -float(v)) for d, v in
                      zip(np.asarray(c.independent).tolist(), c.coefficients[row]) if v != 0.0]
            flat = [x for t in terms for x in (t[0], t[1], _real(t[2]))]
            w.out.append(f"*EQUATION\n{len(terms)}\n" + _rows(flat, 12))
    if w.grounds:
        w.out.append("*NSET, NSET=DASHPOT_GROUND\n" + _rows(w.grounds, 16)
                     + "*BOUNDARY\nDASHPOT_GROUND, 1, 6\n")
    for s in w.model.supports:
        for node in w.gid[s.nodes].tolist():
            for d in s.dofs:
                w.out.append(f"*BOUNDARY\n{node}, {d + 1}, {d + 1}\n")


#: The dialects of :func:`write_abaqus`.
DIALECTS = ("abaqus", "calculix")


def write_abaqus(model: FEModel, path: str | Path, dialect: str = "abaqus") -> list[str]:
    """Write ``model`` as an Abaqus/CalculiX deck with a ``*FREQUENCY`` step.

    Parameters
    ----------
    model : FEModel
    path : str or Path
    dialect : {"abaqus", "calculix"}
        ``"calculix"``: the cards CalculiX 2.20 reads (beams as ``*BEAM SECTION`` of their
        shape; a model CalculiX cannot take is a :class:`ModelError` naming what and why).

    Returns
    -------
    list of str
        Notes on what the solver will treat differently.
    """
    if dialect not in DIALECTS:
        raise ValueError(f"dialect {dialect!r}: expected one of {DIALECTS}")
    w = _Writer(model, calculix=dialect == "calculix")
    mats = _materials(w)
    notes = _structure(w, mats)
    notes += _masses(w)
    notes += _springs(w)
    _constraints(w)
    nodes = [f"{int(g)}, {_real(x)}, {_real(y)}, {_real(z)}\n" for g, (x, y, z) in
             zip(w.gid.tolist(), model.coords.tolist())]
    nodes += [f"{g}, {_real(p[0])}, {_real(p[1])}, {_real(p[2])}\n" for g, p in w.extra_nodes]
    source = model.source or model.mesh.source
    head = [f"*HEADING\ncabdyn export of {source}; SI units (m, kg, s, N, Pa)\n", "*NODE\n"]
    step = f"*STEP\n*FREQUENCY\n{model.modes.count}\n*END STEP\n"
    write_whole(path, "".join(head + nodes + w.out) + step)
    if model.beams and w.calculix:
        notes.append("beams are written as B32R elements (a node added at each element's "
                     "middle) with a *BEAM SECTION of their shape; CalculiX expands them "
                     "into 3-D bricks")
    elif model.beams:
        notes.append("beams are written as *BEAM GENERAL SECTION (Abaqus); CalculiX reads "
                     "only *BEAM SECTION shapes")
    return notes
