"""Reading a mesh with its named sets (any meshio format).

Cells of every block are numbered globally in block order (block 0 first), so a
cell is named by one integer, its *cell index*.  Named sets come from:

- Gmsh physical groups: ``field_data[name] = [tag, dim]`` together with the cell
  data ``"gmsh:physical"`` (both ``.msh`` 2.2 and 4.1);
- meshio ``cell_sets`` (Abaqus ``*ELSET``, Gmsh 4.1, ...) and ``point_sets``
  (Abaqus ``*NSET``).

Nodes referenced by no cell (geometry points left by some mesh generators) are
removed and their number kept in :attr:`Mesh.dropped_nodes`.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.fem.mesh_check import scan_mesh_file
from cabdyn.fem.mesh_gmsh import read_gmsh22

#: Topological dimension of the meshio cell types cabdyn knows by name.
CELL_DIM: dict[str, int] = {
    "vertex": 0, "line": 1, "line3": 1, "triangle": 2, "triangle6": 2, "quad": 2, "quad8": 2,
    "quad9": 2, "tetra": 3, "tetra10": 3, "hexahedron": 3, "hexahedron20": 3, "wedge": 3,
    "pyramid": 3,
}


@dataclass(frozen=True)
class CellBlock:
    """Cells of one type.

    Attributes
    ----------
    type : str
        meshio cell type (``"quad"``, ``"triangle"``, ``"line"``, ``"vertex"``, ...).
    conn : (n, k) int
        Node indices of each cell.
    first : int
        Global cell index of the block's first cell.
    """

    type: str
    conn: np.ndarray
    first: int

    @property
    def indices(self) -> np.ndarray:
        """Global cell indices of the block, (n,) int."""
        return np.arange(self.first, self.first + len(self.conn))


@dataclass(frozen=True)
class Mesh:
    """A mesh with named cell and node sets.

    Attributes
    ----------
    points : (n_nodes, 3) float [m]
        Node coordinates (2D meshes are padded with z = 0).
    blocks : tuple of CellBlock
        The cells, block by block; global cell indices run over the blocks in order.
    cell_sets : dict of str to (m,) int
        Global cell indices of each named cell set (sorted).
    node_sets : dict of str to (m,) int
        Node indices of each named node set (sorted).
    source : str
        The mesh file name, used in messages.
    dropped_nodes : int
        Nodes of the file referenced by no cell (removed).
    node_ids : (n_nodes,) int or None
        The file's number of each node (Gmsh node tag, Abaqus node id; for other
        formats the 1-based position in the file); ``None``: 1-based file order.
    """

    points: np.ndarray
    blocks: tuple[CellBlock, ...]
    cell_sets: dict[str, np.ndarray] = field(default_factory=dict)
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = ""
    dropped_nodes: int = 0
    node_ids: np.ndarray | None = None

    @property
    def n_cells(self) -> int:
        """Total number of cells over all blocks."""
        return sum(len(b.conn) for b in self.blocks)

    @property
    def set_names(self) -> list[str]:
        """Every set name, cell sets and node sets."""
        return sorted(set(self.cell_sets) | set(self.node_sets))

    def cell_types(self) -> np.ndarray:
        """The block type of every cell, (n_cells,) object array of str."""
        return np.concatenate(
            [np.full(len(b.conn), b.type, dtype=object) for b in self.blocks]
            or [np.empty(0, dtype=object)]
        )

    def cells_of(self, indices: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Split global cell ``indices`` by block type.

        Returns
        -------
        dict of type to (cell indices (m,), connectivity (m, k))
        """
        out: dict[str, tuple[list, list]] = {}
        indices = np.asarray(indices, dtype=int)
        for b in self.blocks:
            local = indices[(indices >= b.first) & (indices < b.first + len(b.conn))] - b.first
            if len(local):
                ids, conns = out.setdefault(b.type, ([], []))
                ids.append(local + b.first)
                conns.append(b.conn[local])
        return {t: (np.concatenate(i), np.concatenate(c)) for t, (i, c) in out.items()}

    def node_index(self, number: int) -> int | None:
        """The node with file number ``number`` (see :attr:`node_ids`), or ``None``."""
        ids = np.arange(1, len(self.points) + 1) if self.node_ids is None else self.node_ids
        found = np.flatnonzero(ids == number)
        return int(found[0]) if len(found) else None

    def set_nodes(self, name: str) -> np.ndarray:
        """Sorted node indices of set ``name`` (cells' nodes for a cell set)."""
        nodes = []
        if name in self.node_sets:
            nodes.append(self.node_sets[name])
        if name in self.cell_sets:
            nodes.extend(c.ravel() for _, c in self.cells_of(self.cell_sets[name]).values())
        if not nodes:
            raise KeyError(name)
        return np.unique(np.concatenate(nodes)).astype(int)


