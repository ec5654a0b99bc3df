"""Structure checks of ASCII Gmsh (``.msh``) and Abaqus (``.inp``) files before meshio.

meshio reads these formats quickly but trusts them: an element that refers to a
node the file does not define becomes a raw index error (or a silent ``-1``),
a truncated section an ``IndexError``, an Abaqus ``*ELSET`` member that no
``*ELEMENT`` defines is dropped, and a second ``*NODE`` block replaces the
first.  These scanners read the files' own numbering and say which file, which
section, which element or node and what was expected.  They also return the
file's node numbers in file order (the order of meshio's points), so model files
may name nodes as the mesh generator shows them.

Binary ``.msh`` files are left to meshio (their structure is checked there).  A
regular ASCII Gmsh 2.2 file is read and checked in one pass by
:mod:`cabdyn.fem.mesh_gmsh` instead; these scans run on every file it declines.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from cabdyn.core.errors import ModelError

#: Gmsh element type number -> (name, nodes) for the types cabdyn names in messages.
GMSH_TYPES: dict[int, tuple[str, int]] = {
    1: ("line", 2), 2: ("triangle", 3), 3: ("quad", 4), 4: ("tetra", 4),
    5: ("hexahedron", 8), 6: ("wedge", 6), 7: ("pyramid", 5), 8: ("line3", 3),
    9: ("triangle6", 6), 10: ("quad9", 9), 11: ("tetra10", 10), 15: ("vertex", 1),
    16: ("quad8", 8), 17: ("hexahedron20", 20),
}


def scan_mesh_file(path: Path) -> np.ndarray | None:
    """Check an ASCII ``.msh`` or ``.inp`` file; its node numbers in file order.

    Parameters
    ----------
    path : Path

    Returns
    -------
    (n_nodes,) int or None
        The node numbers (Gmsh node tags, Abaqus node ids) in file order;
        ``None`` for other formats and binary ``.msh`` files.

    Raises
    ------
    ModelError
        Naming the file, the section (or line) and what was expected.
    """
    suffix = path.suffix.lower()
    if suffix == ".msh":
        return _GmshScan(path).run()
    if suffix == ".inp":
        return _scan_abaqus(path)
    return None


# -- Gmsh ---------------------------------------------------------------------
class _GmshScan:
    """One pass over the sections of an ASCII ``.msh`` file (versions 2.2 and 4.x)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.lines = path.read_text(errors="replace").splitlines()
        self.i = 0
        self.version = 0.0

    def fail(self, section: str, message: str) -> ModelError:
        return ModelError(f"{self.path}: ${section}: {message}")

    def run(self) -> np.ndarray | None:
        node_tags: np.ndarray | None = None
        elements: list[tuple[int, int, list[int], int]] = []
        while self.i < len(self.lines):
            head = self.lines[self.i].strip()
            self.i += 1
            if not head.startswith("$") or head.startswith("$End"):
                continue
            section = head[1:]
            if section == "MeshFormat":
                words = self.next_words(section, "'version file-type data-size'")
                if len(words) < 2 or words[1] != "0":
                    return None                      # binary: meshio checks its structure
                self.version = float(words[0])
            elif section == "Nodes":
                node_tags = self.nodes()
            elif section == "Elements":
                elements = self.elements()
            else:
                continue
            self.expect_end(section)
        if node_tags is None:
            return None if self.version == 0.0 else self._no_nodes()
        self.check_references(node_tags, elements)
        return node_tags

    def _no_nodes(self) -> None:
        raise ModelError(f"{self.path}: no $Nodes section; expected $Nodes ... $EndNodes")

    # -- reading ----------------------------------------------------------------
    def next_words(self, section: str, expected: str, done: str = "") -> list[str]:
        """The next line's words; the end of the file or of the section is an error."""
        if self.i >= len(self.lines) or self.lines[self.i].startswith("$"):
            found = ("the file ends" if self.i >= len(self.lines)
                     else f"found {self.lines[self.i].strip()!r}")
            raise self.fail(section, f"{found}{done}; expected {expected} (a truncated file?)")
        self.i += 1
        return self.lines[self.i - 1].split()

    def integers(self, section: str, expected: str, count: int = 0, done: str = "") -> list[int]:
        words = self.next_words(section, expected, done)
        try:
            values = [int(w) for w in words]
        except ValueError:
            raise self.fail(section, f"line {self.i}: expected {expected}, found "
                                     f"{self.lines[self.i - 1].strip()!r}") from None
        if len(values) < count:
            raise self.fail(section, f"line {self.i}: expected {expected}, found "
                                     f"{self.lines[self.i - 1].strip()!r}")
        return values

    def expect_end(self, section: str) -> None:
        line = self.lines[self.i].strip() if self.i < len(self.lines) else None
        if line != f"$End{section}":
            found = "the file ends" if line is None else f"found {line!r}"
            raise self.fail(section, f"{found}; expected $End{section} (a truncated file or a "
                                     "wrong count in the section's header?)")
        self.i += 1

    def nodes(self) -> np.ndarray:
        if self.version < 4.0:
            (n,) = self.integers("Nodes", "the number of nodes", 1)[:1]
            return np.array([self._node_line(k, n) for k in range(n)], dtype=int)
        blocks, total = self.integers("Nodes", "'numEntityBlocks numNodes minTag maxTag'", 2)[:2]
        tags: list[int] = []
        for _ in range(blocks):
            count = self.integers("Nodes", "an entity block header 'dim tag parametric "
                                  "numNodes'", 4, self._done(len(tags), total, "nodes"))[3]
            for _ in range(count):
                tags.append(self.integers("Nodes", "a node tag", 1,
                                          self._done(len(tags), total, "nodes"))[0])
            for k in range(count):
                words = self.next_words("Nodes", "'x y z'", self._done(len(tags) - count + k,
                                                                      total, "node coordinates"))
                if len(words) < 3:
                    raise self.fail("Nodes", f"line {self.i}: expected 'x y z', found "
                                             f"{self.lines[self.i - 1].strip()!r}")
        return np.array(tags, dtype=int)

    def _node_line(self, k: int, n: int) -> int:
        values = self.next_words("Nodes", "'tag x y z'", self._done(k, n, "nodes"))
        if len(values) < 4 or not values[0].isdigit():
            raise self.fail("Nodes", f"line {self.i}: expected 'tag x y z', found "
                                     f"{self.lines[self.i - 1].strip()!r}")
        return int(values[0])

    @staticmethod
    def _done(k: int, n: int, what: str) -> str:
        return f" after {k} of {n} {what}"

    def elements(self) -> list[tuple[int, int, list[int], int]]:
        """``(tag, type, node tags, line)`` of every element."""
        out = []
        if self.version < 4.0:
            (n,) = self.integers("Elements", "the number of elements", 1)[:1]
            for _ in range(n):
                v = self.integers("Elements", "'tag type ntags tags... nodes...'", 3,
                                  self._done(len(out), n, "elements"))
                out.append((v[0], v[1], v[3 + v[2]:], self.i))
            return out
        blocks, total = self.integers("Elements", "'numEntityBlocks numElements minTag "
                                      "maxTag'", 2)[:2]
        for _ in range(blocks):
            head = self.integers("Elements", "an entity block header 'dim tag type "
                                 "numElements'", 4, self._done(len(out), total, "elements"))
            for _ in range(head[3]):
                v = self.integers("Elements", "'tag node tags...'", 1,
                                  self._done(len(out), total, "elements"))
                out.append((v[0], head[2], v[1:], self.i))
        return out

    def check_references(self, node_tags: np.ndarray,
                         elements: list[tuple[int, int, list[int], int]]) -> None:
        known = set(node_tags.tolist())
        for tag, kind, nodes, line in elements:
            name, needed = GMSH_TYPES.get(kind, (f"type {kind}", len(nodes)))
            if len(nodes) != needed:
                raise self.fail("Elements", f"line {line}: element {tag} ({name}) has "
                                            f"{len(nodes)} node(s); expected {needed}")
            missing = [n for n in nodes if n not in known]
            if missing:
                raise ModelError(f"{self.path}: element {tag} ({name}) refers to node "
                                 f"{missing[0]}, which $Nodes does not define")


