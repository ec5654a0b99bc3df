"""Off-screen images of mode shapes (pyvista / VTK, no display needed).

Each image shows the deformed cab coloured by the displacement magnitude (the
mode scaled so that its largest nodal translation is 1) over the outline of the
undeformed cab, the mounts, point masses and response points and an axis
triad (:mod:`cabdyn.scene`), with the mode number, frequency, dominant motion
and the drawn deformation scale in the title.  The views follow the model's
axis labels: the vertical axis points up; "front" looks along the longitudinal
axis at the front of the cab, "side" along the lateral axis, "top" down the
vertical axis.

The window size and the camera are fixed by the undeformed geometry only, so
the same input gives the same image, and the PNG bytes are those of the pixels
only (:mod:`cabdyn.pngfile`).  pyvista is imported lazily.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cabdyn.core.mounts import AxisLabels
from cabdyn.core.progress import Progress, no_progress
from cabdyn.pngfile import write_png
from cabdyn.scene import Markers

#: The views rendered by default, in the thesis's order (isometric, front, side, top).
VIEWS: tuple[str, ...] = ("iso", "front", "side", "top")

#: Image size of one view [pixels]; the four-view sheet is twice as wide and high.
WINDOW_SIZE: tuple[int, int] = (800, 600)

#: Frame size of the animated GIFs [pixels].
GIF_SIZE: tuple[int, int] = (480, 360)

#: Largest drawn displacement as a fraction of the cab's bounding-box diagonal.
AMPLITUDE = 0.08

_AXIS = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True, eq=False)
class ModeSet:
    """Mode shapes on a mesh, ready to draw or export.

    Attributes
    ----------
    points : (n, 3) float [m]
        Node coordinates.
    cells : tuple of (str, (m, k) int)
        meshio-style cell blocks (``"quad"``, ``"triangle"``, ``"line"``; other
        types are ignored when drawing).
    displacements : (n_modes, n, 3) float
        Nodal translations of each mode (any scaling).
    frequencies_hz : (n_modes,) float [Hz]
    labels : tuple of str
        Dominant motion of each mode ("pitch + bounce", "structural").
    numbers : (n_modes,) int
        Mode numbers shown in titles and file names (1-based).
    axes : AxisLabels
    rotations : (n_modes, n, 3) float or None
        Nodal rotations, exported to ParaView when given.
    kind : str
        First word of titles and file names ("Mode", "Lumped mode").
    markers : Markers
        Mounts, point masses and response points to mark.
    """

    points: np.ndarray
    cells: tuple[tuple[str, np.ndarray], ...]
    displacements: np.ndarray
    frequencies_hz: np.ndarray
    labels: tuple[str, ...]
    numbers: np.ndarray
    axes: AxisLabels = field(default_factory=AxisLabels)
    rotations: np.ndarray | None = None
    kind: str = "Mode"
    markers: Markers = field(default_factory=Markers)

    @property
    def count(self) -> int:
        """Number of modes."""
        return len(self.frequencies_hz)

    def title(self, i: int) -> str:
        """``"Mode 3: 8.42 Hz, roll"`` for mode index ``i``."""
        return f"{self.kind} {self.numbers[i]}: {self.frequencies_hz[i]:.2f} Hz, {self.labels[i]}"

    def deformation_scale(self, i: int) -> float:
        """Factor on mode ``i``'s displacements as drawn (the largest becomes
        :data:`AMPLITUDE` times the bounding-box diagonal)."""
        pts = np.asarray(self.points, dtype=float)
        diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0
        peak = float(np.linalg.norm(np.asarray(self.displacements[i], float), axis=1).max())
        return AMPLITUDE * diag / peak if peak > 0.0 else 0.0

    def caption(self, i: int) -> str:
        """``"Mode 3: 8.42 Hz, roll; deformation x 120"``."""
        return f"{self.title(i)}; deformation x {scale_text(self.deformation_scale(i))}"

    def stem(self, i: int) -> str:
        """File-name stem of mode index ``i`` (``"mode_03"``, ``"lumped_mode_03"``)."""
        return f"{self.kind.lower().replace(' ', '_')}_{int(self.numbers[i]):02d}"


def scale_text(scale: float) -> str:
    """A deformation factor in three significant digits, whole numbers from 100 on."""
    return f"{scale:.0f}" if scale >= 100.0 else f"{scale:.3g}"


def view_camera(points: np.ndarray, axes: AxisLabels, view: str) -> tuple:
    """Camera position, focal point and view-up vector of a named view.

    Parameters
    ----------
    points : (n, 3) float [m]
    axes : AxisLabels
    view : {"iso", "front", "side", "top"}

    Returns
    -------
    (position (3,), focal point (3,), view up (3,)) and the parallel scale [m]
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo)) or 1.0
    e = np.eye(3)
    lat, ver, lon = (e[_AXIS[a]] for a in (axes.lateral, axes.vertical, axes.longitudinal))
    directions = {
        "front": (lon, ver),
        "side": (lat, ver),
        "top": (ver, lon),
        "iso": ((lon + lat + ver) / np.sqrt(3.0), ver),
    }
    if view not in directions:
        raise ValueError(f"unknown view {view!r}; views are {', '.join(directions)}")
    d, up = directions[view]
    position = centre + 4.0 * radius * d
    return (tuple(position), tuple(centre), tuple(up)), 1.05 * radius


