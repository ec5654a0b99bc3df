"""Base excitation of a lumped model: the ``[excitation]`` table and the input
cross-spectral matrix.

Each input is a base (chassis-side) acceleration at one mount along one of the
mount's local axes, described by a one-sided acceleration PSD
[(m/s^2)^2/Hz]: a constant, a two-column CSV file, or an ISO 8608 terrain class
driven over at the vehicle speed.  Inputs are mutually uncorrelated unless they
share a ``track``: inputs on one track see the same profile, delayed by
``tau_i`` (explicit ``delay`` or ``(s_lead - s_i) / V`` from the mounts'
longitudinal coordinates ``s`` and the speed ``V``, the vehicle moving towards
the positive longitudinal axis), so that

    S_ij(f) = sqrt(G_i(f) G_j(f)) exp(-j 2 pi f (tau_i - tau_j))

for ``i, j`` on one track, ``S_ii = G_i`` and ``S_ij = 0`` otherwise.

References
----------
Newland, D. E., *An Introduction to Random Vibrations, Spectral and Wavelet
Analysis*, 3rd ed., Longman, 1993, ch. 7 (multiple inputs, cross-spectra) and
ch. 10 (vehicle on a road: time-delayed inputs).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cabdyn.core.errors import ModelError
from cabdyn.core.schema import Table, as_array
from cabdyn.lumped import iso8608
from cabdyn.lumped.assembly import BaseInput
from cabdyn.lumped.psdfile import TabulatedPSD, read_psd_csv

__all__ = [
    "MAX_FREQUENCIES",
    "Excitation",
    "ExcitationInput",
    "TabulatedPSD",
    "TerrainPSD",
    "input_delays",
    "input_psds",
    "input_spectral_matrix",
    "parse_excitation",
    "read_psd_csv",
]

_DIRECTIONS = ("x", "y", "z")
_INTERPOLATION = ("linear", "loglog")
#: Largest analysis grid accepted from a model file (a typo in ``step`` must not
#: exhaust the memory: 10^6 points x 36 complex entries per input pair is already ~0.6 GB).
MAX_FREQUENCIES = 1_000_000
#: Values of ``[excitation] grid`` (:attr:`Excitation.grid`).
GRIDS = ("excitation", "resolved")


@dataclass(frozen=True)
class TerrainPSD:
    """Acceleration PSD of an ISO 8608 class at the vehicle speed.

    See :mod:`cabdyn.lumped.iso8608`.
    """

    terrain_class: str
    waviness: float = 2.0
    scale: float = 1.0

    def evaluate(self, f: np.ndarray, speed: float) -> np.ndarray:
        """(n_f,) float [(m/s^2)^2/Hz] at ``f`` [Hz] and ``speed`` [m/s]."""
        gd0 = iso8608.class_coefficient(self.terrain_class)
        return self.scale * iso8608.acceleration_psd(f, gd0, speed, self.waviness)


@dataclass(frozen=True, eq=False)
class ExcitationInput:
    """One base acceleration input.

    Attributes
    ----------
    mount : str
    direction : "x", "y" or "z" (mount-local axis)
    psd : float, TabulatedPSD or TerrainPSD
        Constant [(m/s^2)^2/Hz] or a frequency-dependent description.
    track : str or None
        Inputs with the same track are fully coherent (time-delayed copies).
    delay : float or None [s]
        Explicit delay on the track; ``None`` derives it from the geometry.
    key : str
        Key path in the model file (for messages).
    """

    mount: str
    direction: str
    psd: float | TabulatedPSD | TerrainPSD
    track: str | None = None
    delay: float | None = None
    key: str = ""


@dataclass(frozen=True, eq=False)
class Excitation:
    """The random base excitation of a model.

    Attributes
    ----------
    frequencies : (n_f,) float [Hz]
        Analysis grid (strictly increasing, > 0).
    inputs : tuple of ExcitationInput, length m
    speed : float or None [m/s]
        Vehicle speed (terrain PSDs, geometric track delays).
    source : str
        File name for messages.
    measured : (n_f, m, m) complex or None [(m/s^2)^2/Hz]
        The measured input cross-spectral matrix (``source = "recording"``,
        :mod:`cabdyn.lumped.measured`); it replaces the PSD descriptions of the inputs.
    recorded : object or None
        The :class:`cabdyn.lumped.measured.RecordedSpectra` it came from (for
        comparisons of measured and simulated responses).
    grid : {"excitation", "resolved"}
        Where the random response is evaluated (``[excitation] grid``): on
        ``frequencies`` as given, or on the resolved grid of the model's resonances
        (:mod:`cabdyn.lumped.resolved_grid`: ``frequencies`` plus points clustered about
        every damped mode, integrated by Richardson's extrapolation of the trapezoid).
    """

    frequencies: np.ndarray
    inputs: tuple[ExcitationInput, ...]
    speed: float | None = None
    source: str = ""
    measured: np.ndarray | None = None
    recorded: object | None = None
    hull: object | None = None
    shock: object | None = None
    grid: str = "excitation"

    @property
    def base_inputs(self) -> list[BaseInput]:
        """The inputs as :class:`cabdyn.lumped.assembly.BaseInput` (same order)."""
        return [BaseInput(i.mount, i.direction) for i in self.inputs]

    def replace(self, **changes: object) -> Excitation:
        """A copy with some fields changed."""
        return replace(self, **changes)


# -- reading -----------------------------------------------------------------------------


def parse_excitation(table: Table, base_dir: Path) -> Excitation:
    """Read the ``[excitation]`` table of a model file.

    Parameters
    ----------
    table : cabdyn.core.schema.Table
        The ``excitation`` table.
    base_dir : Path
        Directory of the model file; PSD files are relative to it.

    Returns
    -------
    Excitation
    """
    from cabdyn.lumped.shock import parse_shock

    frequencies = _grid(table)
    grid = table.string("grid", "excitation", choices=GRIDS)
    sub = table.table("shock", required=False)
    shock = parse_shock(sub) if sub is not None else None
    source = table.string("source", "psd", choices=("psd", "vehicle"))
    if sub is not None:
        _check_shock_keys(sub, source)
    if source == "vehicle":
        # The inputs and their spectra come from the [vehicle] hull model (the loader
        # builds them once the mounts are known: cabdyn.lumped.vehicle).
        table.done()
        return Excitation(frequencies, (), None, table.source, hull="vehicle", shock=shock,
                          grid=grid)
    vehicle = table.table("vehicle", required=False)
    speed = None
    if vehicle is not None:
        speed = vehicle.number("speed", positive=True)
        vehicle.done()
    inputs = tuple(_input(t, base_dir) for t in table.tables("inputs", required=True))
    table.done()
    if not inputs:
        raise table.error("inputs", "expected at least one [[excitation.inputs]] entry")
    for item in inputs:
        needs_speed = isinstance(item.psd, TerrainPSD) or (item.track and item.delay is None)
        if needs_speed and speed is None:
            raise table.error("vehicle.speed", f"required by {item.key} (terrain class or "
                              "track without explicit delay)")
    seen: dict[tuple[str, str], str] = {}
    for item in inputs:
        pair = (item.mount, item.direction)
        if pair in seen:
            raise table.error(None, f"{item.key} repeats mount {item.mount!r} direction "
                              f"{item.direction!r} of {seen[pair]}")
        seen[pair] = item.key
    return Excitation(frequencies, inputs, speed, table.source, shock=shock, grid=grid)


def _check_shock_keys(sub: Table, source: str) -> None:
    """Reject the ``[excitation.shock]`` key that the chosen ``source`` would ignore."""
    if source == "vehicle" and "direction" in sub:
        raise sub.error("direction", "applies to inputs directly at the mounts (source = "
                        "\"psd\"); through the hull the event enters at the road wheels: "
                        "expected no direction (choose the tracks with tracks)")
    if source == "psd" and "tracks" in sub:
        raise sub.error("tracks", "applies through the hull (source = \"vehicle\"); at the "
                        "mounts every input along direction reads the event with its track "
                        "delay: expected no tracks")


def _grid(table: Table) -> np.ndarray:
    """The frequency grid: ``{start, stop, step}`` (inclusive) or an explicit array."""
    raw = table.raw("frequencies")
    key = table.key("frequencies")
    if isinstance(raw, dict):
        sub = Table(raw, key, table.source)
        start = sub.number("start", positive=True)
        stop = sub.number("stop", positive=True)
        step = sub.number("step", positive=True)
        sub.done()
        if stop < start:
            raise sub.error("stop", f"expected stop >= start = {start}, found {stop}")
        steps = (stop - start) / step
        if steps >= MAX_FREQUENCIES:
            raise sub.error("step", f"expected at most {MAX_FREQUENCIES} frequencies, "
                            f"found (stop - start) / step = {steps:.6g}")
        n = round(steps)
        if abs(start + n * step - stop) > 1e-6 * step:
            raise sub.error("step", f"(stop - start) / step = {steps:g} is not a whole number")
        f = start + step * np.arange(n + 1)
    else:
        f = as_array(raw, (-1,), key, table.source)
    if f.size < 2 or np.any(f <= 0.0) or np.any(np.diff(f) <= 0.0):
        low = f" from {f.min():g}" if f.size else ""
        raise table.error("frequencies", f"expected at least 2 strictly increasing "
                          f"frequencies > 0 Hz, found {f.size} values{low}")
    if f.size > MAX_FREQUENCIES:
        raise table.error("frequencies", f"expected at most {MAX_FREQUENCIES} frequencies, "
                          f"found {f.size}")
    return f


def _input(t: Table, base_dir: Path) -> ExcitationInput:
    mount = t.string("mount")
    direction = t.string("direction", choices=_DIRECTIONS)
    given = [k for k in ("psd", "file", "terrain") if k in t]
    if len(given) != 1:
        raise t.error(None, "expected exactly one of psd, file, terrain, found "
                      + (", ".join(given) or "none"))
    psd: float | TabulatedPSD | TerrainPSD
    if "psd" in t:
        psd = t.number("psd", nonnegative=True)
    elif "file" in t:
        interp = t.string("interpolation", "linear", choices=_INTERPOLATION)
        psd = read_psd_csv(base_dir / t.string("file"), interp, t.key("file"))
    else:
        psd = TerrainPSD(_terrain_class(t), t.number("waviness", 2.0, positive=True),
                         t.number("scale", 1.0, nonnegative=True))
    track = t.string("track", None) if "track" in t else None
    delay = t.number("delay", nonnegative=True) if "delay" in t else None
    if delay is not None and track is None:
        raise t.error("delay", "a delay needs a track (inputs sharing a track are coherent)")
    t.done()
    return ExcitationInput(mount, direction, psd, track, delay, t.path)


def _terrain_class(t: Table) -> str:
    value = t.string("terrain")
    try:
        iso8608.class_coefficient(value)
    except ModelError as exc:
        raise t.error("terrain", str(exc)) from None
    return value.strip().upper()


# -- spectra -----------------------------------------------------------------------------


def input_psds(excitation: Excitation, frequencies: np.ndarray | None = None) -> np.ndarray:
    """Auto-spectra of the inputs on the grid.

    Parameters
    ----------
    excitation : Excitation
        With m inputs.
    frequencies : (n_f,) float [Hz], optional
        Default: the excitation's grid.

    Returns
    -------
    (n_f, m) float [(m/s^2)^2/Hz]
    """
    f = excitation.frequencies if frequencies is None else np.asarray(frequencies, float)
    if excitation.measured is not None:
        return np.einsum("fii->fi", _measured_on(excitation, f)).real
    if excitation.hull is not None:
        return np.einsum("fii->fi", excitation.hull.spectral_matrix(f)).real
    cols = []
    for item in excitation.inputs:
        if isinstance(item.psd, TabulatedPSD):
            cols.append(item.psd.evaluate(f))
        elif isinstance(item.psd, TerrainPSD):
            cols.append(item.psd.evaluate(f, float(excitation.speed or 0.0)))
        else:
            cols.append(np.full(f.shape, float(item.psd)))
    return np.stack(cols, axis=-1)


def input_delays(excitation: Excitation, longitudinal: dict[str, float]) -> np.ndarray:
    """Delay of each input on its track [s] (0 for inputs without a track): (m,) float.

    Parameters
    ----------
    excitation : Excitation
    longitudinal : dict
        Longitudinal coordinate [m] of each mount, by name.
    """
    tau = np.zeros(len(excitation.inputs))
    for track in {i.track for i in excitation.inputs if i.track is not None}:
        members = [j for j, i in enumerate(excitation.inputs) if i.track == track]
        s = {j: longitudinal[excitation.inputs[j].mount] for j in members}
        lead = max(s.values())
        for j in members:
            given = excitation.inputs[j].delay
            tau[j] = given if given is not None else (lead - s[j]) / float(excitation.speed)
    return tau


def input_spectral_matrix(excitation: Excitation, longitudinal: dict[str, float]) -> np.ndarray:
    """The input cross-spectral matrix S_in on the excitation's grid.

    Diagonal from the auto-spectra; fully coherent, delayed entries between inputs
    of one track (module docstring); zero elsewhere.

    Parameters
    ----------
    excitation : Excitation
        With n_f frequencies and m inputs.
    longitudinal : dict of str -> float [m]
        Longitudinal coordinate of each mount (:func:`cabdyn.lumped.random.mount_longitudinal`),
        for the geometric track delays.

    Returns
    -------
    (n_f, m, m) complex [(m/s^2)^2/Hz]
        Hermitian at every frequency.
    """
    if excitation.measured is not None:
        return excitation.measured
    if excitation.hull is not None:
        return excitation.hull.spectral_matrix(excitation.frequencies)
    g = input_psds(excitation)
    f = excitation.frequencies
    tracks = [i.track for i in excitation.inputs]
    same = np.array([[a is not None and a == b for b in tracks] for a in tracks])
    np.fill_diagonal(same, True)
    tau = input_delays(excitation, longitudinal)
    amp = np.sqrt(g[:, :, None] * g[:, None, :])
    phase = np.exp(-2j * np.pi * f[:, None, None] * (tau[:, None] - tau[None, :]))
    return np.where(same, amp * phase, 0.0)


def _measured_on(excitation: Excitation, f: np.ndarray) -> np.ndarray:
    """The measured matrix, which exists only on the recording's own grid."""
    grid = excitation.frequencies
    if f.shape != grid.shape or not np.allclose(f, grid, rtol=1e-12, atol=0.0):
        raise ModelError(f"{excitation.source or 'excitation'}: measured input spectra exist "
                         "only on the recording's frequency grid")
    return np.asarray(excitation.measured)
