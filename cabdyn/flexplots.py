"""Figures of the flexible-cab response: FE and lumped PSDs at a point, overlaid.

matplotlib is imported inside the function (``Figure`` without pyplot), so importing
this module costs nothing and sets no process-wide state.
"""

from __future__ import annotations

from pathlib import Path

from cabdyn.core.mounts import DOFS
from cabdyn.flexresponse import PointComparison

#: Pixels per inch of the figures (8 x 5 in: 960 x 600 pixels).
_DPI = 120


def point_figure(frequencies, pc: PointComparison, dof_names: tuple[str, ...],
                 weightings: tuple[str, ...] | None = None):
    """The figure of :func:`plot_point_comparison` (same parameters, no file).

    The layout is fixed (no layout pass): 8 x 5 in with margins that hold the two-line
    title, the axis labels and the tick labels of a log axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    def label(side: str, loc, k: int) -> str:
        text = f"{side}: RMS {loc.rms[k]:.3g}"
        if weightings is not None:
            text += f", {weightings[k]} {loc.weighted_rms[k]:.3g}"
        return text

    fig = Figure(figsize=(8.0, 5.0), dpi=_DPI)
    ax = fig.add_axes((0.10, 0.10, 0.87, 0.78))
    for k in range(3):
        line, = ax.plot(frequencies, pc.fe.psd[:, k],
                        label=f"{DOFS[k]} {dof_names[k]} " + label("FE", pc.fe, k))
        ax.plot(frequencies, pc.lumped.psd[:, k], "--", color=line.get_color(),
                label=f"{DOFS[k]} " + label("lumped", pc.lumped, k))
    ax.set_yscale("log")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD [(m/s$^2$)$^2$/Hz]")
    ax.grid(True, which="both", alpha=0.3)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi * 30.0)  # headroom for the legend above the peaks
    ax.legend(fontsize=7, ncol=3, loc="upper center",
              title="RMS" + (" and ISO 2631-1 weighted RMS" if weightings else "")
              + " [m/s$^2$]", title_fontsize=7)
    ax.set_title(f"Acceleration PSD at {pc.attachment.point.name}: flexible (FE) and rigid "
                 f"(lumped) cab\na_v {pc.fe.a_v:.3g} m/s$^2$ flexible, "
                 f"{pc.lumped.a_v:.3g} m/s$^2$ rigid", fontsize=10)
    return fig


def plot_point_comparison(frequencies, pc: PointComparison, dof_names: tuple[str, ...],
                          path: Path, weightings: tuple[str, ...] | None = None) -> Path:
    """Translational acceleration PSDs at one point, FE solid and lumped dashed.

    The legend gives each curve's RMS and, with ``weightings``, its ISO 2631-1 weighted
    RMS; the title gives both cabs' ``a_v``.

    Parameters
    ----------
    frequencies : (n_f,) float [Hz]
    pc : PointComparison
    dof_names : tuple of 6 str
    path : Path
        Output file (format from the suffix; a PNG is written without metadata by
        :mod:`cabdyn.pngfile`).
    weightings : tuple of 6 str, optional
        The ISO 2631-1 weighting of each DOF (``FlexResponse.weightings``).

    Returns
    -------
    Path
    """
    fig = point_figure(frequencies, pc, dof_names, weightings)
    if Path(path).suffix.lower() == ".png":
        from cabdyn.plots import save_figure

        return save_figure(fig, path)
    fig.savefig(path, metadata={"Software": None})
    return Path(path)