def _pyvista():
    import pyvista as pv

    return pv


def _unit_mode(u: np.ndarray) -> np.ndarray:
    """Displacements scaled so that the largest nodal translation is 1."""
    peak = float(np.linalg.norm(u, axis=1).max())
    return u / peak if peak > 0.0 else u


def _draw(pv, plotter, modes: ModeSet, i: int, view: str, *, phase: float = 1.0,
          font_size: int = 14, triad: bool = True) -> None:
    """Add the deformed cab, the markers, the triad and the title of mode ``i`` to the
    active renderer (over the undeformed cab, drawn by the caller)."""
    from cabdyn import scene

    pts = np.asarray(modes.points, dtype=float)
    u = _unit_mode(np.asarray(modes.displacements[i], dtype=float))
    (position, focal, up), scale = view_camera(pts, modes.axes, view)
    diag = 2.0 * scale / 1.05
    deformed = scene.grid(pv, pts + phase * AMPLITUDE * diag * u, modes.cells)
    deformed.point_data["|u|"] = np.linalg.norm(u, axis=1)
    plotter.add_mesh(deformed, scalars="|u|", cmap="viridis", clim=(0.0, 1.0), line_width=3,
                     show_edges=False, ambient=0.35, diffuse=0.65, specular=0.0,
                     scalar_bar_args={"title": "displacement\n(relative)", "n_labels": 3,
                                      "fmt": "%.1f", "title_font_size": font_size,
                                      "label_font_size": font_size, "vertical": True,
                                      "position_x": 0.87, "position_y": 0.2,
                                      "width": 0.06, "height": 0.6})
    head = f"{modes.title(i)}  [{view}]"
    if phase != 0.0:
        head += f"\ndeformation x {scale_text(abs(phase) * modes.deformation_scale(i))}"
    w, h = plotter.window_size
    scene.add_text(plotter, head, (8, h - 8), font_size=font_size + 4, align="top-left",
                   name="title")
    legend = modes.markers.legend()
    if legend:
        scene.add_text(plotter, legend, (w - 8, 8), font_size=max(font_size - 1, 8),
                       align="bottom-right", rgb=(51, 51, 51), name="legend")
    _set_camera(plotter, position, focal, up, scale)
    scene.add_markers(plotter, modes.markers, names=view == "iso",
                      font_size=font_size)  # placed with the camera set
    if triad:
        scene.add_triad(plotter, scene.axis_labels(modes.axes), plotter.renderer.GetActiveCamera(),
                        font_size=max(font_size - 2, 8))


def _set_camera(plotter, position, focal, up, scale: float) -> None:
    """Fix the active renderer's camera (orthographic) independently of the actors."""
    cam = plotter.renderer.GetActiveCamera()
    cam.SetFocalPoint(*focal)
    cam.SetPosition(*position)
    cam.SetViewUp(*up)
    cam.ParallelProjectionOn()
    cam.SetParallelScale(scale)
    plotter.renderer.ResetCameraClippingRange()
    plotter.camera_set = True


#: A one-quad scene drawn once in every new window before its first picture.
_WARM_UP = ModeSet(points=np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]),
                   cells=(("quad", np.array([[0, 1, 2, 3]])),),
                   displacements=np.array([[[0.0, 0, 1]] * 4]), frequencies_hz=np.array([1.0]),
                   labels=("warm-up",), numbers=np.array([1]),
                   markers=Markers(mounts=(("m", np.zeros(3)),)))


