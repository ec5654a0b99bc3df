"""A regular ASCII Gmsh 2.2 file read once (cabdyn.fem.mesh_gmsh), as the checks and meshio
read it; every other file declined, to be checked line by line and read by meshio."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cabdyn.fem.mesh import _read_checked, read_mesh
from cabdyn.fem.mesh_gmsh import TYPES, read_gmsh22

ROOT = Path(__file__).parents[2]
#   nodes 1..6 on a 2 x 1 grid of 1 m squares, quads 5 and 6 in group 1 "panel", line 7 in 2
NODES = ["1 0 0 0", "2 1 0 0", "3 2 0 0", "4 0 1 0", "5 1 1 0", "6 2 1 0"]
ELEMENTS = ["5 3 2 1 1 1 2 5 4", "6 3 2 1 1 2 3 6 5", "7 1 2 2 2 1 2"]
NAMES = ['2 1 "panel"', '1 2 "edge one"']


def _msh(nodes=NODES, elements=ELEMENTS, names=NAMES, version="2.2", newline="\n"):
    text = ["$MeshFormat", f"{version} 0 8", "$EndMeshFormat"]
    if names is not None:
        text += ["$PhysicalNames", str(len(names)), *names, "$EndPhysicalNames"]
    text += ["$Nodes", str(len(nodes)), *nodes, "$EndNodes",
             "$Elements", str(len(elements)), *elements, "$EndElements"]
    return newline.join(text) + newline


def _same(a, b) -> None:
    """Two meshes equal bit for bit (coordinates, cells, sets, node numbers)."""
    assert a.points.tobytes() == b.points.tobytes()
    assert [(x.type, x.first) for x in a.blocks] == [(y.type, y.first) for y in b.blocks]
    for x, y in zip(a.blocks, b.blocks, strict=True):
        np.testing.assert_array_equal(x.conn, y.conn)
    assert list(a.cell_sets) == list(b.cell_sets) and list(a.node_sets) == list(b.node_sets)
    for name in a.cell_sets:
        np.testing.assert_array_equal(a.cell_sets[name], b.cell_sets[name])
    np.testing.assert_array_equal(a.node_ids, b.node_ids)
    assert (a.source, a.dropped_nodes) == (b.source, b.dropped_nodes)


def test_types_are_those_meshio_keeps_in_gmsh_order():
    from meshio._common import num_nodes_per_cell
    from meshio.gmsh.common import _gmsh_to_meshio_order, _gmsh_to_meshio_type

    for number, (name, nodes) in TYPES.items():
        assert _gmsh_to_meshio_type[number] == name and num_nodes_per_cell[name] == nodes
        order = np.arange(2 * nodes).reshape(2, nodes)
        np.testing.assert_array_equal(_gmsh_to_meshio_order(name, order), order)


REGULAR = {
    "plain": _msh(),
    "sparse node tags": _msh(nodes=[f"{10 * int(n[0])}{n[1:]}" for n in NODES],
                             elements=["5 3 2 1 1 10 20 50 40", "6 3 2 1 1 20 30 60 50"]),
    "blocks of one type apart": _msh(elements=[ELEMENTS[0], ELEMENTS[2], ELEMENTS[1]]),
    "one tag per element": _msh(elements=["5 3 1 1 1 2 5 4", "6 3 1 1 2 3 6 5"]),
    "no names": _msh(names=None),
    "CRLF, tabs, blank lines": _msh(nodes=[n.replace(" ", "\t ") + " " for n in NODES],
                                    newline="\r\n").replace("$EndNodes\r\n", "$EndNodes\r\n\r\n"),
    "version 2": _msh(version="2"),
    "floats as gmsh writes them": _msh(nodes=["1 0 0 0", "2 1.0000000000000002 0 0",
                                              "3 2e0 -0 0", "4 0 1 1e-300",
                                              "5 1 1 0.1", "6 2 1 -1.2345678901234567E+2"]),
}


@pytest.mark.parametrize("name", REGULAR)
def test_regular_file_read_once_as_meshio_reads_it(tmp_path, name):
    path = tmp_path / "cab.msh"
    path.write_bytes(REGULAR[name].encode())
    assert read_gmsh22(path) is not None
    _same(read_mesh(path), _read_checked(path))


@pytest.mark.parametrize("path", [ROOT / "meshes" / "br400" / "cab.msh",
                                  Path(__file__).parent / "data" / "plate_groups_v22.msh"])
def test_shipped_files_read_once_as_before(path):
    assert read_gmsh22(path) is not None
    _same(read_mesh(path), _read_checked(path))


def test_a_regular_file_is_read_without_the_line_checks_and_meshio(tmp_path, monkeypatch):
    import meshio

    import cabdyn.fem.mesh as mesh

    def refused(*args):
        raise AssertionError("read a second time")

    monkeypatch.setattr(mesh, "scan_mesh_file", refused)
    monkeypatch.setattr(meshio, "read", refused)
    path = tmp_path / "cab.msh"
    path.write_text(_msh())
    got = read_mesh(path)
    np.testing.assert_array_equal(got.cell_sets["panel"], [0, 1])
    np.testing.assert_array_equal(got.cell_sets["edge one"], [2])


DECLINED = {
    # errors: the line checks name them (tests/fem/test_mesh.py)
    "undefined node": _msh(elements=["5 3 2 1 1 1 2 5 4", "6 3 2 1 1 2 3 7 5"]),
    "node beyond every tag": _msh(elements=["5 3 2 1 1 1 2 5 999"]),
    "too few nodes": _msh(elements=["5 3 2 1 1 1 2 5"]),
    "count above the lines": _msh().replace("$Elements\n3\n", "$Elements\n4\n"),
    "count below the lines": _msh().replace("$Nodes\n6\n", "$Nodes\n5\n"),
    "truncated": _msh()[:_msh().index("$EndElements")],
    "coordinate nan": _msh(nodes=[*NODES[:5], "6 2 nan 0"]),
    "tag not in digits": _msh(nodes=[*NODES[:5], "6e0 2 1 0"]),
    "tag 1e2": _msh(nodes=[*NODES[:5], "1e2 2 1 0"],
                    elements=["5 3 2 1 1 1 2 5 4", "6 3 2 1 1 2 3 100 5"]),
    "node twice": _msh(nodes=[*NODES, "6 3 3 0"]),
    "three coordinates missing": _msh(nodes=[*NODES[:5], "6"]),
    "five words": _msh(nodes=[*NODES[:5], "6 2 1 0 7"]),
    "unknown type": _msh(elements=["5 99 2 1 1 1 2 5 4"]),
    "junk between sections": _msh().replace("$EndNodes\n", "$EndNodes\njunk\n"),
    "negative tag": _msh(elements=["5 3 2 -1 1 1 2 5 4"]),
    # not errors, only not read here: checked line by line and read by meshio
    "comments": "$Comments\nmade by hand\n$EndComments\n" + _msh(),
    "partition tags": _msh(elements=["5 3 3 1 1 1 1 2 5 4", "6 3 3 1 1 1 2 3 6 5"]),
    "tags of different counts": _msh(elements=["5 3 2 1 1 1 2 5 4", "6 3 1 1 2 3 6 5"]),
    "second order": _msh(nodes=[*NODES, "7 0.5 0 0", "8 0.5 0.5 0", "9 0 0.5 0"],
                         elements=["5 9 2 1 1 1 2 4 7 8 9"]),
    "version 4.1": _msh(version="4.1"),
    "node data": _msh() + "$NodeData\n1\n\"u\"\n0\n3\n0\n1\n6\n" + "".join(
        f"{k} 0\n" for k in range(1, 7)) + "$EndNodeData\n",
}


@pytest.mark.parametrize("name", DECLINED)
def test_irregular_files_are_declined(tmp_path, name):
    path = tmp_path / "cab.msh"
    path.write_bytes(DECLINED[name].encode())
    assert read_gmsh22(path) is None


@pytest.mark.parametrize("name", ["comments", "partition tags", "node data"])
def test_declined_valid_files_still_read(tmp_path, name):
    path = tmp_path / "cab.msh"
    path.write_bytes(DECLINED[name].encode())
    np.testing.assert_array_equal(read_mesh(path).cell_sets["panel"], [0, 1])
