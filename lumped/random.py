"""Stationary random response of the lumped model to base accelerations.

For inputs with cross-spectral matrix ``S_in`` (n_f, m, m) the response
cross-spectral matrix is ``S_out = H S_in H^H`` (thesis eq. 5.10); because ``H``
is also the acceleration transmissibility, acceleration inputs give acceleration
outputs directly.  Response points use ``S_r = T S_out T^T`` with the 6x6
location transform (thesis eq. 5.11, fig. 5.8).  Statistics of each one-sided
PSD ``G`` on the analysis grid:

- RMS = sqrt(trapezoidal integral of G over the grid),
- peak = max G,
- main spectral peak (MSP) = the grid frequency of that maximum,

and the ISO 2631-1 weighted RMS per axis (Wk on the vertical translation, Wd on
the horizontal ones, We on the rotations) with the vibration total value
``a_v = sqrt(a_wx^2 + a_wy^2 + a_wz^2)`` of the translations (k = 1).

References
----------
Newland, D. E., *An Introduction to Random Vibrations, Spectral and Wavelet
Analysis*, 3rd ed., Longman, 1993, ch. 7.
ISO 2631-1:1997, clauses 6.4-6.5 and 8.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.core.mounts import DOFS, AxisLabels
from cabdyn.lumped import iso2631
from cabdyn.lumped.excitation import Excitation, input_spectral_matrix
from cabdyn.lumped.frf import frequency_response
from cabdyn.lumped.grid_check import check_grid, resonances
from cabdyn.lumped.model import LumpedModel


def output_psd(H: np.ndarray, S_in: np.ndarray) -> np.ndarray:
    """Auto-spectra of the outputs: the diagonal of ``H S_in H^H``.

    Parameters
    ----------
    H : (..., n_f, n, m) complex
    S_in : (..., n_f, m, m) complex (broadcast against ``H``'s leading axes)

    Returns
    -------
    (..., n_f, n) float
    """
    return np.einsum("...fim,...fmk,...fik->...fi", H, S_in, H.conj()).real


def output_spectral_matrix(H: np.ndarray, S_in: np.ndarray) -> np.ndarray:
    """The full response cross-spectral matrix ``S_out = H S_in H^H``.

    Parameters
    ----------
    H : (..., n_f, n, m) complex
    S_in : (..., n_f, m, m) complex

    Returns
    -------
    (..., n_f, n, n) complex
        Units of ``S_in`` times those of ``H`` squared.
    """
    return np.einsum("...fim,...fmk,...fjk->...fij", H, S_in, H.conj())


def spectral_statistics(
    frequencies: np.ndarray, psd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RMS, peak PSD and main-spectral-peak frequency along axis ``-2`` (frequency).

    Parameters
    ----------
    frequencies : (n_f,) float [Hz]
    psd : (..., n_f, n) float

    Returns
    -------
    rms, peak, msp_hz : (..., n) float
    """
    rms = np.sqrt(np.trapezoid(psd, frequencies, axis=-2))
    k = np.argmax(psd, axis=-2)
    peak = np.take_along_axis(psd, k[..., None, :], axis=-2)[..., 0, :]
    return rms, peak, np.asarray(frequencies)[k]


def axis_weightings(axes: AxisLabels) -> tuple[str, ...]:
    """ISO 2631-1 weighting of each of the 6 DOF (seat surface, comfort)."""
    translational = tuple("Wk" if a == axes.vertical else "Wd" for a in DOFS[:3])
    return translational + ("We",) * 3


@dataclass(frozen=True, eq=False)
class LocationResponse:
    """Acceleration response at one location (the centroid or a body point).

    Attributes
    ----------
    name : str
    psd : (n_f, 6) float [(m/s^2)^2/Hz, (rad/s^2)^2/Hz]
        Auto-spectra of ``[x, y, z, rx, ry, rz]`` accelerations at the location.
    rms, peak, msp_hz : (6,) float
    weighted_rms : (6,) float [m/s^2, rad/s^2]
        ISO 2631-1 weighted RMS per DOF (weightings :func:`axis_weightings`).
    a_v : float [m/s^2]
        Vibration total value of the translations, k = 1.
    """

    name: str
    psd: np.ndarray
    rms: np.ndarray
    peak: np.ndarray
    msp_hz: np.ndarray
    weighted_rms: np.ndarray
    a_v: float


@dataclass(frozen=True, eq=False)
class RandomResponse:
    """Random response at the centroid (first location) and at every point.

    Attributes
    ----------
    frequencies : (n_f,) float [Hz]
    locations : tuple of LocationResponse
    weightings : tuple of 6 str
    axes : AxisLabels
    warnings : tuple of str
        What the values rest on and does not hold: a resonance the grid does not
        resolve (:mod:`cabdyn.lumped.grid_check`), or on a resolved grid
        (``[excitation] grid = "resolved"``) an error estimate above
        :data:`cabdyn.lumped.resolved_grid.RESOLVED_RTOL`.
    """

    frequencies: np.ndarray
    locations: tuple[LocationResponse, ...]
    weightings: tuple[str, ...]
    axes: AxisLabels
    warnings: tuple[str, ...] = ()

    def location(self, name: str) -> LocationResponse:
        """The location called ``name`` (``"centroid"`` or a point name)."""
        for loc in self.locations:
            if loc.name == name:
                return loc
        raise KeyError(name)


def mount_longitudinal(model: LumpedModel) -> dict[str, float]:
    """Longitudinal coordinate [m] of each mount, by name (for track delays)."""
    axis = DOFS.index(model.axes.longitudinal)
    return {m.name: float(m.position[axis]) for m in model.mounts}


def require_excitation(model: LumpedModel) -> Excitation:
    """The model's excitation, or ModelError "no [excitation] in FILE"."""
    if not isinstance(model.excitation, Excitation):
        raise ModelError(f"no [excitation] in {model.source or 'the model'}")
    return model.excitation


#: Names a response point may not take: the centroid's and the JSON report's keys.
RESERVED_NAMES = ("centroid", "model", "frequencies_hz", "dof_names", "weightings", "warnings")


def check_point_names(model: LumpedModel) -> None:
    """Reject point names that clash with the centroid or the report's keys.

    Raises
    ------
    ModelError
        Naming the file and ``points[i].name``.
    """
    for i, point in enumerate(model.points):
        if point.name in RESERVED_NAMES:
            raise ModelError(f"{model.source or 'model'}: points[{i}].name: point name "
                             f"{point.name!r} is reserved (reserved: "
                             f"{', '.join(RESERVED_NAMES)})")


def summarise(
    name: str, frequencies: np.ndarray, psd: np.ndarray, weightings: tuple[str, ...]
) -> LocationResponse:
    """Statistics and ISO 2631-1 values of one location's PSDs.

    Parameters
    ----------
    name : str
    frequencies : (n_f,) float [Hz]
    psd : (n_f, 6) float [(m/s^2)^2/Hz, (rad/s^2)^2/Hz]
        Acceleration auto-spectra of ``[x, y, z, rx, ry, rz]``.
    weightings : tuple of 6 str
        ISO 2631-1 weighting per DOF (:func:`axis_weightings`).

    Returns
    -------
    LocationResponse
    """
    rms, peak, msp = spectral_statistics(frequencies, psd)
    weighted = np.array([iso2631.weighted_rms(frequencies, psd[:, k], w)
                         for k, w in enumerate(weightings)])
    a_v = float(iso2631.vibration_total_value(weighted[:3]))
    return LocationResponse(name, psd, rms, peak, msp, weighted, a_v)


def random_response(model: LumpedModel, excitation: Excitation | None = None) -> RandomResponse:
    """Acceleration PSDs and statistics at the centroid and every point of ``model``.

    Parameters
    ----------
    model : LumpedModel
    excitation : Excitation, optional
        Defaults to the model's own ``[excitation]``.

    Returns
    -------
    RandomResponse
    """
    exc = require_excitation(model) if excitation is None else excitation
    check_point_names(model)
    if exc.grid == "resolved":
        return _resolved_response(model, exc)
    f = exc.frequencies
    fr = frequency_response(model, exc.base_inputs, f)
    S_in = input_spectral_matrix(exc, mount_longitudinal(model))
    weightings = axis_weightings(model.axes)
    locations = [summarise("centroid", f, output_psd(fr.centroid, S_in), weightings)]
    for name, Hp in fr.points.items():
        locations.append(summarise(name, f, output_psd(Hp, S_in), weightings))
    return RandomResponse(f, tuple(locations), weightings, model.axes,
                          grid_warnings(model, f))


def _resolved_response(model: LumpedModel, exc: Excitation) -> RandomResponse:
    """:func:`random_response` on the resolved grid of ``model``'s damped modes
    (``[excitation] grid = "resolved"``, :mod:`cabdyn.lumped.resolved_grid`)."""
    from cabdyn.lumped.resolved_grid import (
        error_note,
        lumped_poles,
        resolved_summary,
        response_grid,
    )

    F, half, quarter = response_grid(lumped_poles(model), exc.frequencies)
    on = exc.replace(frequencies=F)
    fr = frequency_response(model, on.base_inputs, F)
    S_in = input_spectral_matrix(on, mount_longitudinal(model))
    weightings = axis_weightings(model.axes)
    named = [("centroid", fr.centroid), *fr.points.items()]
    found = [resolved_summary(name, F, half, quarter, output_psd(H, S_in), weightings)
             for name, H in named]
    worst = max(range(len(found)), key=lambda i: found[i][1])
    return RandomResponse(F, tuple(loc for loc, _ in found), weightings, model.axes,
                          grid_warnings(model, F) + error_note(found[worst][1],
                                                               named[worst][0]))


def grid_warnings(model: LumpedModel, frequencies: np.ndarray) -> tuple[str, ...]:
    """The warning of :func:`cabdyn.lumped.grid_check.check_grid` for ``model``'s modes
    (at the mounts' reference frequencies), or none."""
    from cabdyn.lumped.dynamic import reference_system

    s = reference_system(model)
    found = check_grid(frequencies, *resonances(s.M, s.K, s.C, s.H))
    return () if found is None else (found.message("the excitation's frequency grid"),)
