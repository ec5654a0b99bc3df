"""One pass over a regular ASCII Gmsh 2.2 file: its structure checked and its data read.

:func:`cabdyn.fem.mesh.read_mesh` used to read every ASCII ``.msh`` file twice: once
by the structure checks of :mod:`cabdyn.fem.mesh_check` (a Python loop over the
lines) and once by meshio.  :func:`read_gmsh22` reads the whole file once and checks
it with array operations on its bytes; it only takes files it can prove *regular*:

- ``$MeshFormat`` (version 2, 2.0, 2.1 or 2.2, ASCII) first, then an optional
  ``$PhysicalNames``, ``$Nodes`` and ``$Elements``, each once and closed by its
  ``$End`` line, only blank lines between them;
- every node line ``tag x y z`` (four words, the tag a positive integer in digits,
  the coordinates finite numbers), no node tag twice;
- every element line ``tag type ntags tags... nodes...`` of a cell type meshio keeps
  in Gmsh's node order (:data:`TYPES`), the same ``ntags`` (1 or 2) on every line,
  as many nodes as the type has, each a node of ``$Nodes``;
- the counts in the sections' first lines equal to their lines.

Such a file gives exactly what meshio reads from it (the same points, bit for bit,
the same cell blocks, physical tags and names): the checks of
:mod:`cabdyn.fem.mesh_check` all pass on it, and meshio reads nothing that the
tests above leave open.  Any other file (an error, a section cabdyn does not use,
tags of partitions, higher-order cells, a binary file) is declined (``None``):
the caller then checks it line by line and reads it with meshio as before, so
every error names the file, section, line and element as it did.
"""

from __future__ import annotations

import itertools
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Gmsh element type -> (meshio cell type, nodes) for the types read here: those whose
#: node order meshio keeps (``meshio.gmsh.common._gmsh_to_meshio_order`` is the
#: identity for them; a test checks both against meshio).
TYPES: dict[int, tuple[str, int]] = {
    1: ("line", 2), 2: ("triangle", 3), 3: ("quad", 4), 4: ("tetra", 4),
    5: ("hexahedron", 8), 6: ("wedge", 6), 7: ("pyramid", 5), 15: ("vertex", 1),
}
#: Versions of ``$MeshFormat`` that meshio (and :mod:`cabdyn.fem.mesh_check`) read as 2.2.
VERSIONS = (b"2", b"2.0", b"2.1", b"2.2")
#: The sections of a regular file, in order (``PhysicalNames`` may be absent).
SECTIONS = (b"MeshFormat", b"PhysicalNames", b"Nodes", b"Elements")

_HEAD = re.compile(rb"\$(\w+)[ \t\r]*")
_WHITE = np.zeros(256, dtype=bool)
_WHITE[[9, 10, 13, 32]] = True  # tab, newline, carriage return, space
_DIGIT = np.zeros(256, dtype=bool)
_DIGIT[48:58] = True
_NUMBER = _WHITE | _DIGIT
_NUMBER[[43, 45, 46, 69, 101]] = True  # + - . E e


@dataclass(frozen=True)
class RawBlock:
    """One cell block as meshio gives it: ``type`` and ``data`` (node indices)."""

    type: str
    data: np.ndarray


@dataclass(frozen=True)
class RawMesh:
    """What :func:`cabdyn.fem.mesh._from_meshio` reads of a ``meshio.Mesh``."""

    points: np.ndarray
    cells: list[RawBlock]
    cell_data: dict[str, list[np.ndarray]]
    field_data: dict[str, np.ndarray]
    cell_sets: dict = field(default_factory=dict)
    point_sets: dict = field(default_factory=dict)


