"""Mode shapes written for ParaView (meshio).

- ``modes.xdmf``: an XDMF temporal collection with one step per mode whose
  *time* is the mode's frequency [Hz]; each step carries the point fields
  ``displacement`` (n, 3), ``rotation`` (n, 3) when known and ``magnitude``.
  In ParaView: open it, apply *Warp By Vector* on ``displacement`` and step
  through time to walk through the modes in frequency order; to make one mode
  oscillate, keep its time step and animate the warp's scale factor.  (The
  *Animate Vibrations* / mode-shape option belongs to ParaView's Exodus reader
  and does not apply to XDMF.)  Data are stored inline as XML so the file is
  self-contained (no HDF5 side file).
- ``modes.vtu``: one mesh with every mode as point data ``mode_NN_<f>Hz``.

Time values must increase strictly; equal frequencies (repeated modes) are
separated by the smallest representable step so that no mode is lost.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cabdyn.render import ModeSet

#: Cell types written; vertex cells (point masses) are left out: readers disagree on
#: whether a polyvertex in a mixed XDMF topology carries a node count.
_CELL_TYPES = ("line", "triangle", "quad")


def _cells(modes: ModeSet) -> list[tuple[str, np.ndarray]]:
    return [(kind, np.asarray(conn, dtype=np.int64)) for kind, conn in modes.cells
            if kind in _CELL_TYPES and len(conn)]


def mode_times(frequencies_hz: np.ndarray) -> np.ndarray:
    """Strictly increasing time values from ascending frequencies.

    Parameters
    ----------
    frequencies_hz : (k,) float [Hz]
        Ascending; equal neighbours allowed.

    Returns
    -------
    (k,) float [Hz]
        The frequencies, each repeat moved up by one unit in the last place.
    """
    t = np.array(frequencies_hz, dtype=float)
    for k in range(1, len(t)):
        if t[k] <= t[k - 1]:
            t[k] = np.nextafter(t[k - 1], np.inf)
    return t


def field_name(modes: ModeSet, i: int) -> str:
    """``"mode_03_8.420Hz"``: the point-data name of mode index ``i`` in the VTU."""
    return f"{modes.stem(i)}_{modes.frequencies_hz[i]:.3f}Hz"


def write_xdmf(modes: ModeSet, path: str | Path) -> Path:
    """The XDMF time series (time = frequency) of every mode, data inline as XML.

    The mesh is written once, in the first step (a ``Mixed`` topology holding
    every cell type), and every later step includes it with an XInclude, as
    dolfin does; ParaView and meshio read it as one time-dependent grid.

    Parameters
    ----------
    modes : ModeSet
        Point fields per step: ``displacement`` (n, 3) [m per unit modal
        amplitude], ``magnitude`` (n,) and, when known, ``rotation`` (n, 3) [rad].
    path : str or Path

    Returns
    -------
    Path
    """
    import xml.etree.ElementTree as ET

    path = Path(path)
    pts = np.asarray(modes.points, float)
    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(domain, "Grid", Name="modes", GridType="Collection",
                           CollectionType="Temporal")
    include = "{http://www.w3.org/2001/XInclude}include"
    first = modes.stem(0)
    pointer = f'xpointer(//Grid[@Name="{first}"]/*[self::Topology or self::Geometry])'
    topology, count = _mixed_topology(modes)
    for i, t in enumerate(mode_times(modes.frequencies_hz)):
        step = ET.SubElement(series, "Grid", Name=modes.stem(i), GridType="Uniform")
        if i == 0:  # the mesh lives in the first step; the others include it
            topo = ET.SubElement(step, "Topology", TopologyType="Mixed",
                                 NumberOfElements=str(count))
            _data_item(topo, topology)
            geometry = ET.SubElement(step, "Geometry", GeometryType="XYZ")
            _data_item(geometry, pts)
        else:
            ET.SubElement(step, include, xpointer=pointer)
        ET.SubElement(step, "Time", Value=repr(float(t)))
        for name, values in _fields(modes, i).items():
            kind = "Vector" if values.ndim == 2 else "Scalar"
            attr = ET.SubElement(step, "Attribute", Name=name, AttributeType=kind,
                                 Center="Node")
            _data_item(attr, values)
    ET.register_namespace("xi", "http://www.w3.org/2001/XInclude")
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="utf-8")
    return path


#: XDMF mixed-topology type codes and whether a node count follows the code.
_XDMF_MIXED = {"line": (2, True), "triangle": (4, False), "quad": (5, False)}


def _mixed_topology(modes: ModeSet) -> tuple[np.ndarray, int]:
    """The flat ``Mixed`` topology array of every cell and the number of cells."""
    parts, count = [], 0
    for kind, conn in _cells(modes):
        code, counted = _XDMF_MIXED[kind]
        head = [np.full((len(conn), 1), code)]
        if counted:
            head.append(np.full((len(conn), 1), conn.shape[1]))
        parts.append(np.hstack([*head, conn]).ravel())
        count += len(conn)
    return np.concatenate(parts).astype(np.int64), count


def _data_item(parent, values: np.ndarray) -> None:
    import xml.etree.ElementTree as ET

    values = np.asarray(values)
    integer = values.dtype.kind in "iu"
    item = ET.SubElement(parent, "DataItem", Format="XML",
                         DataType="Int" if integer else "Float",
                         Precision="8", Dimensions=" ".join(str(d) for d in values.shape))
    flat = values.reshape(len(values), -1) if values.ndim > 1 else values[:, None]
    fmt = "%d" if integer else "%.17g"
    item.text = "\n".join(" ".join(fmt % v for v in row) for row in flat)


def write_vtu(modes: ModeSet, path: str | Path) -> Path:
    """One VTU with every mode's displacement (and rotation) as point data.

    Parameters
    ----------
    modes : ModeSet
        Written as point arrays ``mode_NN_<f>Hz`` (n, 3) and ``..._rotation`` (n, 3).
    path : str or Path

    Returns
    -------
    Path
    """
    import meshio

    data = {}
    for i in range(modes.count):
        name = field_name(modes, i)
        data[name] = np.asarray(modes.displacements[i], float)
        if modes.rotations is not None:
            data[name + "_rotation"] = np.asarray(modes.rotations[i], float)
    mesh = meshio.Mesh(np.asarray(modes.points, float), _cells(modes), point_data=data,
                       field_data={})
    meshio.write(path, mesh, file_format="vtu", binary=True, compression=None)
    return Path(path)


def _fields(modes: ModeSet, i: int) -> dict[str, np.ndarray]:
    u = np.asarray(modes.displacements[i], float)
    out = {"displacement": u, "magnitude": np.linalg.norm(u, axis=1)}
    if modes.rotations is not None:
        out["rotation"] = np.asarray(modes.rotations[i], float)
    return out
