"""Growth movies."""
import os

import numpy as np
import pytest
from PIL import Image

import btr
from btr.cli import main
from btr.pictures import movie


def test_gif_has_the_frames_in_deposition_order(tmp_path, small_heap):
    path = tmp_path / "growth.gif"
    assert movie(small_heap, path, frames=8, width_px=300) == 8
    with Image.open(path) as image:
        assert image.n_frames == 8
        image.seek(0)
        first = image.convert("L").histogram()
        image.seek(7)
        last = image.convert("L").histogram()
    # more of the picture is covered by disks at the end than at the start
    assert sum(last[:250]) > sum(first[:250])
    assert [p.name for p in tmp_path.iterdir()] == ["growth.gif"]


def test_bad_movie_requests_leave_no_file(tmp_path, small_heap):
    with pytest.raises(btr.ConfigurationError, match="gif"):
        movie(small_heap, tmp_path / "growth.avi")
    with pytest.raises(btr.ConfigurationError):
        movie(small_heap, tmp_path / "growth.gif", frames=0)
    assert list(tmp_path.iterdir()) == []


def test_render_command_writes_a_movie(tmp_path, small_heap, capsys):
    small_heap.save(tmp_path / "heap.npz")
    code = main(["render", str(tmp_path / "heap.npz"), "--movie", str(tmp_path / "m.gif"),
                 "--frames", "5"])
    assert code == 0 and (tmp_path / "m.gif").exists()
    assert main(["render", str(tmp_path / "heap.npz")]) == 2


# --- 3D ----------------------------------------------------------------------

def _packing3d(positions, radii, container):
    positions = np.asarray(positions, dtype=np.float64)
    return btr.Packing(positions, np.asarray(radii, dtype=np.float64),
                       np.full((len(positions), 3), -1, dtype=np.int64),
                       {"container": container.to_dict()})


@pytest.fixture(scope="module")
def cubic_bed():
    """4 layers of 6 x 6 spheres of radius 0.5 on a simple cubic lattice in a
    6 x 6 box, deposited layer by layer (no engine run: no compilation)."""
    i, j, k = np.meshgrid(np.arange(6), np.arange(6), np.arange(4), indexing="ij")
    order = np.lexsort((j.ravel(), i.ravel(), k.ravel()))   # layer by layer
    centres = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1)[order] + 0.5
    return _packing3d(centres, np.full(len(centres), 0.5), btr.Box(6.0, 6.0))


def _frames_rgb(path):
    with Image.open(path) as image:
        size, frames = image.size, []
        for k in range(image.n_frames):
            image.seek(k)
            frames.append(np.asarray(image.convert("RGB"), dtype=np.int64))
    return size, frames


def _coloured(rgb):
    """Pixels of a saturated colour (spheres; not the white background, the
    grey floor and walls, the black text or the outlines)."""
    return rgb.max(axis=2) - rgb.min(axis=2) > 30


def test_3d_gif_has_the_frames_and_the_spheres_grow(tmp_path, cubic_bed):
    path = tmp_path / "growth3d.gif"
    assert movie(cubic_bed, path, frames=6, width_px=240) == 6
    (width, height), frames = _frames_rgb(path)
    assert len(frames) == 6 and width == 240 and 100 < height < 480
    covered = [int(_coloured(frame).sum()) for frame in frames]
    # frame 0 shows 24 of the 144 spheres, the last frame all of them
    assert 0 < covered[0] < 0.6 * covered[-1]
    assert covered == sorted(covered)
    assert [p.name for p in tmp_path.iterdir()] == ["growth3d.gif"]


