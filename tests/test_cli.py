"""The command line: the documented commands, and one-line errors."""
import json
import subprocess
import sys

import numpy as np
import pytest

import btr
from btr.cli import main


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_heap_check_info_render_rerun(tmp_path, capsys):
    out_file = tmp_path / "heap.npz"
    code, out, _ = run(["heap", "-n", "1500", "--radius", "1", "--seed", "1",
                        "-o", str(out_file)], capsys)
    assert code == 0 and out_file.exists() and (tmp_path / "heap.png").exists()
    code, out, _ = run(["check", str(out_file)], capsys)
    assert code == 0 and out.startswith("valid")
    code, out, _ = run(["check", str(out_file), "--json"], capsys)
    assert json.loads(out)["ok"] is True
    code, out, _ = run(["info", str(out_file), "--json"], capsys)
    info = json.loads(out)
    assert info["n"] == 1500 and info["dim"] == 2
    assert info["radius_classes"] == 1
    code, out, _ = run(["render", str(out_file), "-o", str(tmp_path / "r.png"),
                        "--color-by", "order", "--surface"], capsys)
    assert code == 0 and (tmp_path / "r.png").stat().st_size > 1000
    code, out, _ = run(["rerun", str(out_file), "-o", str(tmp_path / "again.npz")], capsys)
    assert code == 0 and "identical" in out


def test_size_options(tmp_path, capsys):
    for extra, check in [
        (["--rmin", "0.5", "--rmax", "1"], lambda r: 0.5 <= r.min() and r.max() <= 1),
        (["--radii", "0.5,1.0", "--fractions", "0.2,0.8"], lambda r: set(r) == {0.5, 1.0}),
        (["--rmin", "0.5", "--rmax", "1", "--uniform"], lambda r: r.std() > 0),
    ]:
        path = tmp_path / "h.npz"
        assert run(["heap", "-n", "400", "--no-png", "-o", str(path)] + extra, capsys)[0] == 0
        assert check(btr.load(path).radii)


def test_box_walls_and_periodic(tmp_path, capsys):
    for extra, kind in [([], "box"), (["--periodic"], "periodic")]:
        path = tmp_path / f"{kind}.npz"
        code, _, _ = run(["box", "-n", "800", "--width", "40", "--radius", "1", "--no-png",
                          "-o", str(path)] + extra, capsys)
        assert code == 0
        packing = btr.load(path)
        assert packing.container.kind == kind and btr.validate(packing).ok


def test_onto_continues_a_bed(tmp_path, capsys):
    bed = tmp_path / "bed.npz"
    top = tmp_path / "top.npz"
    run(["box", "-n", "300", "--width", "30", "--no-png", "-o", str(bed)], capsys)
    code, _, _ = run(["box", "-n", "200", "--radius", "0.5", "--onto", str(bed), "--no-png",
                      "-o", str(top)], capsys)
    assert code == 0
    packing = btr.load(top)
    assert packing.n == 500 and btr.validate(packing).ok


def test_check_fails_on_an_invalid_packing(tmp_path, capsys):
    p = btr.Simulation(btr.Box(20.0), seed=1).deposit(100, btr.Monodisperse(1.0)).packing
    positions = np.array(p.positions)
    positions[50] = positions[49]
    bad = btr.Packing(positions, p.radii, p.supports, p.meta)
    bad.save(tmp_path / "bad.npz")
    code, out, _ = run(["check", str(tmp_path / "bad.npz")], capsys)
    assert code == 1 and "overlap" in out


