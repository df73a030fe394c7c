"""``btr powder`` and ``btr fractal``: a small run, its table, and one-line
errors (exit 2, no output file)."""
import json

import numpy as np
import pytest

import btr
from btr.cli import main


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("extra, message", [
    (["--cycles", "-1"], "cycle count"),
    (["--block", "0.5"], "smaller than the largest particle"),
    (["--block", "50"], "wider than the box"),
    (["--initial-cluster", "0"], "initial cluster size"),
    (["--depth", "10"], "--depth is for 3D"),
    (["--rmin", "1.2"], "--rmin must be below --rmax"),
])
def test_bad_input_is_one_line_exit_2_and_no_file(tmp_path, capsys, extra, message):
    target = tmp_path / "powder.npz"
    code, _, err = run(["powder", "-n", "100", "--width", "60", "--block", "5",
                        "-o", str(target), *extra], capsys)
    assert code == 2
    assert message in err and err.count("\n") == 1
    assert not target.exists()


def test_an_unwritable_output_is_refused_before_the_run(tmp_path, capsys):
    code, _, err = run(["powder", "-n", "100", "--width", "60", "--block", "5",
                        "-o", str(tmp_path / "missing" / "p.npz")], capsys)
    assert code == 2 and "does not exist" in err


def test_fractal_needs_a_file_with_clusters(tmp_path, capsys):
    plain = tmp_path / "plain.npz"
    btr.Simulation(btr.Box(30.0), seed=1).deposit(300).packing.save(plain)
    code, _, err = run(["fractal", str(plain)], capsys)
    assert code == 2 and "no clusters" in err and err.count("\n") == 1
    code, _, err = run(["fractal", str(tmp_path / "none.npz")], capsys)
    assert code == 2


def test_a_small_run_writes_the_packing_and_its_table(tmp_path, capsys):
    target = tmp_path / "powder.npz"
    code, out, _ = run(["powder", "-n", "600", "--width", "50", "--block", "5", "--cycles",
                        "2", "--seed", "3", "-o", str(target), "--json"], capsys)
    assert code == 0 and target.exists()
    report = json.loads(out)
    table = report["table"]
    assert [row["cycle"] for row in table] == [0, 1, 2]
    assert table[0]["fragment_sizes"] == {"3": 200}
    packing = btr.load(target)
    assert packing.n == 600
    assert packing.meta["powder"]["table"] == table
    assert packing.n_bodies == table[-1]["n_fragments"]
    assert np.bincount(packing.bodies).sum() == 600
    code, out, _ = run(["check", str(target)], capsys)
    assert code == 0
    code, out, _ = run(["rerun", str(target), "-o", str(tmp_path / "again.npz")], capsys)
    assert code == 0 and "identical" in out
    code, out, _ = run(["fractal", str(target), "--rmin", "1", "--rmax", "2", "--margin", "1",
                        "--json"], capsys)
    assert code == 0
    result = json.loads(out)
    assert 1.0 < result["correlation_dimension"] < 2.2
    assert result["fragments"] == table[-1]["n_fragments"]
    code, out, _ = run(["powder", "-n", "300", "--width", "40", "--block", "5", "--cycles",
                        "1", "--initial-cluster", "1", "-o", str(tmp_path / "p1.npz")],
                       capsys)
    assert code == 0 and "wrote" in out and "cycle" in out


def test_fractal_fits_up_to_half_the_block_of_the_run(tmp_path, capsys):
    target = tmp_path / "powder.npz"
    assert run(["powder", "-n", "600", "--width", "50", "--block", "6", "--cycles", "1",
                "--seed", "3", "-q", "-o", str(target)], capsys)[0] == 0
    diameter = 2.0 * float(btr.load(target).radii.mean())
    code, out, _ = run(["fractal", str(target), "--margin", "1", "--json"], capsys)
    assert code == 0
    # half the block (3 diameters); the start moves to half of that
    assert np.allclose(json.loads(out)["fit_range"], [1.5 * diameter, 3.0 * diameter])
    code, out, _ = run(["fractal", str(target), "--margin", "1", "--rmax", "2.5", "--json"],
                       capsys)
    assert code == 0 and np.allclose(json.loads(out)["fit_range"],
                                     [1.25 * diameter, 2.5 * diameter])
    code, _, err = run(["fractal", str(target), "--rmin", "3", "--rmax", "2"], capsys)
    assert code == 2 and "must start below its end" in err


def test_onto_continues_the_cycles_bit_for_bit(tmp_path, capsys):
    common = ["--width", "60", "--block", "5", "--seed", "3", "-q"]
    whole, part, rest = (str(tmp_path / name) for name in ("whole.npz", "part.npz", "rest.npz"))
    assert run(["powder", "-n", "600", *common, "--cycles", "3", "-o", whole], capsys)[0] == 0
    assert run(["powder", "-n", "600", *common, "--cycles", "1", "-o", part], capsys)[0] == 0
    assert run(["powder", "--onto", part, "--cycles", "2", "-q", "-o", rest], capsys)[0] == 0
    one_go, continued = btr.load(whole), btr.load(rest)
    for name in ("positions", "radii", "supports", "bodies", "body_supports", "surface"):
        assert np.array_equal(getattr(one_go, name), getattr(continued, name)), name
    assert one_go.meta["operations"] == continued.meta["operations"]
    assert continued.meta["initial_count"] == 0
    assert [row["cycle"] for row in continued.meta["powder"]["table"]] == [0, 1, 2, 3]
    # the continued file replays as the run in one go does
    assert np.array_equal(btr.rerun(continued).positions, one_go.positions)


@pytest.mark.parametrize("extra, message", [
    (["-n", "100"], "do not give -n"),
    (["--block", "7"], "--block differ"),
])
def test_onto_refuses_other_parameters(tmp_path, capsys, extra, message):
    part = str(tmp_path / "part.npz")
    assert run(["powder", "-n", "300", "--width", "60", "--block", "5", "--cycles", "0",
                "-q", "-o", part], capsys)[0] == 0
    target = tmp_path / "out.npz"
    code, _, err = run(["powder", "--onto", part, "--cycles", "1", "-o", str(target), *extra],
                       capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not target.exists()


def test_onto_a_file_that_is_not_a_powder(tmp_path, capsys):
    plain = tmp_path / "box.npz"
    simulation = btr.Simulation(btr.Box(20.0), seed=1)
    simulation.deposit(50)
    simulation.packing.save(plain)
    code, _, err = run(["powder", "--onto", str(plain), "--cycles", "1", "-o",
                        str(tmp_path / "out.npz")], capsys)
    assert code == 2 and "not a powder packing" in err
