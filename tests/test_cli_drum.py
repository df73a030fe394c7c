"""``btr drum``: a small run, its files, snapshots, continuation, and bad input."""
import json
import os

import numpy as np
import pytest

import btr
from btr.cli import main


def _run(args, capsys):
    try:
        status = main(args)
    except SystemExit as exit_:   # argparse errors exit from the parser
        status = exit_.code
    out = capsys.readouterr()
    return status, out.out, out.err


def test_cli_drum_small_run_with_snapshots_and_continuation(tmp_path, capsys):
    output = str(tmp_path / "drum.npz")
    status, out, _ = _run(["drum", "-n", "400", "--rmin", "0.3", "--rmax", "1", "--steps", "4",
                           "--every", "2", "-o", output, "--no-png", "--json"], capsys)
    assert status == 0
    summary = json.loads(out)
    assert summary["steps"] == 4 and len(summary["records"]) == 4
    assert summary["sizes"]["kind"] == "eq1"
    packing = btr.load(output)
    assert packing.container.kind == "drum" and packing.meta["drum"]["steps"] == 4
    assert btr.validate(packing).ok
    snapshots = sorted(os.listdir(tmp_path / "drum.snapshots"))
    assert snapshots == ["step_000000.npz", "step_000002.npz", "step_000004.npz"]
    np.testing.assert_array_equal(btr.load(tmp_path / "drum.snapshots" / snapshots[-1]).positions,
                                  packing.positions)
    more = str(tmp_path / "more.npz")
    status, _, _ = _run(["drum", "--onto", output, "--steps", "2", "-o", more, "--no-png",
                         "-q"], capsys)
    assert status == 0
    assert btr.load(more).meta["drum"]["steps"] == 6
    movie = str(tmp_path / "drum.gif")
    status, _, _ = _run(["render", str(tmp_path / "drum.snapshots"), "--movie", movie,
                         "--tracers", "3", "-q"], capsys)
    assert status == 0 and os.path.getsize(movie) > 0


@pytest.mark.parametrize("args, message", [
    (["--fill", "1.5"], "--fill must lie in (0, 1]"),
    (["--fill", "0"], "--fill must lie in (0, 1]"),
    (["--drum-radius", "5", "-n", "2000"], "do not fit"),
    (["--drum-radius", "1.5", "--radius", "1", "-n", "3"], "smaller than the diameter"),
    (["--step-angle", "nan"], "must be finite"),
    (["--step-angle", "0"], "give the number of --steps"),
    (["--depth", "10"], "--depth is for 3D drums"),
    (["--order", "random"], "invalid choice"),
    (["--drum-radius", "20", "--fill", "0.5"], "only one of --drum-radius and --fill"),
])
def test_cli_drum_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    output = tmp_path / "drum.npz"
    status, _, err = _run(["drum", "-n", "50", "-o", str(output), "--no-png"] + args, capsys)
    assert status == 2
    assert message in err and len(err.strip().splitlines()) == 1
    assert not output.exists()
