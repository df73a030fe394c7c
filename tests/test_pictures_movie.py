"""Growth movies."""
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