def read_gmsh22(path: Path) -> tuple[RawMesh, np.ndarray] | None:
    """The mesh and node tags (in file order) of a regular ASCII Gmsh 2.2 file.

    Parameters
    ----------
    path : Path
        A ``.msh`` file.

    Returns
    -------
    (RawMesh, (n_nodes,) int) or None
        ``None`` when the file is not regular (module docstring): read it the other way.
    """
    data = path.read_bytes()
    sections = _sections(data)
    if sections is None:
        return None
    if not _regular_format(sections[b"MeshFormat"]):
        return None
    names = _physical_names(sections.get(b"PhysicalNames"))
    nodes = _nodes(sections[b"Nodes"])
    if names is None or nodes is None:
        return None
    tags, points = nodes
    cells = _elements(sections[b"Elements"], tags)
    if cells is None:
        return None
    blocks, physical = cells
    return RawMesh(points, blocks, {"gmsh:physical": physical}, names), tags


def _heads(data: bytes) -> list[tuple[int, int, bytes]]:
    """``(start, end, name)`` of every line starting with ``$`` (``end`` before its
    newline), ``name`` empty for one that is not a section head."""
    starts = [0] if data.startswith(b"$") else []
    at = data.find(b"\n$")
    while at >= 0:
        starts.append(at + 1)
        at = data.find(b"\n$", at + 1)
    out = []
    for start in starts:
        stop = data.find(b"\n", start)
        stop = len(data) if stop < 0 else stop
        head = _HEAD.fullmatch(data, start, stop)
        out.append((start, stop, head.group(1) if head else b""))
    return out


def _sections(data: bytes) -> dict[bytes, bytes] | None:
    """The body of each section (between its head and ``$End`` lines), in the order of
    :data:`SECTIONS`; ``None`` for anything else between, before or after them."""
    heads = _heads(data)
    if len(heads) % 2 or not heads or heads[0][0] != 0:
        return None
    out: dict[bytes, bytes] = {}
    end = 0
    for (start, stop, name), (tail, tail_stop, closing) in zip(heads[::2], heads[1::2]):
        if not name or closing != b"End" + name or name in out or data[end:start].strip():
            return None
        out[name] = data[stop + 1:tail]
        end = tail_stop
    order = tuple(s for s in SECTIONS if s in out)
    if data[end:].strip() or tuple(out) != order or order[0] != b"MeshFormat" \
            or order[-2:] != (b"Nodes", b"Elements"):
        return None
    return out


def _regular_format(body: bytes) -> bool:
    words = body.split()
    return (body.count(b"\n") == 1 and len(words) == 3 and words[0] in VERSIONS
            and words[1] == b"0" and words[2].isdigit())


def _count_and_rest(body: bytes) -> tuple[int, bytes] | None:
    """The count of a section's first line and the lines after it."""
    first, _, rest = body.partition(b"\n")
    first = first.strip()
    if not first.isdigit():
        return None
    return int(first), rest


def _physical_names(body: bytes | None) -> dict[str, np.ndarray] | None:
    """``name -> [tag, dim]`` as meshio makes them (``shlex`` words)."""
    if body is None:
        return {}
    head = _count_and_rest(body)
    if head is None:
        return None
    count, rest = head
    try:
        lines = rest.decode().split("\n")  # meshio reads lines as they end in b"\n"
        if len(lines) != count + 1 or lines[-1]:
            return None
        lines = lines[:-1]
        names = {}
        for line in lines:
            words = shlex.split(line)
            if len(words) < 3:
                return None
            names[words[2]] = np.array(words[1::-1], dtype=int)
    except (ValueError, OverflowError):  # not UTF-8, an unclosed quote, a bad number
        return None
    return names


@dataclass(frozen=True)
class _Words:
    """The words of ``lines`` newline-ended lines of bytes ``code``.

    ``starts``, ``ends`` (positions, ``(w,)``), ``counts`` (words per line, ``(lines,)``)
    and ``first`` (index of each line's first word, ``(lines,)``)."""

    starts: np.ndarray
    ends: np.ndarray
    counts: np.ndarray
    first: np.ndarray


