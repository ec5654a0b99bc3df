"""Matplotlib charts of the cross-check (Agg canvas, files only).

matplotlib is imported lazily; every figure is drawn on its own Agg canvas with
a fixed size, DPI and layout and written without metadata, so that the same
input gives the same PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cabdyn.crosscheck import Comparison

_DPI = 100

#: A structural FE mode's column is shown in a heat map only if one of its cells
#: reaches this value; the others are collapsed into one column of row maxima.
CELL_SHOWN = 0.1


def _figure(figsize: tuple[float, float]):
    """A new figure that belongs to no backend and no pyplot state (nothing process-wide)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=_DPI)


def save_figure(fig, path: str | Path) -> Path:
    """Draw ``fig`` with Agg and write its RGB pixels as a PNG (:mod:`cabdyn.pngfile`: no
    metadata, the same pixels give the same bytes)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from cabdyn.pngfile import write_png

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return write_png(np.asarray(canvas.buffer_rgba())[..., :3], path)


def _text_width_in(texts: Sequence[str], points: float) -> float:
    """Width [in] of the longest text at ``points`` (0.6 em a character, generous)."""
    return max((len(t) for t in texts), default=0) * 0.6 * points / 72.0


def shown_columns(matrices: Sequence[np.ndarray], eligible: np.ndarray,
                  minimum: float = CELL_SHOWN) -> tuple[np.ndarray, np.ndarray]:
    """Heat-map columns kept and collapsed.

    Parameters
    ----------
    matrices : sequence of (p, n) float
        The matrices drawn with the same columns.
    eligible : (n,) bool
        FE modes that may be paired (always kept).
    minimum : float
        A column of a structural mode is kept when a cell of any matrix reaches it.

    Returns
    -------
    (kept (k,) int, collapsed (n - k,) int)
    """
    big = np.zeros(len(eligible), dtype=bool)
    for m in matrices:
        big |= np.asarray(m).max(axis=0) >= minimum
    keep = eligible | big
    return np.flatnonzero(keep), np.flatnonzero(~keep)


def heatmap_figure(
    mac: np.ndarray,
    *,
    row_labels: Sequence[str],
    col_labels: Sequence[str],
    title: str = "MAC (lumped x FE)",
    highlight: Sequence[tuple[int, int]] = (),
    muted: Sequence[int] = (),
    muted_note: str = "grey: not eligible for pairing",
):
    """The figure of :func:`mac_heatmap` (same parameters, no file).

    The layout is fixed from the label lengths (no layout pass), so labels have
    room by construction: columns are 0.5 in wide for tick labels of 7 points
    turned upright; the colour bar spans 0 to 1, the range of every matrix drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.patches import Rectangle

    mac = np.asarray(mac, dtype=float)
    p, n = mac.shape
    grey = np.zeros((p, n), dtype=bool)
    grey[:, np.asarray(muted, dtype=int)] = True
    left = _text_width_in(row_labels, 8) + 0.75
    bottom = _text_width_in(col_labels, 7) + 0.75
    width, height = left + 0.5 * n + 1.3, bottom + 0.5 * p + 0.6
    fig = _figure((max(width, 6.0), height))
    W, H = fig.get_size_inches()
    ax = fig.add_axes((left / W, bottom / H, 0.5 * n / W, 0.5 * p / H))
    cax = fig.add_axes(((left + 0.5 * n + 0.25) / W, bottom / H, 0.18 / W, 0.5 * p / H))
    im = ax.imshow(np.where(grey, np.nan, mac), vmin=0.0, vmax=1.0, cmap="Blues",
                   aspect="auto")
    ax.imshow(np.where(grey, 1.0, np.nan), vmin=0.0, vmax=4.0, cmap="Greys", aspect="auto")
    for i, j in zip(*np.nonzero(mac >= 0.005)):  # blank cells read as 0.00
        colour = "0.45" if grey[i, j] else "white" if mac[i, j] > 0.6 else "black"
        ax.text(j, i, f"{mac[i, j]:.2f}", ha="center", va="center", fontsize=7,
                color=colour, style="italic" if grey[i, j] else "normal")
    for i, j in highlight:
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, lw=2, ec="red"))
    ax.set_xticks(range(n), col_labels, rotation=90, fontsize=7)
    ax.set_yticks(range(p), row_labels, fontsize=8)
    ax.set_xlabel("FE mode" + (f"\n({muted_note})" if grey.any() else ""), fontsize=8)
    ax.set_ylabel("lumped mode")
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, cax=cax)
    return fig


def mac_heatmap(
    mac: np.ndarray,
    path: str | Path,
    *,
    row_labels: Sequence[str],
    col_labels: Sequence[str],
    title: str = "MAC (lumped x FE)",
    highlight: Sequence[tuple[int, int]] = (),
    muted: Sequence[int] = (),
    muted_note: str = "grey: not eligible for pairing",
) -> Path:
    """A heat map of a MAC matrix with its values written in the cells (below 0.005: blank).

    Parameters
    ----------
    mac : (p, n) float in [0, 1]
    path : str or Path
        PNG to write.
    row_labels, col_labels : sequences of str
        Tick labels (lumped modes, FE modes).
    title : str
    highlight : sequence of (row, column)
        Cells outlined (the pairs).
    muted : sequence of int
        Columns drawn grey with grey values: FE modes whose rigid part is too
        small to count (a structural mode's MAC on the 6-vectors can be near 1
        although its rigid motion is negligible).
    muted_note : str
        Explanation printed under the x axis when ``muted`` is not empty.

    Returns
    -------
    Path
        ``path``.
    """
    fig = heatmap_figure(mac, row_labels=row_labels, col_labels=col_labels, title=title,
                         highlight=highlight, muted=muted, muted_note=muted_note)
    return save_figure(fig, path)