# -- Abaqus -------------------------------------------------------------------
def _keyword_blocks(path: Path) -> Iterator[tuple[int, str, dict[str, str], list[tuple[int, str]]]]:
    """``(line number, KEYWORD, options, data lines)`` of each keyword of an ``.inp`` file."""
    current = None
    with path.open(errors="replace") as fh:
        for number, line in enumerate(fh, 1):
            text = line.strip()
            if not text or text.startswith("**"):
                continue
            if text.startswith("*"):
                if current is not None:
                    yield current
                words = text.split(",")
                options = {}
                for item in words[1:]:
                    key, _, value = item.partition("=")
                    options[key.strip().upper()] = value.strip()
                current = (number, words[0].strip().upper(), options, [])
            elif current is not None:
                current[3].append((number, text))
    if current is not None:
        yield current


def _scan_abaqus(path: Path) -> np.ndarray:
    """Nodes, elements and sets of an ``.inp`` file: each reference must be defined."""
    node_ids: list[int] = []
    element_ids: set[int] = set()
    refs: list[tuple[int, int, int]] = []          # (line, element, node)
    sets: list[tuple[str, str, int, list[int]]] = []
    seen: dict[str, int] = {}
    node_block = None
    for number, keyword, options, data in _keyword_blocks(path):
        if keyword == "*NODE":
            if node_block is not None:
                raise ModelError(f"{path}: line {number}: a second *NODE block (the first on "
                                 f"line {node_block}); expected all nodes in one *NODE block")
            node_block = number
            node_ids = [_ints(path, n, t, "*NODE", "'id, x, y, z'", first=True)[0]
                        for n, t in data]
        elif keyword == "*ELEMENT":
            refs += _element_refs(path, data, element_ids)
        elif keyword in ("*ELSET", "*NSET"):
            name = options.get(keyword[1:])
            if name is None:
                continue
            key = f"{keyword[1:]} {name}"
            if key in seen:
                raise ModelError(f"{path}: line {number}: {key} is defined again (first on line "
                                 f"{seen[key]}); merge the definitions into one")
            seen[key] = number
            sets.append((keyword, name, number, _set_members(path, data, options, keyword)))
    _check_abaqus_refs(path, set(node_ids), element_ids, refs, sets)
    return np.array(node_ids, dtype=int)