def read_mesh(path: str | Path) -> Mesh:
    """Read a mesh file with meshio and collect its named sets.

    Parameters
    ----------
    path : str or Path
        Any meshio-readable file (``.msh``, ``.inp``, ``.vtu``, ...).

    Raises
    ------
    ModelError
        The file is missing, cannot be read (meshio's own errors and its
        ``sys.exit`` are caught) or holds no cells.

    Notes
    -----
    A regular ASCII Gmsh 2.2 file (what cabdyn writes) is read and checked in one
    pass (:func:`cabdyn.fem.mesh_gmsh.read_gmsh22`); any other file is checked line
    by line (:mod:`cabdyn.fem.mesh_check`) and then read by meshio, so an error
    names the file, the section, the line and the element.
    """
    path = Path(path)
    if not path.is_file():
        what = "is a directory, expected a mesh file" if path.is_dir() else "mesh file not found"
        raise ModelError(f"{path}: {what} (looked for {path.resolve()})")
    if path.stat().st_size == 0:
        raise ModelError(f"{path}: the mesh file is empty (no nodes, no cells)")
    if path.suffix.lower() == ".msh":
        once = read_gmsh22(path)
        if once is not None:
            raw, node_ids = once
            return _from_meshio(raw, str(path), node_ids)
    return _read_checked(path)


def _read_checked(path: Path) -> Mesh:
    """The file's structure checked line by line (:mod:`cabdyn.fem.mesh_check`), then
    read by meshio: every format meshio reads, and every file :func:`read_gmsh22`
    declines."""
    import meshio

    node_ids = scan_mesh_file(path)
    chatter = io.StringIO()
    try:
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            raw = meshio.read(path)
    except (SystemExit, Exception) as exc:  # meshio exits or raises anything on bad input
        detail = chatter.getvalue() if isinstance(exc, SystemExit) else f"{exc}"
        detail = " ".join(detail.replace("Error:", "").split())[:300] or type(exc).__name__
        raise ModelError(f"{path}: cannot read the mesh file (meshio, reading it as "
                         f"{path.suffix or 'a file without suffix'}: {detail})") from None
    return _from_meshio(raw, str(path), node_ids)


def _from_meshio(raw, source: str, node_ids: np.ndarray | None = None) -> Mesh:
    points = np.asarray(raw.points, dtype=float)
    if len(points) == 0:
        raise ModelError(f"{source}: the mesh has no nodes")
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ModelError(f"{source}: expected nodes with 2 or 3 coordinates, found {points.shape}")
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
    if len(bad):
        more = f" ({len(bad) - 1} more node(s) alike)" if len(bad) > 1 else ""
        raise ModelError(f"{source}: node {bad[0]} (0-based, in file order) has coordinates "
                         f"{points[bad[0]].tolist()}; expected finite numbers{more}")
    blocks, first = [], 0
    for cb in raw.cells:
        conn = np.asarray(cb.data, dtype=int).reshape(len(cb.data), -1)
        blocks.append(CellBlock(cb.type, conn, first))
        first += len(conn)
    if first == 0:
        raise ModelError(f"{source}: the mesh has no cells")
    cell_sets = _gmsh_physical_sets(raw, blocks)
    for name, per_block in (raw.cell_sets or {}).items():
        if name.startswith("gmsh:"):
            continue
        ids = [np.asarray(ix, dtype=int) + b.first
               for ix, b in zip(per_block, blocks) if ix is not None and len(ix)]
        merged = np.concatenate(ids) if ids else np.empty(0, dtype=int)
        cell_sets[name] = np.union1d(cell_sets.get(name, np.empty(0, dtype=int)), merged)
    node_sets = {k: np.unique(np.asarray(v, dtype=int)) for k, v in (raw.point_sets or {}).items()}
    if node_ids is None or len(node_ids) != len(points):
        node_ids = np.arange(1, len(points) + 1)
    _check_duplicate_cells(blocks, cell_sets, source, node_ids)
    return _compact(points, blocks, cell_sets, node_sets, source, node_ids)