@pytest.mark.parametrize("argv, message", [
    (["heap", "-n", "-5"], "whole number"),
    (["heap", "-n", "abc"], "not a number"),
    (["heap", "-n", "2.5"], "whole number"),
    (["heap", "--radius", "0"], "positive"),
    (["heap", "--radius", "-1"], "positive"),
    (["heap", "--radius", "inf"], "finite"),
    (["heap", "--rmin", "2", "--rmax", "1"], "exceeds"),
    (["heap", "--rmin", "0.5"], "both"),
    (["heap", "--radii", "1,x"], "not a number"),
    (["heap", "-n", "100", "--radii", "0.5,"], "empty item"),
    (["heap", "--radii", "0.5,,1", "--fractions", "0.5,0.5"], "empty item"),
    (["heap", "--radii", "0.5,1", "--fractions", ",1"], "empty item"),
    (["heap", "--radii", "0.5,1", "--fractions", "1"], "fractions"),
    (["box", "-n", "10", "--width", "1.5"], "narrower"),
    (["box", "-n", "10", "--width", "5", "--periodic"], "at least 8"),
    (["box", "-n", "10"], "--width is required"),
    (["heap", "--bogus"], "unrecognized"),
    (["info", "heap.npz", "--margin", "-1"], "must be >= 0"),
    (["analyze", "heap.npz", "--margin", "nan"], "finite"),
    (["check", "missing.npz"], "cannot read"),
    (["heap", "-n", "10", "-o", "/nonexistent-dir/x.npz"], "does not exist"),
])
def test_bad_input_is_one_line_and_leaves_no_file(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse rejects the argument itself
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_unreadable_file_for_every_reading_command(tmp_path, capsys):
    junk = tmp_path / "junk.npz"
    junk.write_text("not a packing")
    for argv in (["check", str(junk)], ["info", str(junk)],
                 ["render", str(junk), "-o", str(tmp_path / "x.png")],
                 ["rerun", str(junk), "-o", str(tmp_path / "y.npz")]):
        code, _, err = run(argv, capsys)
        assert code == 2 and "not a btr packing" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.npz"]


def test_console_script_help_and_exit_codes(tmp_path):
    for command in ("heap", "box", "check", "info", "render", "rerun", "bench"):
        result = subprocess.run([sys.executable, "-m", "btr.cli", command, "--help"],
                                capture_output=True, text=True)
        assert result.returncode == 0 and "usage" in result.stdout
    result = subprocess.run([sys.executable, "-m", "btr.cli", "heap", "-n", "-1"],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr


# --- regressions from the review of the command line --------------------------
def _code(argv):
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def test_outputs_never_overwrite_each_other_or_the_input(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert _code(["heap", "-n", "20", "-o", "x.png"]) == 2  # packing and picture collide
    assert list(tmp_path.iterdir()) == []
    assert _code(["heap", "-n", "20", "-o", "a.npz", "--png", "a.npz"]) == 2
    assert _code(["heap", "-n", "20", "-o", "a.npz", "--no-png", "-q"]) == 0
    assert _code(["export", "a.npz", "--format", "xyz", "-o", "a.npz"]) == 2
    assert _code(["export", "a.npz", "--format", "vtk", "-o", ""]) == 2  # not a.vtu
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz"]
    assert btr.load(tmp_path / "a.npz").n == 20
    assert "also the input" in capsys.readouterr().err


def test_bad_picture_path_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert _code(["heap", "-n", "20", "-o", "a.npz", "--png", "a.xyzfoo"]) == 2
    assert _code(["heap", "-n", "20", "-o", str(tmp_path), "--no-png"]) == 2
    assert _code(["heap", "-n", "20", "-o", "", "--no-png"]) == 2
    assert list(tmp_path.iterdir()) == []
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all("error" in line for line in err)


def test_analyze_small_and_empty_packings(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert _code(["box", "-n", "20", "--width", "12", "--radii", "0.5,1", "-o", "b.npz",
                  "--no-png", "-q"]) == 0
    assert _code(["analyze", "b.npz"]) == 0
    assert "n/a" in capsys.readouterr().out
    assert _code(["heap", "-n", "0", "-o", "e.npz", "--no-png", "-q"]) == 0
    assert _code(["analyze", "e.npz"]) == 0
    assert _code(["analyze", "e.npz", "--png", "e.png"]) == 2
    assert not (tmp_path / "e.png").exists()


def test_load_refuses_damaged_and_inconsistent_archives(tmp_path, small_heap):
    import json
    import zipfile

    path = tmp_path / "p.npz"
    small_heap.save(path)
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("positions.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 40
    raw[start:start + 64] = b"\xff" * 64  # damage the deflate stream
    bad = tmp_path / "damaged.npz"
    bad.write_bytes(bytes(raw))
    with pytest.raises(btr.PackingFileError):
        btr.load(bad)
    meta = dict(small_heap.meta, format="btr-packing", format_version=1)
    cases = {
        "radii2d": dict(radii=np.ones((small_heap.n, 2))),
        "negative": dict(radii=-np.ones(small_heap.n)),
        "supports": dict(supports=np.full((small_heap.n, 2), small_heap.n + 5)),
    }
    for name, change in cases.items():
        arrays = dict(positions=small_heap.positions, radii=small_heap.radii,
                      supports=small_heap.supports, meta=np.array(json.dumps(meta)))
        arrays.update(change)
        np.savez(tmp_path / f"{name}.npz", **arrays)
        with pytest.raises(btr.PackingFileError):
            btr.load(tmp_path / f"{name}.npz")
    with pytest.raises(btr.ConfigurationError):
        btr.Box(True)


def test_movie_frames_are_capped_by_the_particle_count(tmp_path, capsys):
    p = btr.Simulation(btr.Box(20.0), seed=1).deposit(12, btr.Monodisperse(1.0)).packing
    p.save(tmp_path / "p.npz")
    assert _code(["render", str(tmp_path / "p.npz"), "--movie", str(tmp_path / "m.gif"),
                  "--frames", "1000000000"]) == 0
    assert "12 frames" in capsys.readouterr().out


# --- 3D ----------------------------------------------------------------------
def test_cli_3d_heap_and_boxes_are_valid_and_reported(tmp_path, capsys):
    runs = [
        (["heap", "--dim", "3", "-n", "1500", "--radius", "0.5"], "open"),
        (["heap", "--dim", "3", "-n", "1500", "--rmin", "0.5", "--rmax", "1"], "open"),
        (["box", "--dim", "3", "--width", "8", "--depth", "6", "-n", "1500",
          "--radii", "0.3,0.5", "--fractions", "0.5,0.5"], "box"),
        (["box", "--dim", "3", "--width", "10", "--periodic", "-n", "1500",
          "--rmin", "0.3", "--rmax", "0.6", "--uniform"], "periodic"),
        (["box", "--dim", "3", "--width", "8", "-n", "300", "--source-x", "2"], "box"),
    ]
    for index, (argv, kind) in enumerate(runs):
        path = tmp_path / f"p{index}.npz"
        code, out, err = run(argv + ["-o", str(path), "--no-png"], capsys)
        assert code == 0, err
        packing = btr.load(path)
        assert packing.dim == 3 and packing.container.kind == kind
        code, out, _ = run(["check", str(path)], capsys)
        assert code == 0 and out.startswith("valid")
    info = json.loads(run(["info", str(tmp_path / "p3.npz"), "--json"], capsys)[1])
    assert info["dim"] == 3 and info["container"] == {"kind": "periodic", "width": 10.0,
                                                      "depth": 10.0}
    assert set(info["extent"]) == {"x", "y", "height"}
    # spheres a sphere of the smallest radius can still touch (pores included)
    assert 0 < info["surface_particles"] < 1500
    depth = btr.load(tmp_path / "p2.npz").container.depth
    assert depth == 6.0


def test_cli_3d_picture_next_to_the_packing(tmp_path, capsys):
    path = tmp_path / "bed.npz"
    code, out, err = run(["box", "--dim", "3", "--width", "6", "-n", "200", "--radius", "0.5",
                          "-o", str(path)], capsys)
    assert code == 0, err
    assert (tmp_path / "bed.png").stat().st_size > 1000


def test_cli_3d_apollonian_ratio_is_a_note_not_an_error(tmp_path, capsys):
    path = tmp_path / "mix.npz"
    code, out, err = run(["box", "--dim", "3", "--width", "10", "--periodic", "-n", "400",
                          "--radii", "0.14,1.0", "--no-png", "-o", str(path)], capsys)
    assert code == 0
    assert err.count("\n") == 1 and "Apollonian" in err and "Traceback" not in err
    assert btr.validate(btr.load(path)).ok


@pytest.mark.parametrize("argv, message", [
    (["box", "--width", "10", "--depth", "5", "-n", "10"], "--depth is for 3D"),
    (["heap", "--source-y", "1", "-n", "10"], "--source-y is for 3D"),
    (["box", "--dim", "3", "--width", "10", "--depth", "2", "--periodic", "-n", "10"],
     "periodic box depth"),
    (["box", "--dim", "4", "--width", "10", "-n", "10"], "invalid choice"),
])
def test_cli_3d_bad_input_is_one_line(tmp_path, capsys, argv, message):
    try:
        code, out, err = run(argv + ["-o", str(tmp_path / "x.npz"), "--no-png"], capsys)
    except SystemExit as exit_:  # argparse's own errors exit directly
        code, err = exit_.code, capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "x.npz").exists()


def test_cli_3d_onto_a_2d_file_is_refused(tmp_path, capsys):
    flat = tmp_path / "flat.npz"
    assert run(["box", "--width", "10", "-n", "50", "--no-png", "-o", str(flat)], capsys)[0] == 0
    code, _, err = run(["box", "--dim", "3", "--onto", str(flat), "-n", "10", "--no-png",
                        "-o", str(tmp_path / "y.npz")], capsys)
    assert code == 2 and "2D packing" in err


def test_cli_info_3d_file_without_surface_flags(tmp_path, capsys):
    # files written before 3D surface flags existed hold none: reported as unknown
    sim = btr.Simulation(btr.PeriodicBox(6.0), seed=1, dim=3)
    sim.deposit(200, btr.Monodisperse(0.5))
    packing = sim.packing
    old = btr.Packing(packing.positions, packing.radii, packing.supports, packing.meta,
                      np.zeros(packing.n, dtype=bool))
    old.save(tmp_path / "old.npz")
    packing.save(tmp_path / "new.npz")
    info_old = json.loads(run(["info", str(tmp_path / "old.npz"), "--json"], capsys)[1])
    info_new = json.loads(run(["info", str(tmp_path / "new.npz"), "--json"], capsys)[1])
    assert info_old["surface_particles"] is None
    assert info_new["surface_particles"] == int(packing.surface.sum()) > 0
