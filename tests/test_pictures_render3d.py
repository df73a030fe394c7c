"""Tests of btr.pictures.render3d: pictures of 3D packings and vertical slices."""
import os

import numpy as np
import pytest
from matplotlib import colormaps
from matplotlib.collections import EllipseCollection
from matplotlib.image import imread

import btr
from btr.cli import main
from btr.pictures import render3d
from btr.pictures.render3d import _Camera, project, slice_circles

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def make_packing(positions, radii, container):
    positions = np.asarray(positions, dtype=float)
    return btr.Packing(positions, radii, np.full(positions.shape, -2, dtype=np.int64),
                       {"container": container.to_dict()})


@pytest.fixture(scope="module")
def cubic():
    """Three layers of 4 x 4 unit spheres, simple cubic, in a Box(8, 8):
    centres at x, y in {1, 3, 5, 7}, z in {1, 3, 5}."""
    grid = np.arange(1.0, 8.0, 2.0)
    x, y, z = np.meshgrid(grid, grid, [1.0, 3.0, 5.0], indexing="ij")
    positions = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    return make_packing(positions, np.ones(len(positions)), btr.Box(8.0, 8.0))


@pytest.fixture(scope="module")
def hexagonal():
    """Two hexagonal (triangular) layers of unit spheres, the second in the
    hollows of the first, on an open floor."""
    rows = []
    for layer, z in enumerate((1.0, 1.0 + 2.0 * np.sqrt(2.0 / 3.0))):
        shift = np.array([1.0, 1.0 / np.sqrt(3.0)]) * layer
        for j in range(4):
            for i in range(5):
                rows.append([2.0 * i + j % 2 + shift[0], np.sqrt(3.0) * j + shift[1], z])
    return make_packing(rows, np.ones(len(rows)), btr.OpenFloor())


@pytest.fixture(scope="module")
def random_box():
    """Polydisperse spheres (radii in [0.3, 0.8]) placed at random without
    overlap (rejection) in a Box(10, 8)."""
    rng = np.random.default_rng(4)
    centres, radii = [], []
    for _ in range(20000):
        if len(radii) == 120:
            break
        r = rng.uniform(0.3, 0.8)
        c = np.array([rng.uniform(r, 10 - r), rng.uniform(r, 8 - r), rng.uniform(r, 6.0)])
        if radii and np.any(np.linalg.norm(np.array(centres) - c, axis=1)
                            < np.array(radii) + r):
            continue
        centres.append(c)
        radii.append(r)
    assert len(radii) == 120
    return make_packing(centres, radii, btr.Box(10.0, 8.0))


def axes_named(figure, label):
    matches = [ax for ax in figure.axes if ax.get_label() == label]
    assert len(matches) == 1, [ax.get_label() for ax in figure.axes]
    return matches[0]


def sphere_collection(ax):
    collections = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    assert len(collections) == 1
    return collections[0]


def saturation(image):
    rgb = image[..., :3]
    return rgb.max(axis=-1) - rgb.min(axis=-1)


# --- files ------------------------------------------------------------------


@pytest.mark.parametrize("view", ["orthographic", "perspective"])
@pytest.mark.parametrize("slice_y", [None, 4.0])
def test_png_has_the_requested_width_and_is_not_blank(tmp_path, random_box, view, slice_y):
    path = tmp_path / "spheres.png"
    figure = render3d(random_box, path, view=view, slice_y=slice_y, width_px=480)
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = imread(path)
    height = round(figure.get_size_inches()[1] * figure.dpi)
    assert image.shape[:2] == (height, 480)
    assert np.var(image[..., :3]) > 0.01
    assert saturation(image).max() > 0.3          # coloured spheres, not just lines
    assert os.listdir(tmp_path) == ["spheres.png"]  # no temporary file left
    labels = sorted(ax.get_label() for ax in figure.axes)
    expected = ["3d view", "colorbar"] + (["slice"] if slice_y is not None else [])
    assert labels == expected


def test_every_sphere_is_drawn_once_with_shading_layers(cubic, hexagonal):
    for packing in (cubic, hexagonal):
        flat = sphere_collection(axes_named(render3d(packing, width_px=300, shade=False),
                                            "3d view"))
        shaded = sphere_collection(axes_named(render3d(packing, width_px=300, shade=True),
                                              "3d view"))
        assert len(flat.get_offsets()) == packing.n
        assert len(shaded.get_offsets()) == 3 * packing.n