def write_matrix_csv(matrix: np.ndarray, path: str | Path, *, row_labels: Sequence[str],
                     col_labels: Sequence[str]) -> Path:
    """A matrix as CSV: a header of column labels, one labelled row per line (%.6g)."""
    lines = [",".join(["lumped mode", *col_labels])]
    lines += [",".join([r, *(f"{v:.6g}" for v in row)])
              for r, row in zip(row_labels, np.asarray(matrix, float))]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def frequency_chart(
    comparison: Comparison,
    path: str | Path,
    *,
    reference: dict[str, Sequence[float]] | None = None,
    labels: Sequence[str] = (),
) -> Path:
    """Paired FE and lumped frequencies side by side, per lumped mode.

    Parameters
    ----------
    comparison : Comparison
    path : str or Path
    reference : dict of name to 6 frequencies [Hz], optional
        Extra series (published values), drawn as hollow markers.
    labels : sequence of str
        Names of the lumped modes for the x axis.

    Returns
    -------
    Path
        ``path``.
    """
    p = len(comparison.lumped_frequencies_hz)
    fe = np.full(p, np.nan)
    for pair in comparison.pairs:
        fe[pair.lumped] = comparison.fe_frequencies_hz[pair.fe]
    x = np.arange(p)
    series = [("lumped", comparison.lumped_frequencies_hz), ("FE (paired)", fe)]
    series += list((reference or {}).items())
    width = 0.8 / len(series)
    fig = _figure((8.0, 4.5))
    ax = fig.add_axes((0.09, 0.2, 0.88, 0.72))
    for k, (name, values) in enumerate(series):
        ax.bar(x + (k - (len(series) - 1) / 2) * width, np.asarray(values, float), width,
               label=name, hatch="//" if k >= 2 else None,
               fill=k < 2, edgecolor=f"C{k}")
    ax.set_xticks(x, labels or [f"{i + 1}" for i in x], rotation=20, fontsize=8)
    ax.set_ylabel("frequency [Hz]")
    ax.set_title("Mount modes: FE vs lumped")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return save_figure(fig, path)


def cross_check_charts(
    comparison: Comparison,
    folder: Path,
    *,
    lumped_labels: Sequence[str],
    columns: int,
    reference: dict[str, Sequence[float]] | None = None,
) -> dict[str, Path]:
    """The charts of a run: MAC, weighted MAC and energy-share heat maps, frequency chart,
    and the three full matrices as CSV.

    The heat maps show the first ``columns`` FE modes, of which the structural
    ones only where a cell of any of the three matrices reaches
    :data:`CELL_SHOWN`; the others are collapsed into a last column holding each
    row's maximum over them.  The CSV files hold every computed FE mode.

    Parameters
    ----------
    comparison : Comparison
    folder : Path
        Directory the PNGs are written to.
    lumped_labels : sequence of str
        Dominant motion of each lumped mode.
    columns : int
        FE modes considered for the heat maps (the first ``columns``).
    reference : dict of name to 6 frequencies [Hz], optional
        Published values for the frequency chart, per lumped mode.

    Returns
    -------
    dict of str to Path
        ``"mac"``, ``"weighted_mac"``, ``"energy_share"``, ``"frequencies"`` (PNG) and
        ``"mac_csv"``, ``"weighted_mac_csv"``, ``"energy_share_csv"``: file names
        relative to ``folder``.
    """
    c = comparison
    eligible = c.rigid_fraction[:columns] > c.threshold
    lumped_names = [f"{i + 1} {d}" for i, d in enumerate(lumped_labels)]
    matrices = (("mac", c.mac, "MAC (lumped x FE)"),
                ("weighted_mac", c.weighted_mac, "Mass-weighted MAC (lumped x FE)"),
                ("energy_share", c.energy_share, "Share of the lumped mode's kinetic energy "
                                                 "in each FE mode"))
    kept, folded = shown_columns([m[:, :columns] for _, m, _ in matrices], eligible)
    names = [f"{j + 1}" + ("" if eligible[j] else "s") for j in kept]
    muted = list(np.flatnonzero(~eligible[kept]))
    if folded.size:
        names.append(f"{folded.size} others")
        muted.append(len(kept))
    where = {int(j): k for k, j in enumerate(kept)}
    pairs = [(p.lumped, where[p.fe]) for p in c.pairs if p.fe in where]
    note = (f"s, grey: structural, rigid fraction <= {c.threshold:g}"
            + (f"; 'others': the row maxima over {folded.size} structural modes with every "
               f"cell < {CELL_SHOWN:g}" if folded.size else ""))
    charts = {}
    every = [f"{j + 1}" for j in range(c.mac.shape[1])]
    for key, matrix, title in matrices:
        shown = matrix[:, kept]
        if folded.size:
            shown = np.column_stack([shown, matrix[:, folded].max(axis=1)])
        charts[key] = mac_heatmap(shown, folder / f"{key}.png", row_labels=lumped_names,
                                  col_labels=names, highlight=pairs, title=title,
                                  muted=muted, muted_note=note)
        charts[f"{key}_csv"] = write_matrix_csv(matrix, folder / f"{key}.csv",
                                                row_labels=lumped_names, col_labels=every)
    charts["frequencies"] = frequency_chart(c, folder / "frequencies.png", reference=reference,
                                            labels=list(lumped_labels))
    return {k: v.relative_to(folder) for k, v in charts.items()}