def _words(body: bytes, lines: int) -> _Words | None:
    """The words of ``body``; ``None`` unless it is exactly ``lines`` newline-ended lines."""
    if lines == 0 or body.count(b"\n") != lines or not body.endswith(b"\n"):
        return None
    code = np.frombuffer(body, dtype=np.uint8)
    white = _WHITE[code]
    start = ~white
    start[1:] &= white[:-1]
    end = ~white
    end[:-1] &= white[1:]  # the body ends with a newline: every word ends before it
    starts, ends = np.flatnonzero(start), np.flatnonzero(end) + 1
    upto = np.searchsorted(starts, np.flatnonzero(code == 10))  # words before each line end
    first = np.concatenate([[0], upto[:-1]])
    counts = upto - first
    return _Words(starts, ends, counts, first)


def _nodes(body: bytes) -> tuple[np.ndarray, np.ndarray] | None:
    """Node tags ``(n,)`` int and coordinates ``(n, 3)`` float of a regular ``$Nodes``."""
    head = _count_and_rest(body)
    if head is None:
        return None
    n, rest = head
    code = np.frombuffer(rest, dtype=np.uint8)
    if not _NUMBER[code].all():
        return None  # "nan", "inf" and other words: left to the checks and meshio
    words = _words(rest, n)
    if words is None or not np.all(words.counts == 4):
        return None
    # the tag, every line's first word, in digits only (as the line checks want it)
    other = np.flatnonzero(~(_DIGIT[code] | _WHITE[code]))  # signs, points, exponents
    at = np.searchsorted(other, words.starts[0::4])
    if np.any(np.append(other, code.size)[at] < words.ends[0::4]):
        return None
    values = np.fromstring(rest, sep=" ")  # as meshio's np.fromfile(f, sep=" ")
    if values.size != 4 * n:
        return None
    values = values.reshape(n, 4)
    tags = values[:, 0]
    if tags.min() < 1 or tags.max() >= 2**31 - 1:
        return None
    tags = tags.astype(np.int64)
    if np.unique(tags).size != n:
        return None
    points = values[:, 1:]
    if not np.isfinite(points).all():
        return None
    return tags, points


def _elements(body: bytes, node_tags: np.ndarray
              ) -> tuple[list[RawBlock], list[np.ndarray]] | None:
    """meshio's cell blocks (runs of cells of one type) and their physical tags."""
    head = _count_and_rest(body)
    if head is None:
        return None
    m, rest = head
    code = np.frombuffer(rest, dtype=np.uint8)
    if not (_DIGIT[code] | _WHITE[code]).all():
        return None
    words = _words(rest, m)
    if words is None or words.counts.min() < 3 or (words.ends - words.starts).max() > 9:
        return None  # at most 9 digits: every number fits meshio's int32 arrays
    counts, first = words.counts, words.first
    ints = np.fromstring(rest, dtype=np.int64, sep=" ")
    if ints.size != counts.sum():
        return None
    kind, ntags = ints[first + 1], ints[first + 2]
    if ntags[0] not in (1, 2) or not np.all(ntags == ntags[0]) or kind.max() > max(TYPES):
        return None
    size = np.zeros(max(TYPES) + 1, dtype=np.int64)
    for number, (_, k) in TYPES.items():
        size[number] = k
    if not (size[kind].all() and np.all(counts == 3 + ntags + size[kind])):
        return None
    order = np.argsort(node_tags, kind="stable")
    ascending = node_tags[order]
    bounds = np.concatenate([[0], np.flatnonzero(np.diff(kind)) + 1, [m]])
    t = int(ntags[0])
    blocks, physical = [], []
    for a, b in itertools.pairwise(bounds):
        width = int(counts[a])
        rows = ints[first[a]:first[a] + (b - a) * width].reshape(b - a, width)
        conn = rows[:, 3 + t:]
        at = np.minimum(np.searchsorted(ascending, conn), ascending.size - 1)
        if not np.array_equal(ascending[at], conn):
            return None  # a node that $Nodes does not define
        blocks.append(RawBlock(TYPES[int(kind[a])][0], order[at].astype(np.int32)))
        physical.append(rows[:, 3].astype(np.int32))
    return blocks, physical