def _gmsh_physical_sets(raw, blocks: list[CellBlock]) -> dict[str, np.ndarray]:
    tags = raw.cell_data.get("gmsh:physical")
    if tags is None or not raw.field_data:
        return {}
    sets: dict[str, np.ndarray] = {}
    for name, value in raw.field_data.items():
        value = np.asarray(value).ravel()
        if len(value) != 2:
            continue
        tag, dim = int(value[0]), int(value[1])
        ids = [b.indices[np.asarray(t).ravel() == tag]
               for b, t in zip(blocks, tags) if CELL_DIM.get(b.type, -1) == dim]
        sets[name] = np.concatenate(ids) if ids else np.empty(0, dtype=int)
    return sets


def _check_duplicate_cells(blocks: list[CellBlock], cell_sets: dict[str, np.ndarray],
                           source: str, node_ids: np.ndarray) -> None:
    """Two cells of one type on the same nodes in the same sets count twice: an error.

    Twins in different sets are kept (Gmsh 2.2 writes an element once per physical
    group it belongs to); vertex cells carry nothing and are not checked.
    """
    for kind in dict.fromkeys(b.type for b in blocks if CELL_DIM.get(b.type, 1) > 0):
        same = [b for b in blocks if b.type == kind]
        conn = np.concatenate([b.conn for b in same])
        ids = np.concatenate([b.indices for b in same])
        _, inv, counts = np.unique(np.sort(conn, axis=1), axis=0, return_inverse=True,
                                   return_counts=True)
        inv = inv.ravel()
        seen: dict[tuple, int] = {}
        for k in np.flatnonzero(counts[inv] > 1):
            sets = tuple(n for n, members in cell_sets.items() if ids[k] in members)
            first = seen.setdefault((inv[k], sets), int(ids[k]))
            if first != ids[k]:
                numbers = ", ".join(str(n) for n in node_ids[conn[k]])
                where = f"set(s) {', '.join(repr(n) for n in sets)}" if sets else "no set"
                raise ModelError(f"{source}: cells {first} and {ids[k]} ({kind}) have the same "
                                 f"nodes (file numbers {numbers}) and both are in {where}; "
                                 "expected each element once (its mass and stiffness would "
                                 "count twice)")


def _compact(points, blocks, cell_sets, node_sets, source, node_ids=None) -> Mesh:
    used = np.zeros(len(points), dtype=bool)
    for b in blocks:
        bad = np.flatnonzero(((b.conn < 0) | (b.conn >= len(points))).any(axis=1))
        if len(bad):
            raise ModelError(f"{source}: {b.type} cell {b.first + bad[0]} refers to a node "
                             "that the file does not define")
        used[b.conn.ravel()] = True
    for name, nodes in node_sets.items():
        if nodes.size and (nodes.min() < 0 or nodes.max() >= len(points)):
            raise ModelError(f"{source}: node set {name!r} refers to nodes that do not exist")
    new = np.cumsum(used) - 1
    blocks = tuple(CellBlock(b.type, new[b.conn], b.first) for b in blocks)
    node_sets = {k: new[v[used[v]]] for k, v in node_sets.items()}
    ids = np.arange(1, len(points) + 1) if node_ids is None else np.asarray(node_ids)
    return Mesh(points[used], blocks, dict(sorted(cell_sets.items())), node_sets, source,
                int((~used).sum()), ids[used])