def _same_mesh(a: ModeSet, b: ModeSet) -> bool:
    """Whether two mode sets draw the same undeformed cab (points and cells)."""
    if a.points is b.points and a.cells is b.cells:
        return True
    return (np.array_equal(a.points, b.points) and len(a.cells) == len(b.cells)
            and all(ka == kb and np.array_equal(ca, cb)
                    for (ka, ca), (kb, cb) in zip(a.cells, b.cells)))


class Canvas:
    """One off-screen VTK window reused for many images of the same size.

    The undeformed cab (translucent walls and outline) stays in the scene for every
    image of the same mesh; everything else (deformed cab, colour bar, markers, triad,
    texts) is removed after each image and the camera is set anew, so the pixels
    depend only on what is drawn, not on the images before: an image equals the one
    a fresh window draws (tested).  Use as a context manager.

    Parameters
    ----------
    window_size : (int, int) [pixels]
    opaque : bool
        Leave out the translucent walls of the undeformed cab (its outline stays).
    triad : bool
        Draw the axis triad.
    """

    def __init__(self, window_size: tuple[int, int] = WINDOW_SIZE, *, opaque: bool = False,
                 triad: bool = True) -> None:
        self.pv = _pyvista()
        self.plotter = self.pv.Plotter(off_screen=True, window_size=list(window_size))
        self.plotter.set_background("white")
        # Software rendering (llvmpipe) pays per sample: no multisampling and plain
        # blending of the faint walls (no order-independent pass) draw 45 % faster;
        # orthographic views of flat panels lose little to either.
        self.plotter.disable_anti_aliasing()
        self.plotter.renderer.SetUseOIT(False)
        self.opaque = opaque
        self.triad = triad
        self._warm = False
        self._base: tuple[ModeSet, list] | None = None  # (mode set, its undeformed actors)

    def __enter__(self) -> Canvas:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the window."""
        self.plotter.close()

    def _undeformed(self, modes: ModeSet) -> list:
        """The undeformed cab of ``modes``' mesh in the scene (its actors), built once per
        mesh: walls and outline are kept while the images show the same mesh."""
        from cabdyn.scene import add_undeformed, outline

        if self._base is not None and _same_mesh(self._base[0], modes):
            return self._base[1]
        pl = self.plotter
        self._base = None  # until the new one is complete
        pl.clear_actors()
        pts = np.asarray(modes.points, dtype=float)
        add_undeformed(pl, self.pv, pts, modes.cells, outline(self.pv, pts, modes.cells),
                       opaque=self.opaque)
        self._base = (modes, list(pl.renderer.actors.values()))
        return self._base[1]

    def image(self, modes: ModeSet, i: int, view: str, phase: float = 1.0,
              font_size: int = 14) -> np.ndarray:
        """RGB pixels ``(height, width, 3) uint8`` of mode index ``i`` in ``view``."""
        if not self._warm:  # the first frame of a window draws its text slightly differently
            self._warm = True
            self.image(_WARM_UP, 0, "iso", 1.0, font_size)
        pl = self.plotter
        pl.suppress_rendering = True  # one render per image, not one per actor
        try:
            base = self._undeformed(modes)
            for actor in [a for a in pl.renderer.actors.values()
                          if not any(a is b for b in base)]:
                pl.remove_actor(actor, render=False)
            for name in list(pl.scalar_bars.keys()):
                pl.remove_scalar_bar(name, render=False)
            _draw(self.pv, pl, modes, i, view, phase=phase, font_size=font_size,
                  triad=self.triad)
        finally:
            pl.suppress_rendering = False
        pl.render()
        return np.asarray(pl.screenshot(return_img=True))[..., :3].copy()


def save_png(pixels: np.ndarray, path: str | Path) -> Path:
    """Write RGB pixels as a PNG without metadata (same pixels, same bytes).

    Parameters
    ----------
    pixels : (h, w, 3) uint8
    path : str or Path

    Returns
    -------
    Path
    """
    return write_png(pixels, path)


def tile(images: Sequence[np.ndarray], columns: int = 2) -> np.ndarray:
    """Tile equally sized images row by row, with a 2-pixel grey gutter.

    Parameters
    ----------
    images : sequence of (h, w, 3) uint8
    columns : int

    Returns
    -------
    (rows h + (rows - 1) 2, columns w + (columns - 1) 2, 3) uint8
    """
    h, w, _ = images[0].shape
    rows = -(-len(images) // columns)
    gap = 2
    sheet = np.full((rows * h + (rows - 1) * gap, columns * w + (columns - 1) * gap, 3), 160,
                    dtype=np.uint8)
    for k, img in enumerate(images):
        r, c = divmod(k, columns)
        sheet[r * (h + gap):r * (h + gap) + h, c * (w + gap):c * (w + gap) + w] = img
    return sheet


def render_view(modes: ModeSet, i: int, view: str, path: str | Path,
                window_size: tuple[int, int] = WINDOW_SIZE, *, opaque: bool = False) -> Path:
    """One PNG of mode index ``i`` in ``view`` (a fresh window; see :class:`Canvas`).

    Parameters
    ----------
    modes : ModeSet
    i : int
        Mode index (0-based into ``modes``).
    view : {"iso", "front", "side", "top"}
    path : str or Path
        The PNG to write.
    window_size : (int, int) [pixels]
    opaque : bool
        See :class:`Canvas`.

    Returns
    -------
    Path
    """
    with Canvas(window_size, opaque=opaque) as canvas:
        return save_png(canvas.image(modes, i, view), path)


def render_gif(modes: ModeSet, i: int, path: str | Path, view: str = "iso",
               frames: int = 16, canvas: Canvas | None = None) -> Path:
    """An animated GIF of mode index ``i`` oscillating through one period.

    Parameters
    ----------
    modes : ModeSet
    i : int
        Mode index (0-based into ``modes``).
    path : str or Path
    view : {"iso", "front", "side", "top"}
    frames : int
        Frames per period (phases ``sin(2 pi k / frames)``), 80 ms each.
    canvas : Canvas, optional
        A window of :data:`GIF_SIZE` to reuse (a fresh one when omitted).

    Returns
    -------
    Path
    """
    from PIL import Image

    own = canvas is None
    canvas = canvas or Canvas(GIF_SIZE)
    try:
        images = [Image.fromarray(canvas.image(modes, i, view, phase=float(ph), font_size=10))
                  for ph in np.sin(2.0 * np.pi * np.arange(frames) / frames)]
    finally:
        if own:
            canvas.close()
    images[0].save(path, save_all=True, append_images=images[1:], duration=80, loop=0)
    return Path(path)


def render_overview(modes: ModeSet, path: str | Path, view: str = "iso",
                    columns: int = 3, *, opaque: bool = False) -> Path:
    """Every mode of ``modes`` in one ``view``, tiled ``columns`` wide into one PNG.

    Returns
    -------
    Path
        ``path``.
    """
    with Canvas(WINDOW_SIZE, opaque=opaque) as canvas:
        images = [canvas.image(modes, i, view) for i in range(modes.count)]
    return save_png(tile(images, columns), path)


def render_modes(
    modes: ModeSet,
    out: str | Path,
    *,
    views: Sequence[str] = VIEWS,
    sheet: bool = True,
    gif: bool = False,
    gif_frames: int = 16,
    opaque: bool = False,
    progress: Progress = no_progress,
) -> list[Path]:
    """Render every mode of ``modes`` into ``out``.

    Files are ``mode_NN_<view>.png``, ``mode_NN_sheet.png`` (the views tiled
    2 x 2) and, with ``gif``, ``mode_NN.gif``.

    Parameters
    ----------
    modes : ModeSet
    out : str or Path
        Directory (created when missing).
    views : sequence of str
        Out of :data:`VIEWS`.
    sheet : bool
        Also write the views tiled into one sheet per mode.
    gif : bool
    gif_frames : int
    opaque : bool
        See :class:`Canvas`.
    progress : callable
        Called as ``progress(done, total, "rendering modes")`` after each mode.

    Returns
    -------
    list of Path
        The files written, in order.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with Canvas(WINDOW_SIZE, opaque=opaque) as canvas:
        gif_canvas = Canvas(GIF_SIZE, opaque=opaque) if gif else None
        try:
            for i in range(modes.count):
                stem = modes.stem(i)
                images = [canvas.image(modes, i, v) for v in views]
                written.extend(save_png(img, out / f"{stem}_{v}.png")
                               for img, v in zip(images, views))
                if sheet:
                    written.append(save_png(tile(images), out / f"{stem}_sheet.png"))
                if gif_canvas is not None:
                    written.append(render_gif(modes, i, out / f"{stem}.gif", frames=gif_frames,
                                               canvas=gif_canvas))
                progress(i + 1, modes.count, "rendering modes")
        finally:
            if gif_canvas is not None:
                gif_canvas.close()
    return written
