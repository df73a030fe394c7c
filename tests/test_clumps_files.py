"""Clump shapes: files, rotations, round trips, the CLI's --clump."""

import numpy as np
import pytest

import btr
from btr.cli import main


def write(path, text):
    path.write_text(text)
    return str(path)


def test_clump_file_formats(tmp_path):
    path = write(tmp_path / "c.txt", "# a chain\n0 0 0.5\n1,0,0.5  # comma separated\n\n"
                                     "2\t0\t0.5\n")
    clump = btr.Clump.from_file(path)
    assert clump.n == 3 and clump.dim == 2
    np.testing.assert_allclose(clump.offsets, [[-1, 0], [0, 0], [1, 0]], atol=1e-15)
    sphere = btr.Clump.from_file(write(tmp_path / "s.txt", "0 0 0 1\n0 0 2 1\n"), dim=3)
    assert sphere.dim == 3
    np.testing.assert_allclose(sphere.offsets[:, 2], [-1, 1])


def test_centre_of_mass_weights():
    # weights r^2 in 2D: a big and a small disk
    clump = btr.Clump([1.0, 0.5], [[0, 0], [1.5, 0]])
    assert clump.offsets[0, 0] == pytest.approx(-1.5 * 0.25 / 1.25)
    clump3 = btr.Clump([1.0, 0.5], [[0, 0, 0], [1.5, 0, 0]])
    assert clump3.offsets[0, 0] == pytest.approx(-1.5 * 0.125 / 1.125)


@pytest.mark.parametrize("text, dim, message", [
    ("0 0 0.5\n0.5 0 0.5\n", 2, "overlap"),
    ("0 0 0.5\n3 0 0.5\n", 2, "not connected"),
    ("0 0 0.5 1\n", 2, "4 columns, expected 3"),
    ("0 0 0.5\n", 3, "3 columns, expected 4"),
    ("0 0 abc\n", 2, "not a number"),
    ("# nothing\n", 2, "no particles"),
    ("0 0 -1\n", 2, "positive"),
])
def test_bad_clump_files(tmp_path, text, dim, message):
    with pytest.raises(btr.ConfigurationError, match=message):
        btr.Clump.from_file(write(tmp_path / "bad.txt", text), dim)


def test_rotations_keep_the_shape():
    clump = btr.Clump([0.5, 0.4, 0.3], [[0, 0], [0.9, 0], [0.9, 0.7]])
    rng = np.random.default_rng(1)
    batch = btr.Clumps(clump).sample_bodies(50, rng, 2)
    fixed = btr.Clumps(clump, rotate=False).sample_bodies(5, rng, 2)
    np.testing.assert_array_equal(fixed.offsets[:3], clump.offsets)
    offsets = batch.offsets.reshape(50, 3, 2)
    reference = np.linalg.norm(clump.offsets[:, None] - clump.offsets[None], axis=-1)
    for body in offsets:
        np.testing.assert_allclose(np.linalg.norm(body[:, None] - body[None], axis=-1),
                                   reference, atol=1e-14)
        # rotations, not reflections: the orientation of the triangle is kept
        assert cross(body[1] - body[0], body[2] - body[0]) * cross(
            clump.offsets[1] - clump.offsets[0], clump.offsets[2] - clump.offsets[0]) > 0
    angles = np.arctan2(offsets[:, 0, 1], offsets[:, 0, 0])
    assert np.ptp(angles) > 3.0  # spread over the circle


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def test_round_trips():
    clump = btr.Clump([0.5, 0.5], [[0, 0], [1, 0]])
    sizes = btr.Clumps([clump, btr.Clump([0.4], [[0, 0]])], rotate=False)
    again = btr.sizes.sizes_from_dict(sizes.to_dict())
    assert again.to_dict() == sizes.to_dict()
    batch = btr.BodyBatch([0.5, 0.5, 0.3], [[0, 0], [1, 0], [0, 0]], [0, 0, 1])
    explicit = btr.ExplicitBodies(batch)
    assert btr.sizes.sizes_from_dict(explicit.to_dict()).to_dict() == explicit.to_dict()


def test_cli_box_and_heap_with_clumps(tmp_path, capsys):
    shape = write(tmp_path / "chain.txt", "0 0 0.5\n1 0 0.5\n2 0 0.5\n")
    out = tmp_path / "box.npz"
    assert main(["box", "--width", "15", "-n", "40", "--clump", shape, "-o", str(out),
                 "-q"]) == 0
    packing = btr.load(out)
    assert packing.n == 120 and packing.n_bodies == 40
    assert (tmp_path / "box.png").exists()
    heap = tmp_path / "heap.npz"
    assert main(["heap", "-n", "30", "--clump", shape, "--no-rotate", "-o", str(heap),
                 "--no-png"]) == 0
    assert "deposited 30 clumps" in capsys.readouterr().out
    assert main(["check", str(heap)]) == 0
    assert main(["rerun", str(heap), "-o", str(tmp_path / "again.npz")]) == 0
    assert "identical" in capsys.readouterr().out
    assert main(["info", str(heap)]) == 0
    assert main(["render", str(heap), "-o", str(tmp_path / "h.png")]) == 0
    assert main(["export", str(heap), "--format", "xyz", "-o", str(tmp_path / "h.xyz")]) == 0
    onto = tmp_path / "onto.npz"
    assert main(["box", "--onto", str(out), "-n", "10", "--clump", shape, "-o", str(onto),
                 "-q", "--no-png"]) == 0
    assert btr.load(onto).n_bodies == 50


@pytest.mark.parametrize("text", ["0 0 0.5\n0.2 0 0.5\n", "0 0 0.5\n5 0 0.5\n",
                                  "0 0 0.5 0.5\n", "x y r\n"])
def test_cli_bad_clump_file(tmp_path, capsys, text):
    shape = write(tmp_path / "bad.txt", text)
    out = tmp_path / "never.npz"
    assert main(["box", "--width", "15", "-n", "5", "--clump", shape, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "clump file" in err
    assert not out.exists() and not (tmp_path / "never.png").exists()


def test_cli_clump_excludes_size_options(tmp_path, capsys):
    shape = write(tmp_path / "c.txt", "0 0 0.5\n")
    assert main(["box", "--width", "5", "--clump", shape, "--radius", "1", "-o",
                 str(tmp_path / "x.npz")]) == 2
    assert main(["box", "--width", "5", "--no-rotate", "-o", str(tmp_path / "x.npz")]) == 2


def test_cli_3d_clumps(tmp_path, capsys):
    """3D clumps go to the 3D cluster kernel (btr.engine.clusters3d)."""
    shape = write(tmp_path / "d.txt", "0 0 0 0.5\n1 0 0 0.5\n")
    out = tmp_path / "d3.npz"
    assert main(["box", "--dim", "3", "--width", "6", "-n", "15", "--clump", shape, "-o",
                 str(out), "-q", "--no-png"]) == 0
    packing = btr.load(out)
    assert packing.dim == 3 and packing.n_bodies == 15 and packing.n == 30
    assert btr.validate(packing).ok
    assert main(["box", "--dim", "3", "--width", "6", "-n", "5", "--clump",
                 write(tmp_path / "flat.txt", "0 0 0.5\n"), "-o", str(tmp_path / "x.npz")]) == 2