def test_3d_frames_share_the_final_axes_limits(tmp_path):
    """Spheres deposited left to right along x, seen from the front: the
    first frame shows only the leftmost sphere, where the last frame has it
    (axes fitted to each frame would put it in the middle, larger)."""
    n = 8
    centres = np.stack([3.0 * np.arange(n) + 1.0, np.zeros(n), np.ones(n)], axis=1)
    row = _packing3d(centres, np.ones(n), btr.OpenFloor())
    path = tmp_path / "row.gif"
    assert movie(row, path, frames=n, width_px=400, view="orthographic", elevation_deg=0.0,
                 azimuth_deg=-90.0, color_by="order") == n
    (width, _), frames = _frames_rgb(path)
    first, last = _coloured(frames[0]), _coloured(frames[-1])
    columns = np.flatnonzero(first.any(axis=0))
    assert columns.size and columns.max() < width / 4         # the left sphere only
    assert (first & last).sum() > 0.95 * first.sum()          # at the same place
    assert last.sum() > 0.8 * n * first.sum()


def test_3d_orthographic_and_perspective_movies_differ(tmp_path, cubic_bed):
    a, b = tmp_path / "o.gif", tmp_path / "p.gif"
    movie(cubic_bed, a, frames=2, width_px=160, view="orthographic", shade=False)
    movie(cubic_bed, b, frames=2, width_px=160, view="perspective", shade=False)
    (_, [_, last_a]), (_, [_, last_b]) = _frames_rgb(a), _frames_rgb(b)
    assert last_a.shape != last_b.shape or np.abs(last_a - last_b).max() > 0


@pytest.mark.parametrize("options, message", [
    ({"view": "fisheye"}, "view"),
    ({"elevation_deg": 100.0}, "elevation"),
    ({"azimuth_deg": float("nan")}, "azimuth"),
    ({"color_by": "heat"}, "color_by"),
    ({"frames": 0}, "frames"),
    ({"width_px": 10}, "width_px"),
])
def test_bad_3d_movie_requests_leave_no_file(tmp_path, cubic_bed, options, message):
    with pytest.raises(btr.ConfigurationError, match=message):
        movie(cubic_bed, tmp_path / "m.gif", **options)
    assert list(tmp_path.iterdir()) == []


def test_camera_options_are_refused_for_2d(tmp_path, small_heap):
    with pytest.raises(btr.ConfigurationError, match="view is for 3D"):
        movie(small_heap, tmp_path / "m.gif", view="orthographic")
    with pytest.raises(btr.ConfigurationError, match="radius"):
        movie(small_heap, tmp_path / "m.gif", color_by="height")
    assert list(tmp_path.iterdir()) == []


def test_render_command_writes_a_3d_movie(tmp_path, cubic_bed, capsys):
    cubic_bed.save(tmp_path / "bed.npz")
    out = tmp_path / "bed.gif"
    assert main(["render", str(tmp_path / "bed.npz"), "--movie", str(out), "--frames", "4",
                 "--fps", "5", "--view", "orthographic", "--elevation", "60",
                 "--azimuth", "-30", "--color-by", "order"]) == 0
    assert f"wrote {out} (4 frames)" in capsys.readouterr().out
    with Image.open(out) as image:
        assert image.n_frames == 4 and image.size[0] == 800
    # a picture and a movie in one command
    assert main(["render", str(tmp_path / "bed.npz"), "-o", str(tmp_path / "bed.png"),
                 "--width-px", "200", "--movie", str(out), "--frames", "2", "-q"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bed.gif", "bed.npz", "bed.png"]


@pytest.mark.parametrize("extra, message", [
    (["--movie", "m.avi"], ".avi"),
    (["--movie", "m.gif", "--elevation", "95"], "elevation"),
    (["--movie", "m.gif", "--frames", "0"], "frames must be at least 1"),
    (["--movie", "m.gif", "-o", "p.png", "--slice-y", "50"], "cuts no sphere"),
    (["--movie", "m.avi", "-o", "p.png", "--width-px", "120"], ".avi"),
    (["--movie", "m.gif", "--surface"], "--surface is for 2D packings"),
])
def test_bad_3d_movie_commands_are_one_line_errors(tmp_path, monkeypatch, capsys, cubic_bed,
                                                   extra, message):
    monkeypatch.chdir(tmp_path)
    cubic_bed.save("bed.npz")
    try:
        code = main(["render", "bed.npz"] + extra)
    except SystemExit as stop:   # argparse
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert os.listdir(tmp_path) == ["bed.npz"]   # all or nothing
