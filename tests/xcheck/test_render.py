"""Off-screen mode-shape images, charts and ParaView files (headless)."""

from __future__ import annotations

import meshio
import numpy as np
import pytest
from PIL import Image

from cabdyn import export, plots, render
from cabdyn.core.kinematics import rigid_transform
from cabdyn.core.mounts import AxisLabels
from cabdyn.crosscheck import compare


@pytest.fixture
def modes(box_modes) -> render.ModeSet:
    return box_modes


def _pixels(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"))


def _drawn(img: np.ndarray) -> np.ndarray:
    """Pixels that are not the white background."""
    return np.any(img < 250, axis=-1)


@pytest.mark.parametrize("view", render.VIEWS)
def test_view_png_has_the_window_size_and_shows_the_cab(modes, tmp_path, view):
    path = render.render_view(modes, 0, view, tmp_path / f"{view}.png")
    img = _pixels(path)
    assert img.shape == (render.WINDOW_SIZE[1], render.WINDOW_SIZE[0], 3)
    # The box spans about half the window height: well over 5 % of the pixels are drawn.
    assert _drawn(img).mean() > 0.05
    # Coloured by displacement: many distinct colours, not one flat fill.
    colours = np.unique(img[_drawn(img)].reshape(-1, 3), axis=0)
    assert len(colours) > 100


def test_same_input_gives_identical_png_bytes(modes, tmp_path):
    a = render.render_view(modes, 1, "iso", tmp_path / "a.png")
    with render.Canvas() as canvas:
        canvas.image(modes, 0, "top")  # a different image first must not matter
        b = render.save_png(canvas.image(modes, 1, "iso"), tmp_path / "b.png")
    assert a.read_bytes() == b.read_bytes()


def test_kept_undeformed_cab_draws_what_a_fresh_window_draws(modes):
    # The canvas keeps the undeformed cab while the mesh stays the same and rebuilds it
    # when the mesh changes: images of the same mode after other modes, another view
    # and another mesh equal those of fresh windows, pixel for pixel.
    import dataclasses

    other = dataclasses.replace(modes, points=np.asarray(modes.points) * [1.0, 1.3, 0.8])
    fresh = {}
    for ms, key in ((modes, "a"), (other, "b")):
        with render.Canvas() as canvas:
            fresh[key] = canvas.image(ms, 1, "iso")
    with render.Canvas() as canvas:
        canvas.image(modes, 0, "side")
        got_a = canvas.image(modes, 1, "iso")
        got_b = canvas.image(other, 1, "iso")
        again_a = canvas.image(modes, 1, "iso")
    np.testing.assert_array_equal(got_a, fresh["a"])
    np.testing.assert_array_equal(got_b, fresh["b"])
    np.testing.assert_array_equal(again_a, fresh["a"])
    assert np.any(fresh["a"] != fresh["b"])  # the two meshes do draw differently


def test_views_differ_and_the_deformation_shows(modes, tmp_path):
    with render.Canvas() as canvas:
        front = canvas.image(modes, 1, "front")
        side = canvas.image(modes, 1, "side")
        rest = canvas.image(modes, 1, "front", phase=0.0)
    assert np.mean(np.any(front != side, axis=-1)) > 0.02
    # phase 0 draws the undeformed cab: a visible change against the deformed one.
    assert np.mean(np.any(front != rest, axis=-1)) > 0.01


def test_translucent_ghost_of_the_undeformed_cab_shows_round_the_deformed_one(modes):
    # Rolled 8 % of the diagonal, the box uncovers its light-grey ghost at the corners;
    # undeformed (phase 0), the ghost hides behind the cab.
    def ghost_share(img: np.ndarray) -> float:
        r, g, b = (img[..., k].astype(int) for k in range(3))
        grey = (abs(r - g) < 4) & (abs(g - b) < 4) & (r > 200) & (r < 250)
        return float(grey.mean())

    with render.Canvas() as canvas:
        rolled = ghost_share(canvas.image(modes, 0, "front"))
        still = ghost_share(canvas.image(modes, 0, "front", phase=0.0))
    assert rolled > 0.005
    assert rolled > 4 * still


def test_camera_follows_the_axis_labels():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    (pos, focal, up), _ = render.view_camera(pts, AxisLabels(), "front")
    assert up == (0.0, 1.0, 0.0)
    d = np.subtract(pos, focal)
    np.testing.assert_allclose(d / np.linalg.norm(d), [0.0, 0.0, 1.0])
    (pos, focal, up), _ = render.view_camera(pts, AxisLabels("y", "z", "x"), "side")
    assert up == (0.0, 0.0, 1.0)  # vertical axis z points up
    d = np.subtract(pos, focal)
    np.testing.assert_allclose(d / np.linalg.norm(d), [0.0, 1.0, 0.0])  # along lateral y
    with pytest.raises(ValueError, match="unknown view"):
        render.view_camera(pts, AxisLabels(), "bottom")


def test_render_modes_writes_views_sheets_and_gifs(modes, tmp_path):
    files = render.render_modes(modes, tmp_path, gif=True, gif_frames=4)
    names = sorted(p.name for p in files)
    assert names == sorted([f"mode_0{k}_{v}.png" for k in (3, 7) for v in render.VIEWS]
                           + ["mode_03_sheet.png", "mode_07_sheet.png",
                              "mode_03.gif", "mode_07.gif"])
    sheet = _pixels(tmp_path / "mode_03_sheet.png")
    w, h = render.WINDOW_SIZE
    assert sheet.shape == (2 * h + 2, 2 * w + 2, 3)
    gif = Image.open(tmp_path / "mode_07.gif")
    assert gif.n_frames == 4
    assert gif.size == render.GIF_SIZE


def test_mac_heatmap_and_frequency_chart(tmp_path):
    xyz = np.random.default_rng(0).uniform(-1, 1, (10, 3))
    M = np.eye(30)
    R = rigid_transform(xyz, xyz.mean(0)).reshape(30, 6)
    q = np.linalg.qr(np.random.default_rng(1).normal(size=(6, 6)))[0]
    c = compare(np.arange(1.0, 7.0), q, np.arange(1.0, 7.0) * 0.9, R @ q, M, R)
    heat = plots.mac_heatmap(c.mac, tmp_path / "mac.png", row_labels=list("abcdef"),
                             col_labels=list("123456"), highlight=[(0, 0)])
    chart = plots.frequency_chart(c, tmp_path / "f.png", reference={"ref": [1, 2, 3, 4, 5, 6]})
    for path in (heat, chart):
        img = _pixels(path)
        assert img.shape[0] > 200 and img.shape[1] > 300
        assert _drawn(img).mean() > 0.02
    again = plots.mac_heatmap(c.mac, tmp_path / "mac2.png", row_labels=list("abcdef"),
                              col_labels=list("123456"), highlight=[(0, 0)])
    assert heat.read_bytes() == again.read_bytes()


def test_xdmf_time_series_reads_back_with_frequencies_as_times(modes, tmp_path):
    path = export.write_xdmf(modes, tmp_path / "modes.xdmf")
    with meshio.xdmf.TimeSeriesReader(path) as reader:
        points, cells = reader.read_points_cells()
        np.testing.assert_allclose(points, modes.points)
        assert {c.type for c in cells} == {"quad", "line"}
        steps = [reader.read_data(k) for k in range(reader.num_steps)]
    np.testing.assert_allclose([t for t, _, _ in steps], modes.frequencies_hz)
    for k, (_, data, _) in enumerate(steps):
        np.testing.assert_allclose(data["displacement"], modes.displacements[k], rtol=1e-15)
        np.testing.assert_allclose(data["rotation"], modes.rotations[k], rtol=1e-15)


def test_xdmf_reads_in_vtk_as_one_time_dependent_grid(modes, tmp_path):
    # ParaView opens .xdmf with VTK's XDMF reader: one unstructured grid whose time
    # steps are the frequencies, with the mode's displacement at each step.
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

    reader = vtkXdmfReader()
    reader.SetFileName(str(export.write_xdmf(modes, tmp_path / "modes.xdmf")))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    np.testing.assert_allclose(times, modes.frequencies_hz)
    reader.UpdateTimeStep(times[1])
    grid = reader.GetOutputDataObject(0)
    assert grid.GetClassName() == "vtkUnstructuredGrid"
    assert grid.GetNumberOfPoints() == len(modes.points)
    assert grid.GetNumberOfCells() == sum(len(c) for k, c in modes.cells if k != "vertex")
    u = vtk_to_numpy(grid.GetPointData().GetArray("displacement"))
    np.testing.assert_allclose(u, modes.displacements[1])


def test_repeated_frequencies_give_strictly_increasing_times():
    t = export.mode_times(np.array([2.0, 5.0, 5.0, 5.0, 7.0]))
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(t, [2.0, 5.0, 5.0, 5.0, 7.0], rtol=1e-14)


def test_vtu_has_every_mode_as_point_data(modes, tmp_path):
    path = export.write_vtu(modes, tmp_path / "modes.vtu")
    mesh = meshio.read(path)
    for k in range(modes.count):
        name = export.field_name(modes, k)
        np.testing.assert_allclose(mesh.point_data[name], modes.displacements[k])
        np.testing.assert_allclose(mesh.point_data[name + "_rotation"], modes.rotations[k])
    assert export.field_name(modes, 0) == "mode_03_8.420Hz"


def test_heatmap_greys_out_muted_columns(tmp_path):
    # A structural mode can have MAC 1 on the 6-vectors; its column is drawn grey, so the
    # dark-blue area shrinks by that column's cells (here 6 of the 12 cells at MAC 1).
    m = np.zeros((6, 7))
    m[np.arange(6), np.arange(6)] = 1.0
    m[:, 6] = 1.0

    def dark_blue(path) -> int:
        img = _pixels(path).astype(int)
        return int(np.sum((img[..., 2] > 80) & (img[..., 0] < 40)))

    kw = dict(row_labels=list("abcdef"), col_labels=list("1234567"))
    plain = dark_blue(plots.mac_heatmap(m, tmp_path / "a.png", **kw))
    muted = dark_blue(plots.mac_heatmap(m, tmp_path / "b.png", muted=[6], **kw))
    assert muted == pytest.approx(plain / 2, rel=0.15)


def _with_markers(modes, mounts=(("m1", (0.0, 0.0, 2.0)),), points=()):
    import dataclasses

    from cabdyn.scene import Markers

    return dataclasses.replace(modes, markers=Markers(
        mounts=tuple((n, np.array(p)) for n, p in mounts),
        points=tuple((n, np.array(p)) for n, p in points)))


def _near(img, rgb, xy, radius=6, tol=40) -> int:
    """Pixels of colour ``rgb`` within ``radius`` of window point ``xy`` (origin lower left)."""
    h = img.shape[0]
    x, y = round(xy[0]), round(h - 1 - xy[1])
    patch = img[max(y - radius, 0):y + radius + 1, max(x - radius, 0):x + radius + 1].astype(int)
    return int(np.sum(np.all(np.abs(patch - np.array(rgb)) < tol, axis=-1)))


def test_mount_marker_sits_at_its_projected_position(modes):
    # The front view looks down -z (longitudinal) with y up and x to the right, orthographic
    # with a parallel scale of 1.05 times half the box diagonal (render.view_camera): a
    # point (x, y, z) lands at w/2 + (x - cx) s, h/2 + (y - cy) s, s = (h/2) / scale.
    from cabdyn.scene import MOUNT_RGB, POINT_RGB

    marked = _with_markers(modes, points=(("seat", (0.8, 1.2, 1.0)),))
    lo, hi = modes.points.min(0), modes.points.max(0)
    centre, scale = 0.5 * (lo + hi), 1.05 * 0.5 * np.linalg.norm(hi - lo)
    w, h = render.WINDOW_SIZE
    s = 0.5 * h / scale

    def pixel(p):
        return (w / 2 + (p[0] - centre[0]) * s, h / 2 + (p[1] - centre[1]) * s)

    with render.Canvas() as canvas:
        img = canvas.image(marked, 0, "front", phase=0.0)
        plain = canvas.image(modes, 0, "front", phase=0.0)
    assert _near(img, MOUNT_RGB, pixel((0.0, 0.0))) > 20  # a 16-pixel sphere: > 20 pixels
    assert _near(plain, MOUNT_RGB, pixel((0.0, 0.0))) == 0
    # the response point on the roof is drawn on the overlay, not hidden by the panels
    assert _near(img, POINT_RGB, pixel((0.8, 1.2))) > 10


def test_triad_is_drawn_in_the_lower_left_corner_with_the_axis_labels(modes):
    from cabdyn.scene import _TRIAD_RGB, axis_labels

    with render.Canvas() as canvas:
        img = canvas.image(modes, 0, "iso")
    with render.Canvas(triad=False) as canvas:
        bare = canvas.image(modes, 0, "iso")
    corner = (slice(img.shape[0] - 140, None), slice(0, 260))
    for rgb in _TRIAD_RGB:  # each arrow's colour appears there, and only with the triad
        assert np.sum(np.all(np.abs(img[corner].astype(int) - rgb) < 30, axis=-1)) > 30
        assert np.sum(np.all(np.abs(bare[corner].astype(int) - rgb) < 30, axis=-1)) == 0
    assert axis_labels(modes.axes) == ("x lateral", "y vertical", "z longitudinal")
    assert axis_labels(AxisLabels("y", "z", "x")) == ("x longitudinal", "y lateral",
                                                       "z vertical")


def test_colour_bar_spans_the_range_of_the_drawn_data(modes):
    # the displacement is drawn scaled to a largest nodal translation of 1, over 0 ... 1
    with render.Canvas() as canvas:
        canvas.image(modes, 1, "iso")
        (bar,) = canvas.plotter.scalar_bars.values()
        low, high = bar.GetLookupTable().GetRange()
    u = modes.displacements[1]
    drawn = np.linalg.norm(u, axis=1) / np.linalg.norm(u, axis=1).max()
    assert (low, high) == (0.0, drawn.max()) == (0.0, 1.0)
    assert drawn.min() == 0.0  # the bulge leaves the walls still: the bar's lower end is used
    fig = plots.heatmap_figure(np.array([[1.0, 0.2], [0.0, 0.7]]), row_labels=["a", "b"],
                               col_labels=["1", "2"])
    image = fig.axes[0].images[0]
    assert image.get_clim() == (0.0, 1.0)
    assert fig.axes[1].get_ylim() == (0.0, 1.0)


def test_deformation_scale_is_stated_and_is_the_drawn_factor(modes):
    # largest translation drawn = AMPLITUDE x the bounding-box diagonal
    diag = np.linalg.norm(np.ptp(modes.points, axis=0))
    peak = np.linalg.norm(modes.displacements[0], axis=1).max()
    assert modes.deformation_scale(0) == pytest.approx(render.AMPLITUDE * diag / peak,
                                                       rel=1e-12)
    assert modes.caption(0).endswith(
        f"deformation x {render.scale_text(modes.deformation_scale(0))}")
    assert render.scale_text(123.4) == "123" and render.scale_text(3.346) == "3.35"


def test_mount_labels_never_overlap():
    from cabdyn.scene import label_boxes

    anchors = np.random.default_rng(3).uniform(100, 140, (12, 2))  # a tight cluster
    texts = [f"mount-{k}" for k in range(12)]
    corners = label_boxes(anchors, texts, font_size=12)
    width = np.array([0.62 * 12 * len(t) + 4 for t in texts])
    for a in range(12):
        for b in range(a):
            apart_x = (corners[a, 0] >= corners[b, 0] + width[b]
                       or corners[b, 0] >= corners[a, 0] + width[a])
            apart_y = abs(corners[a, 1] - corners[b, 1]) >= 1.25 * 12 - 1e-9
            assert apart_x or apart_y


def test_worker_processes_draw_the_same_bytes_as_this_process(modes, tmp_path):
    from cabdyn.renderpool import RenderPool, submit_modes

    marked = _with_markers(modes)
    local = render.render_modes(marked, tmp_path / "here")
    with RenderPool(1) as pool:
        remote = submit_modes(pool, marked, tmp_path / "there", views=render.VIEWS).collect()
    assert [p.name for p in local] == [p.name for p in remote]
    for a, b in zip(local, remote):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_png_writer_round_trips_through_pillow(tmp_path):
    from cabdyn.pngfile import encode_png, write_png

    px = np.random.default_rng(0).integers(0, 256, (37, 53, 3), dtype=np.uint8)
    px[5:20, 5:40] = (10, 200, 30)  # flat areas as in a picture, and wrap-around differences
    path = write_png(px, tmp_path / "a.png")
    np.testing.assert_array_equal(_pixels(path), px)
    assert encode_png(px) == path.read_bytes()
    with pytest.raises(ValueError, match="uint8"):
        encode_png(px.astype(float))


def test_heatmap_keeps_eligible_and_large_columns_and_collapses_the_rest():
    m = np.zeros((6, 10))
    m[np.arange(6), np.arange(6)] = 0.9
    m[2, 8] = 0.3  # a structural mode with one large cell: kept
    m[1, 7] = 0.05  # below CELL_SHOWN: collapsed
    eligible = np.arange(10) < 6
    kept, folded = plots.shown_columns([m], eligible)
    assert list(kept) == [0, 1, 2, 3, 4, 5, 8]
    assert list(folded) == [6, 7, 9]


def test_paraview_files_carry_parts_and_the_marker_blocks(box_model, tmp_path):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

    from cabdyn import pipeline

    result = pipeline.analyse(box_model, count=8)
    folder = tmp_path / "pv"
    folder.mkdir()
    written = export.write_paraview(result.mode_set(), result.model, folder)
    assert {p.name for p in written} == {"modes.xdmf", "modes.h5", "modes.vtu", "mounts.vtu",
                                         "point_masses.vtu", "cab.vtm", "parts.csv"}
    vtu = meshio.read(folder / "modes.vtu")
    np.testing.assert_array_equal(np.concatenate(vtu.cell_data["part"]), 0)  # one shell set
    np.testing.assert_allclose(np.concatenate(vtu.cell_data["thickness_m"]), 0.002)
    mounts = meshio.read(folder / "mounts.vtu")
    np.testing.assert_allclose(mounts.points, [[0, 0, 0], [1.6, 0, 0], [0, 0, 2], [1.6, 0, 2]])
    np.testing.assert_allclose(mounts.point_data["stiffness_npm"][0], [2e5, 6e5, 3e5])
    masses = meshio.read(folder / "point_masses.vtu")
    np.testing.assert_allclose(masses.point_data["mass_kg"], [80.0])
    # the XML only describes; the arrays are binary in the HDF5 file
    assert (folder / "modes.xdmf").stat().st_size < (folder / "modes.h5").stat().st_size / 5
    reader = vtkXdmfReader()
    reader.SetFileName(str(folder / "modes.xdmf"))
    reader.Update()
    part = vtk_to_numpy(reader.GetOutputDataObject(0).GetCellData().GetArray("thickness_m"))
    np.testing.assert_allclose(part, 0.002)
    assert (folder / "parts.csv").read_text().splitlines()[1] == "0,skin,shell,0.002,0"
    again = tmp_path / "again"
    again.mkdir()
    export.write_paraview(result.mode_set(), result.model, again)
    for name in ("modes.xdmf", "modes.h5", "modes.vtu", "mounts.vtu"):  # no time stamps
        assert (folder / name).read_bytes() == (again / name).read_bytes(), name