def _ints(path: Path, number: int, text: str, where: str, expected: str,
          first: bool = False) -> list[int]:
    """The integers of a comma-separated data line (only its first word if ``first``)."""
    words = [w.strip() for w in text.split(",") if w.strip()]
    try:
        return [int(w) for w in (words[:1] if first else words)] or [int("")]
    except ValueError:
        raise ModelError(f"{path}: line {number} ({where}): expected {expected}, found "
                         f"{text!r}") from None


def _element_refs(path: Path, data: list[tuple[int, str]],
                  element_ids: set[int]) -> list[tuple[int, int, int]]:
    """``(line, element id, node id)`` of every node reference (continuation lines joined)."""
    refs, pending, start = [], [], 0
    for number, text in data:
        if not pending:
            start = number
        pending += _ints(path, number, text, "*ELEMENT", "'id, node, node, ...'")
        if text.endswith(","):
            continue
        element_ids.add(pending[0])
        refs += [(start, pending[0], n) for n in pending[1:]]
        pending = []
    return refs


def _set_members(path: Path, data: list[tuple[int, str]], options: dict[str, str],
                 keyword: str) -> list[int]:
    """The numbers a set lists (``GENERATE`` expanded); names of other sets are skipped."""
    values: list[int] = []
    for number, text in data:
        words = [w.strip() for w in text.split(",") if w.strip()]
        if words and not words[0].lstrip("-").isdigit():
            continue                                       # a set name: meshio resolves it
        values += _ints(path, number, text, keyword, "numbers")
    if "GENERATE" in options and values:
        if len(values) != 3 or values[2] <= 0:
            raise ModelError(f"{path}: {keyword} {options[keyword[1:]]}, GENERATE: expected "
                             f"'first, last, step' (step > 0), found {values}")
        values = list(range(values[0], values[1] + 1, values[2]))
    return values


def _check_abaqus_refs(path: Path, nodes: set[int], elements: set[int],
                       refs: list[tuple[int, int, int]],
                       sets: list[tuple[str, str, int, list[int]]]) -> None:
    for line, element, node in refs:
        if node not in nodes:
            raise ModelError(f"{path}: line {line}: element {element} refers to node {node}, "
                             "which *NODE does not define")
    for keyword, name, line, members in sets:
        known, what = (elements, "element") if keyword == "*ELSET" else (nodes, "node")
        missing = [m for m in members if m not in known]
        if missing:
            more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
            raise ModelError(f"{path}: line {line}: {keyword} {name} lists {what} {missing[0]}"
                             f"{more}, which no {'*ELEMENT' if what == 'element' else '*NODE'} "
                             "defines")