def test_other_formats_follow_the_extension(tmp_path, cubic):
    render3d(cubic, tmp_path / "c.pdf", width_px=300)
    render3d(cubic, tmp_path / "c.svg", width_px=300)
    assert (tmp_path / "c.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (tmp_path / "c.svg").read_bytes()[:2000]


def test_missing_directory_raises_and_leaves_no_file(tmp_path, cubic):
    with pytest.raises(OSError):
        render3d(cubic, tmp_path / "missing" / "c.png", width_px=200)
    assert os.listdir(tmp_path) == []


# --- colours ------------------------------------------------------------------


def test_colour_modes_change_the_colours(random_box):
    images = {}
    for mode in ("height", "radius", "order", "none"):
        figure = render3d(random_box, view="orthographic", color_by=mode, width_px=320)
        figure.canvas.draw()
        images[mode] = np.asarray(figure.canvas.buffer_rgba())[..., :3] / 255.0
    assert saturation(images["none"]).max() < 0.02   # greys only
    for mode in ("height", "radius", "order"):
        assert saturation(images[mode]).max() > 0.3
    for a, b in (("height", "radius"), ("height", "order"), ("radius", "order")):
        assert images[a].shape != images[b].shape or not np.allclose(images[a], images[b])


def test_height_colours_follow_the_centre_height(cubic):
    figure = render3d(cubic, color_by="height", shade=False, width_px=300)
    collection = sphere_collection(axes_named(figure, "3d view"))
    faces = collection.get_facecolors()
    drawn_heights = np.sort(np.unique(np.round(faces[:, 0], 6)))
    cmap = colormaps["viridis"]
    expected = np.sort(np.unique(np.round(cmap([0.0, 0.5, 1.0])[:, 0], 6)))
    np.testing.assert_allclose(drawn_heights, expected, atol=1e-6)
    assert axes_named(figure, "colorbar").get_xlabel() == "height of the centre"


def test_two_radii_get_a_legend_instead_of_a_colorbar(cubic):
    radii = np.where(np.arange(cubic.n) % 2, 0.5, 1.0)
    packing = make_packing(cubic.positions, radii, btr.Box(8.0, 8.0))
    figure = render3d(packing, color_by="radius", width_px=300)
    assert "colorbar" not in [ax.get_label() for ax in figure.axes]
    labels = [text.get_text() for legend in figure.legends for text in legend.get_texts()]
    assert labels == ["r = 0.5", "r = 1"]


# --- painter's order ----------------------------------------------------------


@pytest.mark.parametrize("view", ["orthographic", "perspective"])
@pytest.mark.parametrize("azimuth, front", [(-90.0, 0), (90.0, 1)])
def test_the_nearer_sphere_hides_the_farther_one(tmp_path, view, azimuth, front):
    # sphere 0 at y = 2, sphere 1 at y = 8, on the same line of sight for a
    # camera on the -y side (azimuth -90) or on the +y side (azimuth 90).
    # Drawing in index order would always show sphere 1 on top.
    packing = make_packing([[2.0, 2.0, 1.5], [2.0, 8.0, 1.5]], [1.0, 1.0], btr.Box(4.0, 10.0))
    path = tmp_path / "pair.png"
    figure = render3d(packing, path, view=view, color_by="order", elevation_deg=0.0,
                      azimuth_deg=azimuth, shade=False, width_px=400)
    ax = axes_named(figure, "3d view")
    collection = sphere_collection(ax)
    offsets = collection.get_offsets()
    radii = 0.5 * collection.get_widths()
    expected = colormaps["viridis"](float(front))[:3]
    other = colormaps["viridis"](float(1 - front))[:3]
    # the disk of the front sphere, found by its colour (not by the draw order)
    mine = np.flatnonzero(np.abs(collection.get_facecolors()[:, :3] - expected).max(axis=1)
                          < 1e-6)
    assert mine.size == 1
    centre = offsets[mine[0]]
    # both disks cover the centre of the front one
    assert np.all(np.linalg.norm(offsets - centre, axis=1) < 0.5 * radii)
    x_px, y_px = ax.transData.transform(centre)
    image = imread(path)
    pixel = image[round(image.shape[0] - y_px), round(x_px), :3]
    assert np.abs(pixel - expected).max() < 0.06, (pixel, expected)
    assert np.abs(pixel - other).max() > 0.3


def test_project_orders_far_to_near():
    points = [[0.0, 5.0, 0.0], [0.0, -5.0, 0.0], [0.0, 0.0, 0.0]]
    for view in ("orthographic", "perspective"):
        screen, screen_radii, order = project(points, [1.0, 1.0, 1.0], view, 0.0, -90.0,
                                              distance=20.0)
        assert order.tolist() == [0, 2, 1]
        assert np.allclose(screen, 0.0)
    # perspective: nearer spheres look larger, the one at the centre keeps its size
    _, screen_radii, _ = project(points, [1.0, 1.0, 1.0], "perspective", 0.0, -90.0,
                                 distance=20.0)
    assert screen_radii[0] < screen_radii[2] < screen_radii[1]
    assert screen_radii[2] == pytest.approx(20.0 / np.sqrt(399.0))


# --- slices ----------------------------------------------------------------------


def test_slice_draws_the_cut_circles_with_floor_and_walls(cubic):
    figure = render3d(cubic, view="orthographic", slice_y=1.5, width_px=400)
    ax = axes_named(figure, "slice")
    collection = sphere_collection(ax)
    # the plane y = 1.5 cuts only the 4 x 3 spheres centred at y = 1
    assert len(collection.get_offsets()) == 12
    np.testing.assert_allclose(collection.get_widths(), 2.0 * np.sqrt(1.0 - 0.25))
    assert sorted(map(tuple, collection.get_offsets())) == sorted(
        (x, z) for x in (1.0, 3.0, 5.0, 7.0) for z in (1.0, 3.0, 5.0))
    assert sorted(line.get_label() for line in ax.lines) == ["floor", "wall", "wall"]
    assert ax.get_aspect() == 1.0


def test_periodic_slice_cuts_images_across_the_edges():
    packing = make_packing([[4.0, 0.2, 1.0], [0.5, 4.0, 1.0]], [1.0, 1.0],
                           btr.PeriodicBox(8.0, 8.0))
    indices, _, radii = slice_circles(packing.positions, packing.radii, 7.6, 8.0)
    assert indices.tolist() == [0] and radii[0] == pytest.approx(0.8)
    figure = render3d(packing, slice_y=7.6, width_px=300)
    assert len(sphere_collection(axes_named(figure, "slice")).get_offsets()) == 1
    # sphere 1 crosses x = 0: the slice at y = 4 draws it and its image
    figure = render3d(packing, slice_y=4.0, width_px=300)
    ax = axes_named(figure, "slice")
    assert sorted(sphere_collection(ax).get_offsets()[:, 0].tolist()) == [0.5, 8.5]
    assert {line.get_label() for line in ax.lines} == {"floor", "periodic edge"}


def test_slice_that_misses_every_sphere_is_refused(cubic):
    with pytest.raises(btr.ConfigurationError, match="cuts no sphere"):
        render3d(cubic, slice_y=20.0)
    with pytest.raises(btr.ConfigurationError, match="cuts no sphere"):
        render3d(cubic, slice_y=2.0)   # tangent to the spheres at y = 1 and y = 3


# --- bad arguments --------------------------------------------------------------


@pytest.mark.parametrize("options, message", [
    ({"view": "fisheye"}, "unknown view"),
    ({"color_by": "bogus"}, "unknown color_by"),
    ({"color_by": None}, "unknown color_by"),
    ({"elevation_deg": 100.0}, "elevation_deg"),
    ({"elevation_deg": float("nan")}, "elevation_deg"),
    ({"azimuth_deg": "east"}, "azimuth_deg"),
    ({"slice_y": float("inf")}, "slice_y"),
    ({"width_px": 10}, "width_px"),
    ({"max_particles": 10}, "max_particles"),
])
def test_bad_arguments_are_configuration_errors(tmp_path, cubic, options, message):
    with pytest.raises(btr.ConfigurationError, match=message) as error:
        render3d(cubic, tmp_path / "x.png", **options)
    assert "\n" not in str(error.value)
    assert os.listdir(tmp_path) == []


def test_two_dimensional_packing_is_refused():
    packing = make_packing([[0.0, 1.0]], [1.0], btr.OpenFloor())
    with pytest.raises(btr.ConfigurationError, match="3D"):
        render3d(packing)


def test_empty_packing_draws_the_floor_only():
    packing = make_packing(np.zeros((0, 3)), np.zeros(0), btr.Box(5.0, 5.0))
    ax = axes_named(render3d(packing, width_px=200, color_by="none"), "3d view")
    assert not [c for c in ax.collections if isinstance(c, EllipseCollection)]
    assert "floor" in [patch.get_label() for patch in ax.patches]


# --- command line -------------------------------------------------------------------


def code_of(argv):
    try:
        return main(argv)
    except SystemExit as stop:  # argparse
        return stop.code


def test_cli_renders_a_3d_packing(tmp_path, capsys, random_box):
    random_box.save(tmp_path / "p.npz")
    out = tmp_path / "p.png"
    assert code_of(["render", str(tmp_path / "p.npz"), "-o", str(out), "--view",
                    "orthographic", "--slice-y", "4", "--elevation", "40", "--azimuth", "-30",
                    "--color-by", "radius", "--width-px", "360"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert imread(out).shape[1] == 360
    assert code_of(["render", str(tmp_path / "p.npz"), "-o", str(out), "--width-px", "300",
                    "-q"]) == 0   # defaults: perspective, coloured by height
    assert imread(out).shape[1] == 300


@pytest.mark.parametrize("extra, message", [
    (["--movie", "m.avi"], ".avi"),
    (["-o", "x.png", "--surface"], "--surface is for 2D packings"),
    (["-o", "x.png", "--slice-y", "50"], "cuts no sphere"),
    (["-o", "x.png", "--elevation", "-10"], "elevation"),
    (["-o", "x.png", "--view", "fisheye"], "invalid choice"),
])
def test_cli_bad_3d_options_are_one_line_errors(tmp_path, monkeypatch, capsys, cubic, extra,
                                                message):
    monkeypatch.chdir(tmp_path)
    cubic.save("c.npz")
    assert code_of(["render", "c.npz"] + extra) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert os.listdir(tmp_path) == ["c.npz"]


@pytest.mark.parametrize("extra, message", [
    (["--color-by", "height"], "--color-by height is for 3D packings"),
    (["--slice-y", "1"], "--slice-y is for 3D packings"),
    (["--view", "orthographic"], "--view is for 3D packings"),
])
def test_cli_3d_options_on_a_2d_packing_are_refused(tmp_path, monkeypatch, capsys, extra,
                                                    message):
    monkeypatch.chdir(tmp_path)
    make_packing([[1.0, 1.0], [3.0, 1.0]], [1.0, 1.0], btr.Box(4.0)).save("flat.npz")
    assert code_of(["render", "flat.npz", "-o", "x.png"] + extra) == 2
    assert message in capsys.readouterr().err
    assert os.listdir(tmp_path) == ["flat.npz"]
    # 2D pictures still work, with the 2D default colours
    assert code_of(["render", "flat.npz", "-o", "x.png", "--width-px", "200", "-q"]) == 0
    assert imread(tmp_path / "x.png").shape[1] == 200


# --- drums ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def drum_bed():
    """Unit spheres on a square grid in the lower half of Drum(6, depth 4)."""
    grid = [(x, y, z) for x in np.arange(-4.0, 4.1, 2.0) for y in (1.0, 3.0)
            for z in (1.5, 3.5) if np.hypot(x, z - 6.0) <= 5.0]
    return make_packing(grid, np.ones(len(grid)), btr.Drum(6.0, 4.0))


@pytest.mark.parametrize("view", ["perspective", "orthographic"])
def test_drum_is_drawn_as_its_cylinder(drum_bed, view):
    figure = render3d(drum_bed, view=view, width_px=500)
    ax = figure.axes[0]
    labels = [line.get_label() for line in ax.lines]
    assert labels.count("drum end") == 2 and labels.count("drum wall") == 2
    # no floor and no flat walls
    assert not [patch for patch in ax.patches if patch.get_label() in ("floor", "wall")]
    # the end circles of radius 6 around the axis (x 0, z 6) at y = 0 and 4
    camera = _Camera(drum_bed, view, 25.0, -60.0)
    angles = np.linspace(0.0, 2.0 * np.pi, 181)
    for line, y in zip([line for line in ax.lines if line.get_label() == "drum end"], (0.0, 4.0)):
        rim = np.column_stack([6.0 * np.cos(angles), np.full(181, y), 6.0 + 6.0 * np.sin(angles)])
        assert np.allclose(line.get_xydata(), camera.project(rim)[0])
    # the silhouette lines touch the outline of the projected cylinder: every
    # sampled wall point lies on one side of each line
    wall = np.array([(6.0 * np.cos(t), y, 6.0 + 6.0 * np.sin(t))
                     for t in np.linspace(0.0, 2.0 * np.pi, 721) for y in (0.0, 2.0, 4.0)])
    screen = camera.project(wall)[0]
    for line in [line for line in ax.lines if line.get_label() == "drum wall"]:
        (ax0, ay0), (ax1, ay1) = line.get_xydata()
        side = (ax1 - ax0) * (screen[:, 1] - ay0) - (ay1 - ay0) * (screen[:, 0] - ax0)
        scale = np.hypot(ax1 - ax0, ay1 - ay0) * 12.0
        assert side.max() <= 1e-3 * scale or side.min() >= -1e-3 * scale
    # the whole drum is in the picture, its top included
    x0, x1, y0, y1 = ax.get_xlim() + ax.get_ylim()
    assert np.all((screen[:, 0] >= x0) & (screen[:, 0] <= x1))
    assert np.all((screen[:, 1] >= y0) & (screen[:, 1] <= y1))


def test_drum_slice_shows_the_drum_circle(drum_bed):
    figure = render3d(drum_bed, slice_y=1.0, width_px=500)
    slice_ax = [ax for ax in figure.axes if ax.get_label() == "slice"][0]
    assert [patch for patch in slice_ax.patches if patch.get_label() == "drum wall"]
