"""The 6-DOF lumped model: a rigid cab on N spring-damper mounts.

Pipeline, one module per job:

- :mod:`lumped.model` -- the data (body, mounts, response points, axis labels);
- :mod:`lumped.loader` -- reading and validating model files;
- :mod:`lumped.kinematics` -- rigid-body maps ``u = T(p) q``;
- :mod:`lumped.assembly` -- mass, stiffness, damping and base-input matrices;
- :mod:`lumped.modes` -- undamped and damped modes;
- :mod:`lumped.excitation`, :mod:`lumped.frf`, :mod:`lumped.random` -- base excitation,
  transmissibility and random response (with :mod:`lumped.iso2631`, :mod:`lumped.iso8608`);
- :mod:`lumped.variants`, :mod:`lumped.sweep` -- parametric studies, evaluated in
  batches by :mod:`lumped.modal_frf` (poles and residues, the direct solve as fallback);
- :mod:`lumped.tables`, :mod:`lumped.plots` -- text tables and PSD figures.

The rigid-body state is ``q = [x, y, z, rx, ry, rz]`` about the centroid, SI units.
"""

from lumped.assembly import BaseInput, SystemMatrices, assemble, base_matrices, mass_matrix
from lumped.kinematics import rigid_transform
from lumped.loader import builtin_model_path, load_model, model_from_dict
from lumped.model import DOFS, AxisLabels, LumpedModel, Mount, Point, RigidBody
from lumped.modes import DampedModes, Modes, damped_modes, undamped_modes

__all__ = [
    "DOFS",
    "AxisLabels",
    "BaseInput",
    "DampedModes",
    "LumpedModel",
    "Modes",
    "Mount",
    "Point",
    "RigidBody",
    "SystemMatrices",
    "assemble",
    "base_matrices",
    "builtin_model_path",
    "damped_modes",
    "load_model",
    "mass_matrix",
    "model_from_dict",
    "rigid_transform",
    "undamped_modes",
]
