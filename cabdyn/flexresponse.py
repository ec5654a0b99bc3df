"""The flexible cab's random response at its points, side by side with the rigid cab's.

The FE model's ``[excitation]`` (the lumped model file's table, read by
:func:`cabdyn.lumped.excitation.parse_excitation`) drives the FE cab at its mounts'
base (:mod:`cabdyn.fem.response`) and the lumped model derived from it
(:func:`cabdyn.fe_to_lumped.lumped_from_fe`: FE mass properties on the same mounts).
Both give acceleration PSDs ``diag(H S_in H^H)``, RMS and ISO 2631-1 values at every
``[[points]]`` entry (:func:`cabdyn.lumped.random.summarise`), and their
transmissibilities are correlated:

- FRAC (frequency response assurance criterion) of each response DOF and input,
  ``|sum_f H_fe conj(H_l)|^2 / (sum_f |H_fe|^2 sum_f |H_l|^2)`` over the grid;
- the departure frequency (:func:`departure`): the lower edge of the first
  third-octave band in which the band RMS magnitudes differ by more than
  :data:`MAGNITUDE_THRESHOLD` or the band FRAC falls below :data:`FRAC_THRESHOLD`.

References
----------
.. [1] Heylen, W., Lammens, S., Sas, P., *Modal Analysis Theory and Testing*, KU Leuven,
   1997, sec. A.7 (FRAC).
.. [2] Allemang, R. J., "The modal assurance criterion - twenty years of use and abuse",
   *Sound and Vibration* 37(8), 14-23, 2003 (FRAC as the MAC of frequency responses).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.core.mounts import DOFS
from cabdyn.core.schema import Table
from cabdyn.fe_to_lumped import lumped_from_fe
from cabdyn.fem.analysis import FEModes
from cabdyn.fem.model import FEModel, PointAttachment
from cabdyn.fem.points import point_output_matrix
from cabdyn.fem.response import (
    BaseResponse,
    FreeSystem,
    base_input_matrices,
    direct_response,
    free_system,
    modal_poles,
    modal_response,
    modal_superposition,
    reduced_loads,
    require_restrained,
    restrained_modes,
)
from cabdyn.fem.system import FESystem, build_system
from cabdyn.lumped.excitation import Excitation, input_spectral_matrix, parse_excitation
from cabdyn.lumped.frf import frequency_response
from cabdyn.lumped.model import LumpedModel
from cabdyn.lumped.random import (
    LocationResponse,
    axis_weightings,
    mount_longitudinal,
    output_psd,
    summarise,
)
from cabdyn.lumped.resolved_grid import (
    REACH,
    error_note,
    lumped_poles,
    resolved_summary,
    response_grid,
    trapezoid_weights,
)

#: Modes superposed by default (with the residual correction).
DEFAULT_MODES = 30
#: Band FRAC below which the FE and lumped transmissibilities have parted.
FRAC_THRESHOLD = 0.9
#: Relative error of the band RMS magnitude above which they have parted.
MAGNITUDE_THRESHOLD = 0.2
#: Share of the largest band level below which a band is not compared.
SIGNIFICANT = 1e-3
#: Relative change of ``a_v`` at a point, between the modes up to the band's top and all
#: the modes superposed, above which the response warns that its modes have not converged
#: (:class:`ModeConvergence`; the RMS changes are reported beside it, not checked: what
#: the modes above the top add to one DOF's RMS is a pessimistic bound of the truncation
#: error, 2.2e-3 on the built-in cab's vertical seat RMS against an actual 1.5e-4).
CONVERGENCE_RTOL = 1e-3
#: Names a point may not take in the JSON report of ``cabdyn response``.
RESERVED = ("model", "frequencies_hz", "dof_names", "weightings", "inputs", "method",
            "points", "frac", "departure_hz", "departure")


def fe_excitation(model: FEModel) -> Excitation:
    """The FE model file's ``[excitation]``, validated against its mounts.

    Raises
    ------
    ModelError
        No ``[excitation]`` table, an invalid key, or an input on an unknown mount.
    """
    source = str(model.source or model.mesh.source)
    if model.excitation is None:
        raise ModelError(f"no [excitation] in {source}; expected the base excitation table "
                         "of the lumped model file (docs/model-file-fem.md)")
    base = Path(model.source).parent if model.source is not None else Path(".")
    exc = parse_excitation(Table(model.excitation, "excitation", source), base)
    names = [a.mount.name for a in model.mounts]
    for item in exc.inputs:
        if item.mount not in names:
            raise ModelError(f"{source}: {item.key}.mount: unknown mount {item.mount!r}; "
                             f"expected one of {', '.join(names)}")
    return exc


def input_labels(exc: Excitation) -> list[str]:
    """``"mount:direction"`` of every input."""
    return [f"{i.mount}:{i.direction}" for i in exc.inputs]


@dataclass(frozen=True, eq=False)
class PointComparison:
    """The FE and lumped response at one point.

    Attributes
    ----------
    attachment : PointAttachment
        The node(s) the point follows on the mesh.
    fe, lumped : LocationResponse
    H_fe, H_lumped : (n_f, 6, m) complex
        Transmissibilities from the inputs to the point's 6 motions.
    """

    attachment: PointAttachment
    fe: LocationResponse
    lumped: LocationResponse
    H_fe: np.ndarray
    H_lumped: np.ndarray


@dataclass(frozen=True)
class ModeConvergence:
    """The response with the modes up to the band's top against all modes superposed.

    Both from the same modes (one eigen-solve), each with its own residual correction:
    what the modes above the top add beyond their static part.

    Attributes
    ----------
    band_top_hz : float [Hz]
    modes : int
        All modes superposed.
    modes_to_top : int
        Those at or below ``band_top_hz``.
    a_v_change : dict of str to float
        Per point, ``|a_v(top) - a_v(all)| / a_v(all)``.
    rms_change : dict of str to dict of str to float
        Per point and DOF, the same for the RMS (0 where the RMS is 0).
    largest : float
        The largest of them (a_v and RMS).
    largest_a_v : float
        The largest ``a_v`` change: the one checked.
    """

    band_top_hz: float
    modes: int
    modes_to_top: int
    a_v_change: dict[str, float]
    rms_change: dict[str, dict[str, float]]
    largest: float

    @property
    def largest_a_v(self) -> float:
        return max(self.a_v_change.values(), default=0.0)

    @property
    def converged(self) -> bool:
        """``largest_a_v`` is at most :data:`CONVERGENCE_RTOL`."""
        return self.largest_a_v <= CONVERGENCE_RTOL

    def note(self) -> str | None:
        """The warning when not converged."""
        if self.converged:
            return None
        return (f"the response may not have converged in its modes: the modes above the "
                f"band's top ({self.band_top_hz:.4g} Hz) change a_v at a point by "
                f"{self.largest_a_v:.2g} (relative, more than {CONVERGENCE_RTOL:g}) beyond their "
                f"static part ({self.modes_to_top} modes up to the top against all "
                f"{self.modes}); compare with more modes (cabdyn response --modes N)")

    def as_dict(self) -> dict:
        """Plain data for ``results.json``."""
        return {"band_top_hz": self.band_top_hz, "modes": self.modes,
                "modes_to_band_top": self.modes_to_top, "a_v_change": self.a_v_change,
                "rms_change": self.rms_change, "largest_change": self.largest,
                "largest_a_v_change": self.largest_a_v, "tolerance": CONVERGENCE_RTOL,
                "converged": self.converged}


@dataclass(frozen=True, eq=False)
class FlexResponse:
    """FE (flexible) against lumped (rigid) response of a cab at its points.

    Attributes
    ----------
    frequencies : (n_f,) float [Hz]
    inputs : tuple of str
        ``"mount:direction"``.
    points : tuple of PointComparison
    fe : BaseResponse
        The FE solve (method, modes, residual, damping).
    lumped : LumpedModel
    weightings : tuple of 6 str
    frac : dict of str to float
        Keyed ``"point:dof|mount:direction"``.
    departure_hz : dict of str to float or None
        Same keys; ``None`` where the two never part within the band.
    notes : tuple of str
        What the figures rest on that a user should hear of (:func:`resolution_notes`,
        :func:`band_note`, the solve's own notes, :meth:`ModeConvergence.note`).
    convergence : ModeConvergence or None
        With ``check_hz`` (:func:`response_from_modes`): the modes up to the band's top
        against all of them.
    grid : {"excitation", "resolved"}
        The excitation's grid as given, or the resolved grid of the FE and lumped
        resonances (``[excitation] grid``, :func:`resolved_grid`).
    """

    frequencies: np.ndarray
    inputs: tuple[str, ...]
    points: tuple[PointComparison, ...]
    fe: BaseResponse
    lumped: LumpedModel
    weightings: tuple[str, ...]
    frac: dict[str, float]
    departure_hz: dict[str, float | None]
    notes: tuple[str, ...] = ()
    convergence: ModeConvergence | None = None
    grid: str = "excitation"

    def first_departure_hz(self) -> float | None:
        """Lowest departure frequency of the translations at the points whose lumped
        transmissibility peak is at least a tenth of the largest one at that point."""
        found = []
        for pc in self.points:
            peak = np.abs(pc.H_lumped[:, :3, :]).max(axis=0)            # (3, m)
            for d in range(3):
                for j, label in enumerate(self.inputs):
                    value = self.departure_hz[key(pc.attachment.point.name, DOFS[d], label)]
                    if value is not None and peak[d, j] >= 0.1 * peak.max():
                        found.append(value)
        return min(found) if found else None


def key(point: str, dof: str, label: str) -> str:
    """The FRAC and departure key ``"point:dof|mount:direction"``."""
    return f"{point}:{dof}|{label}"


def frac(a: np.ndarray, b: np.ndarray, axis: int = 0,
         weights: np.ndarray | None = None) -> np.ndarray:
    """FRAC of two frequency responses along ``axis`` (module docstring); 0 for a zero one.

    ``weights`` (along ``axis``) turn the sums into quadratures over a non-uniform grid
    (the trapezoid weights of a resolved grid); without them every frequency counts
    alike, as on a uniform grid."""
    if weights is not None:
        shape = [1] * a.ndim
        shape[axis] = -1
        a = a * np.sqrt(np.reshape(weights, shape))
        b = b * np.sqrt(np.reshape(weights, shape))
    num = np.abs(np.sum(a * b.conj(), axis=axis)) ** 2
    den = np.sum(np.abs(a) ** 2, axis=axis) * np.sum(np.abs(b) ** 2, axis=axis)
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0.0)


def third_octave_edges(f_min: float, f_max: float) -> np.ndarray:
    """Edges [Hz] of the base-10 third-octave bands (centres ``10^(n/10)``) covering the band."""
    n = np.arange(np.floor(10 * np.log10(f_min)), np.ceil(10 * np.log10(f_max)) + 1)
    return 10.0 ** ((n - 0.5) / 10.0)


def departure(frequencies: np.ndarray, a: np.ndarray, b: np.ndarray,
              weights: np.ndarray | None = None) -> float | None:
    """Lower edge [Hz] of the first third-octave band in which the FE response ``a`` parts
    from the lumped ``b`` ((n_f,) complex each): band RMS magnitudes differing by more
    than :data:`MAGNITUDE_THRESHOLD` of the lumped one, or a band FRAC below
    :data:`FRAC_THRESHOLD`, in a band whose lumped level is at least :data:`SIGNIFICANT`
    of its largest band.  ``None`` when they never part within the grid.

    Bands, not single frequencies: with the mounts' damping ratios of 1e-3 a frequency
    shift of a few tenths of a per cent moves a peak out of its own half-power band, and a
    frequency-by-frequency comparison would call that a departure at the first mode.
    ``weights`` as in :func:`frac` (band sums as quadratures on a non-uniform grid).
    """
    f = np.asarray(frequencies, dtype=float)
    if weights is not None:
        a, b = a * np.sqrt(weights), b * np.sqrt(weights)
    edges = third_octave_edges(f[0], f[-1])
    band = np.searchsorted(edges, f, side="right") - 1
    levels_a = np.bincount(band, np.abs(a) ** 2, minlength=edges.size)
    levels_b = np.bincount(band, np.abs(b) ** 2, minlength=edges.size)
    cross = np.abs(np.bincount(band, (a * b.conj()).real, minlength=edges.size)
                   + 1j * np.bincount(band, (a * b.conj()).imag, minlength=edges.size)) ** 2
    if levels_b.max() == 0.0:
        return None
    significant = levels_b >= SIGNIFICANT * levels_b.max()
    ratio = np.sqrt(np.divide(levels_a, levels_b, out=np.ones_like(levels_a),
                              where=significant))
    band_frac = np.divide(cross, levels_a * levels_b, out=np.ones_like(cross),
                          where=significant & (levels_a > 0.0))
    parted = significant & ((np.abs(ratio - 1.0) > MAGNITUDE_THRESHOLD)
                            | (band_frac < FRAC_THRESHOLD))
    if not parted.any():
        return None
    return float(max(edges[np.argmax(parted)], f[0]))


def fe_response(model: FEModel, *, modes: int = DEFAULT_MODES, method: str = "modal",
                residual: bool = True, damping: str = "coupled",
                system: FESystem | None = None,
                excitation: Excitation | None = None) -> FlexResponse:
    """Random response of the FE cab and of its lumped model at every point.

    Parameters
    ----------
    model : FEModel
        With ``[[mounts]]``, ``[[points]]`` and (unless ``excitation`` is given)
        ``[excitation]``.
    modes : int
        Modes superposed (``method = "modal"``).
    method : {"modal", "direct"}
    residual : bool
        Residual (static) correction of the truncated modes (``"modal"``).
    damping : {"coupled", "modal"}
        Projected damping in full or its diagonal (``"modal"``).
    system : FESystem, optional
    excitation : Excitation, optional
        Instead of the model's own.

    Returns
    -------
    FlexResponse
    """
    exc = fe_excitation(model) if excitation is None else excitation
    check_points(model)
    system = system or build_system(model)
    lumped = lumped_from_fe(model, system).replace(excitation=exc)
    if method not in ("modal", "direct"):
        raise ValueError(f"method must be 'modal' or 'direct', found {method!r}")
    fs = base_excited_system(model, system, exc)
    if exc.grid == "resolved":
        # the grid needs the FE poles: the modes first (for the direct solve as well,
        # which only takes the peaks' places from them)
        res = restrained_modes(fs, modes, model.modes.zero_tolerance_hz)
        poles = modal_poles(fs, res.shapes, res.eigenvalues, damping=damping)
        grid = resolved_grid(exc, lumped, poles)
        f, inv = np.unique(grid.frequencies, return_inverse=True)
        if method == "modal":
            fe = modal_superposition(fs, f, res.shapes, res.eigenvalues, res.frequencies_hz,
                                     residual=residual, damping=damping)
        else:
            fe = direct_response(fs, f)
        return compare_responses(model, lumped, exc.replace(frequencies=grid.frequencies),
                                 _expanded(fe, grid.frequencies, inv), grid=grid)
    f = exc.frequencies
    if method == "modal":
        fe = modal_response(fs, f, modes, residual=residual, damping=damping,
                            zero_tol_hz=model.modes.zero_tolerance_hz)
    else:
        fe = direct_response(fs, f)
    return compare_responses(model, lumped, exc, fe)


def base_excited_system(model: FEModel, system: FESystem, exc: Excitation) -> FreeSystem:
    """The free unknowns of ``system`` with the input matrices of ``exc`` and the output
    map of the model's points (:func:`cabdyn.fem.response.free_system`)."""
    pairs = [(i.mount, i.direction) for i in exc.inputs]
    Kp, Cp, Hp = base_input_matrices(model, pairs)
    P = point_output_matrix(model.coords, model.point_attachments)
    return free_system(system, Kp, Cp, Hp, P)


def static_loads(model: FEModel, system: FESystem, exc: Excitation) -> np.ndarray:
    """The loads of the residual correction, ``T^T [Kp, Cp, Hp]`` on the unknowns of
    ``system.reduced()`` (:func:`cabdyn.fem.response.reduced_loads`): given to the modal
    analysis (``static_rhs``), its factor solves them (``FEModes.static``)."""
    pairs = [(i.mount, i.direction) for i in exc.inputs]
    return reduced_loads(system, *base_input_matrices(model, pairs))


def response_from_modes(model: FEModel, system: FESystem, modes: FEModes,
                        lumped: LumpedModel, exc: Excitation, *, residual: bool = True,
                        damping: str = "coupled",
                        check_hz: float | None = None) -> FlexResponse:
    """:func:`fe_response` (``method = "modal"``) on the modes of a modal analysis already
    done: no second eigen-solve.

    Parameters
    ----------
    model : FEModel
        With ``[[mounts]]`` and ``[[points]]`` (:func:`check_points`).
    system : FESystem
        Its assembled matrices, those ``modes`` were computed from.
    modes : FEModes
        :func:`cabdyn.fem.analysis.modal_analysis` of ``system``: the lowest modes of the
        cab on its mounts, all superposed (with the residual correction of the others).
    lumped : LumpedModel
        The lumped model of ``model`` (:func:`cabdyn.fe_to_lumped.lumped_from_fe`).
    exc : Excitation
        :func:`fe_excitation` of ``model``.
    residual, damping
        As :func:`fe_response`.  The residual correction takes ``modes.static`` (the
        static solution of :func:`static_loads` made by the eigen-solve) when given and
        it passes its check (:func:`cabdyn.fem.response.modal_superposition`).
    check_hz : float, optional [Hz]
        Also superpose the modes up to this frequency alone and compare
        (:class:`ModeConvergence` in ``convergence``; a note when it exceeds
        :data:`CONVERGENCE_RTOL`).

    Returns
    -------
    FlexResponse
        Equal to ``fe_response(model, modes=k, excitation=exc)`` with ``k`` the number of
        ``modes``, up to the rounding of the two eigen-solves.

    Raises
    ------
    ModelError
        ``modes`` has a zero mode (a cab not restrained by its mounts).
    """
    require_restrained(modes.zero_modes)
    fs = base_excited_system(model, system, exc)
    static = None if modes.static is None else modes.static.x[fs.dofs]
    top = None if check_hz is None else int(np.sum(modes.frequencies_hz <= check_hz))
    if top is not None and not 0 < top < modes.frequencies_hz.size:
        top = check_hz = None  # no mode above the top (or none below): nothing to compare
    lumped = lumped.replace(excitation=exc)
    grid = None
    if exc.grid == "resolved":
        poles = modal_poles(fs, modes.shapes, modes.eigenvalues, damping=damping,
                            shape_rows=fs.dofs)
        grid = resolved_grid(exc, lumped, poles)
        exc = exc.replace(frequencies=grid.frequencies)
    f, inv = (exc.frequencies, None) if grid is None else np.unique(exc.frequencies,
                                                                      return_inverse=True)
    fe = modal_superposition(fs, f, modes.shapes, modes.eigenvalues,
                             modes.frequencies_hz, residual=residual, damping=damping,
                             static=static, truncate=top, shape_rows=fs.dofs)
    if grid is not None:
        fe = _expanded(fe, exc.frequencies, inv)
    return compare_responses(model, lumped, exc, fe, check_hz, grid=grid)


def _expanded(fe: BaseResponse, frequencies: np.ndarray, inv: np.ndarray) -> BaseResponse:
    """``fe``, solved at the distinct points of a resolved grid (its clusters pile points
    on the band's edges), on the whole grid (``np.unique``'s ``inverse``)."""
    return replace(fe, frequencies=frequencies, transmissibility=fe.transmissibility[inv],
                   truncated=None if fe.truncated is None else fe.truncated[inv])


@dataclass(frozen=True, eq=False)
class ResolvedGrid:
    """The resolved grid of one response (:func:`resolved_grid`).

    Attributes
    ----------
    frequencies : (n_f,) float [Hz]
    half, quarter : (n_f,) bool
        Its subsets with the steps doubled and quadrupled
        (:func:`cabdyn.lumped.resolved_grid.response_grid`).
    weights : (n_f,) float [Hz]
        Trapezoid weights on ``frequencies``.
    """

    frequencies: np.ndarray
    half: np.ndarray
    quarter: np.ndarray
    weights: np.ndarray


def resolved_grid(exc: Excitation, lumped: LumpedModel, fe_poles: np.ndarray) -> ResolvedGrid:
    """The excitation's grid with points clustered about every resonance of the FE cab
    (``fe_poles``, :func:`cabdyn.fem.response.modal_poles`) and of its lumped model
    (:func:`cabdyn.lumped.resolved_grid.lumped_poles`) that reaches into the band: the
    FE modes above the band's top get a cluster while ``(1 - REACH) f_d`` lies below it
    (their tails in the band), the others none."""
    top = float(exc.frequencies[-1])
    poles = np.concatenate([np.asarray(fe_poles, dtype=complex), lumped_poles(lumped)])
    near = poles.imag * (1.0 - REACH) / (2.0 * np.pi) < top
    F, half, quarter = response_grid(poles[near], exc.frequencies)
    return ResolvedGrid(F, half, quarter, trapezoid_weights(F))


def band_note(fe: BaseResponse) -> str | None:
    """A note when the highest mode superposed lies below the top of the frequency band.

    The residual (static) correction stands in for the modes left out, exact at 0 Hz and
    accurate while they lie well above the band; with modes left out inside the band their
    resonances are missing from the response.
    """
    if fe.method != "modal" or fe.mode_frequencies_hz.size == 0:
        return None
    top, highest = float(fe.frequencies[-1]), float(fe.mode_frequencies_hz[-1])
    if highest >= top:
        return None
    return (f"the highest of the {fe.modes} modes superposed ({highest:.4g} Hz) lies below the "
            f"top of the excitation band ({top:.4g} Hz): the modes above it are there only "
            + ("through the residual (static) correction" if fe.residual else
               "not at all (no residual correction)")
            + ", so resonances between the two are missing; compute more modes")


def compare_responses(model: FEModel, lumped: LumpedModel, exc: Excitation,
                      fe: BaseResponse, check_hz: float | None = None,
                      grid: ResolvedGrid | None = None) -> FlexResponse:
    """PSDs, statistics, FRAC and departure of an FE solve against the lumped model (and
    the convergence check of ``fe.truncated`` at ``check_hz`` when there is one).

    With ``grid`` (``exc`` and ``fe`` on its frequencies) the mean squares are
    Richardson's extrapolation on it (:func:`cabdyn.lumped.resolved_grid.resolved_summary`,
    with a note when its error estimate exceeds
    :data:`cabdyn.lumped.resolved_grid.RESOLVED_RTOL`) and FRAC and the departure bands
    are quadratures with its trapezoid weights."""
    f = exc.frequencies
    S_in = input_spectral_matrix(exc, mount_longitudinal(lumped))
    weightings = axis_weightings(model.axes)
    H_l = frequency_response(lumped, exc.base_inputs, f).points
    labels = input_labels(exc)
    summary = _summariser(f, weightings, grid)
    weights = None if grid is None else grid.weights
    points, fracs, dep, worst = [], {}, {}, (0.0, "")
    for i, att in enumerate(model.point_attachments):
        name = att.point.name
        Hf, Hl = fe.transmissibility[:, 6 * i:6 * i + 6, :], H_l[name]
        (loc_f, err_f), (loc_l, err_l) = (summary(name, output_psd(H, S_in)) for H in (Hf, Hl))
        worst = max(worst, (err_f, f"{name} (FE)"), (err_l, f"{name} (lumped)"))
        points.append(PointComparison(att, loc_f, loc_l, Hf, Hl))
        values = frac(Hf, Hl, weights=weights)                               # (6, m)
        for d, dof in enumerate(DOFS):
            for j, label in enumerate(labels):
                fracs[key(name, dof, label)] = float(values[d, j])
                dep[key(name, dof, label)] = departure(f, Hf[:, d, j], Hl[:, d, j], weights)
    band = band_note(fe)
    resolution = resolution_notes(lumped, f) if grid is None else error_note(*worst)
    notes = resolution + ((band,) if band else ()) + tuple(fe.notes)
    convergence = None
    if fe.truncated is not None and check_hz is not None:
        convergence = mode_convergence(fe, points, S_in, weightings, check_hz, grid)
        said = convergence.note()
        notes += (said,) if said else ()
    return FlexResponse(f, tuple(labels), tuple(points), fe, lumped, weightings, fracs, dep,
                        notes, convergence, "excitation" if grid is None else "resolved")


def _summariser(f: np.ndarray, weightings: tuple[str, ...], grid: ResolvedGrid | None):
    """``(name, psd) -> (LocationResponse, error estimate)`` on the grid ``f``: the
    trapezoid (error 0: not estimated) or, on a resolved grid, its extrapolation."""
    if grid is None:
        return lambda name, psd: (summarise(name, f, psd, weightings), 0.0)
    return lambda name, psd: resolved_summary(name, f, grid.half, grid.quarter, psd,
                                              weightings)


def mode_convergence(fe: BaseResponse, points: list[PointComparison],
                     S_in: np.ndarray, weightings: tuple[str, ...],
                     top_hz: float, grid: ResolvedGrid | None = None) -> ModeConvergence:
    """``a_v`` and the RMS at each point from ``fe.truncated`` against ``fe``'s own
    (both summarised alike: on ``grid`` when given, :func:`compare_responses`)."""
    av, rms = {}, {}
    summary = _summariser(fe.frequencies, weightings, grid)
    for i, pc in enumerate(points):
        name = pc.attachment.point.name
        Ht = fe.truncated[:, 6 * i:6 * i + 6, :]
        loc, _ = summary(name, output_psd(Ht, S_in))
        ref = pc.fe
        av[name] = float(abs(loc.a_v - ref.a_v) / ref.a_v) if ref.a_v > 0 else 0.0
        rms[name] = {dof: float(abs(a - b) / b) if b > 0 else 0.0
                     for dof, a, b in zip(DOFS, loc.rms, ref.rms)}
    largest = max([*av.values(), *(v for d in rms.values() for v in d.values())], default=0.0)
    return ModeConvergence(float(top_hz), fe.modes, fe.truncated_modes, av, rms,
                           float(largest))


def resolution_notes(lumped: LumpedModel, frequencies: np.ndarray) -> tuple[str, ...]:
    """A note when the grid is coarser than the half-power bandwidth of a lumped mode.

    A resonance of damping ratio ``zeta`` at ``f_n`` is ``2 zeta f_n`` wide at half
    power; a coarser grid samples its peak wherever the grid points happen to fall, so
    peak PSDs, RMS, FRAC and the departure frequency depend on the grid.
    """
    from cabdyn.lumped.modes import damped_modes

    dm = damped_modes(lumped)
    f = np.asarray(frequencies, dtype=float)
    fn, zeta = dm.damped_frequencies_hz, dm.damping_ratios
    inside = (fn > f[0]) & (fn < f[-1]) & np.isfinite(zeta)
    if not inside.any():
        return ()
    step = np.diff(f)[np.clip(np.searchsorted(f, fn[inside]) - 1, 0, f.size - 2)]
    width = 2.0 * zeta[inside] * fn[inside]
    coarse = step > width
    if not coarse.any():
        return ()
    k = int(np.argmax(step / width))
    return (f"the grid step ({step[k]:.3g} Hz) exceeds the half-power bandwidth "
            f"2 zeta f ({width[k]:.3g} Hz) of the lumped mode at {fn[inside][k]:.3f} Hz "
            f"({int(coarse.sum())} of {int(inside.sum())} modes in the band alike): the "
            "resonance peaks are not resolved, so peak PSDs, RMS, FRAC and departure "
            "frequencies depend on where the grid points fall; refine the grid near the "
            "modes to compare them",)


def check_points(model: FEModel) -> None:
    """At least one ``[[points]]`` entry, none with a reserved name (:data:`RESERVED`).

    Raises
    ------
    ModelError
        Naming the model file and the entry.
    """
    source = model.source or model.mesh.source
    if not model.point_attachments:
        raise ModelError(f"{source}: no [[points]]; expected at least one response point "
                         "(e.g. the seat) for the FE response")
    for i, att in enumerate(model.point_attachments):
        if att.point.name in RESERVED:
            raise ModelError(f"{source}: points[{i}].name: point name {att.point.name!r} is "
                             f"reserved (reserved: {', '.join(RESERVED)})")
