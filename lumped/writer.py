"""Writing a lumped model back as a model file (TOML), e.g. an identified model.

Every number is written with ``repr`` (shortest round-trip form), so reading the file
back gives the same matrices bit for bit.  Written: ``[axes]``, ``[body]``,
``[[mounts]]``, ``[[points]]``, ``[recording]`` (its file relative to the new file's
directory) and the ``[excitation]`` when it is a recording (``source``, ``band``) or
made of constant PSDs and terrain classes; an excitation with tabulated PSD files is
refused (the file format cannot carry the table inline).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.lumped.excitation import Excitation, TabulatedPSD, TerrainPSD
from cabdyn.lumped.model import LumpedModel
from cabdyn.lumped.recording import RecordingSpec

__all__ = ["model_toml"]


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: np.ndarray) -> str:
    a = np.asarray(v, dtype=float)
    if a.ndim == 2:
        return "[" + ", ".join(_vec(row) for row in a) + "]"
    return "[" + ", ".join(_num(x) for x in a) + "]"


def _str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def model_toml(model: LumpedModel, target: Path, header: str = "") -> str:
    """The text of a model file for ``model``, to be written at ``target``.

    Parameters
    ----------
    model : LumpedModel
    target : Path
        Where the text will be written (relative paths are made against its directory).
    header : str
        Comment lines to put first (without ``#``).

    Raises
    ------
    ModelError
        An excitation that cannot be written.
    """
    out = [f"# {line}" for line in header.splitlines()]
    a = model.axes
    out += ["[axes]", f"lateral = {_str(a.lateral)}", f"vertical = {_str(a.vertical)}",
            f"longitudinal = {_str(a.longitudinal)}", "", "[body]",
            f"mass = {_num(model.body.mass)}", f"centroid = {_vec(model.body.centroid)}",
            f"inertia = {_vec(model.body.inertia)}"]
    for m in model.mounts:
        out += ["", "[[mounts]]", f"name = {_str(m.name)}", f"group = {_str(m.group)}",
                f"position = {_vec(m.position)}", f"stiffness = {_vec(m.stiffness)}",
                f"damping = {_vec(m.damping)}", f"axes = {_vec(m.axes)}",
                f"rotational_stiffness = {_vec(m.rotational_stiffness)}",
                f"rotational_damping = {_vec(m.rotational_damping)}",
                f"loss_factor = {_num(m.loss_factor)}"]
    for p in model.points:
        out += ["", "[[points]]", f"name = {_str(p.name)}", f"position = {_vec(p.position)}"]
    if model.recording is not None:
        out += _recording(model.recording, target)
    if model.excitation is not None:
        out += _excitation(model.excitation, target)
    return "\n".join(out) + "\n"


def _recording(spec: RecordingSpec, target: Path) -> list[str]:
    rel = os.path.relpath(spec.path.resolve(), target.resolve().parent)
    out = ["", "[recording]", f"file = {_str(Path(rel).as_posix())}",
           f"segment = {_num(spec.segment)}"]
    for c in spec.channels:
        where = "mount" if c.kind == "input" else "point"
        out += ["[[recording.channels]]", f"column = {_str(c.column)}",
                f"{where} = {_str(c.target)}", f"direction = {_str(c.direction)}",
                f"scale = {_num(c.scale)}"]
    return out


def _excitation(exc: Excitation, target: Path) -> list[str]:
    f = exc.frequencies
    if exc.measured is not None:
        return ["", "[excitation]", 'source = "recording"',
                f"band = [{_num(f[0])}, {_num(f[-1])}]"]
    out = ["", "[excitation]", f"frequencies = {_vec(f)}"]
    if exc.grid != "excitation":
        out.append(f"grid = {_str(exc.grid)}")
    if exc.speed is not None:
        out += ["[excitation.vehicle]", f"speed = {_num(exc.speed)}"]
    for item in exc.inputs:
        out += ["[[excitation.inputs]]", f"mount = {_str(item.mount)}",
                f"direction = {_str(item.direction)}"]
        if isinstance(item.psd, TabulatedPSD):
            raise ModelError(f"{target}: cannot write {item.key}: a tabulated PSD file "
                             "cannot be carried into the new model file")
        if isinstance(item.psd, TerrainPSD):
            out += [f"terrain = {_str(item.psd.terrain_class)}",
                    f"waviness = {_num(item.psd.waviness)}", f"scale = {_num(item.psd.scale)}"]
        else:
            out.append(f"psd = {_num(item.psd)}")
        if item.track is not None:
            out.append(f"track = {_str(item.track)}")
        if item.delay is not None:
            out.append(f"delay = {_num(item.delay)}")
    return out
