"""btr.sweep: the spec, its cases, the table, reruns, failures, interruption
(in this process; the Dask cluster is in test_sweep_dask.py)."""
import csv
import os
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

import btr
from btr.cli import main
from btr.errors import ConfigurationError
from btr.sweep import MEASURES, STATUS_COLUMNS, Sweep, ensemble_statistics, read_results

SMALL = {"command": "box", "fixed": {"dim": 2, "width": 12, "radius": 1.0},
         "grid": {"n": [20, 40], "seed": [1, 2, 3]}}


def test_cases_are_the_grid_in_order_with_stable_names():
    sweep = Sweep(SMALL)
    assert len(sweep.cases) == 6
    assert [c.name for c in sweep.cases[:4]] == [
        "box_n-20_seed-1", "box_n-20_seed-2", "box_n-20_seed-3", "box_n-40_seed-1"]
    assert sweep.cases[3].argv == ["box", "--dim", "2", "--width", "12", "--radius", "1.0",
                                   "-n", "40", "--seed", "1"]
    assert sweep.cases[3].params == {"dim": 2, "width": 12.0, "radius": 1.0, "count": 40,
                                     "seed": 1}
    assert [c.name for c in Sweep(SMALL).cases] == [c.name for c in sweep.cases]
    assert sweep.columns() == ["dim", "width", "radius", "count", "seed",
                               *STATUS_COLUMNS, *MEASURES]


def test_flags_lists_and_default_seed():
    sweep = Sweep({"command": "box", "fixed": {"width": 12, "periodic": True,
                                               "fractions": [0.5, 0.5]},
                   "grid": {"radii": [[0.5, 1.0], [1.0, 1.0]], "source-x": [3.0]}})
    assert sweep.cases[0].argv == ["box", "--width", "12", "--periodic", "--fractions",
                                   "0.5,0.5", "--radii", "0.5,1.0", "--source-x", "3.0"]
    assert sweep.cases[0].name == "box_radii-0.5,1.0_source-x-3.0"
    assert sweep.cases[0].params["radii"] == "0.5,1.0"
    assert sweep.cases[0].params["seed"] == 1        # the command's default
    no_flag = Sweep({"command": "box", "fixed": {"width": 12, "periodic": False},
                     "grid": {"seed": [4]}})
    assert "--periodic" not in no_flag.cases[0].argv


def test_names_that_would_collide_get_a_digest():
    sweep = Sweep({"command": "heap", "fixed": {"n": 5}, "grid": {"radii": ["0.5,1", "0.5,1.0"],
                                                                 "fractions": ["0.5,0.5"]}})
    names = [c.name for c in sweep.cases]
    assert len(set(names)) == 2 and all(n.startswith("heap_radii-0.5,1") for n in names)


@pytest.mark.parametrize("spec, message", [
    ({"command": "pile", "grid": {"seed": [1]}}, "command must be one of"),
    ({"command": "box", "fixed": {"width": 5}}, "[fixed] and [grid] must be tables"),
    ({"command": "box", "grid": {}}, "the grid is empty"),
    ({"command": "box", "grid": {"seed": []}}, "grid seed: give a non-empty list"),
    ({"command": "box", "grid": {"seed": 3}}, "grid seed: give a non-empty list"),
    ({"command": "box", "grid": {"colour": [1]}}, "btr box has no option --colour"),
    ({"command": "box", "grid": {"wid": [10]}}, "btr box has no option --wid"),
    ({"command": "box", "fixed": {"output": "x.npz"}, "grid": {"seed": [1]}},
     "--output is set by the sweep"),
    ({"command": "box", "fixed": {"o": "x.npz"}, "grid": {"seed": [1]}},
     "-o is set by the sweep"),
    ({"command": "box", "fixed": {"width": 5}, "grid": {"width": [1]}},
     "width is both fixed and in the grid"),
    ({"command": "box", "grid": {"width": [10, -1]}},
     "case box_width--1: argument --width: must be positive"),
    ({"command": "box", "grid": {"n": [10, 2.5]}}, "must be a whole number"),
    ({"command": "box", "grid": {"periodic": ["yes"]}}, "periodic is a flag"),
    ({"command": "box", "grid": {"width": [True]}}, "--width takes a value"),
    ({"command": "box", "grid": {"seed": [1]}, "extra": 1}, "unknown key 'extra'"),
    ({"command": "drum", "grid": {"order": ["random"]}}, "invalid choice"),
    ({"command": "box", "fixed": {"n": 5}, "grid": {"count": [1]}},
     "n and count are the same option"),
])
def test_bad_specs_fail_before_anything_runs(spec, message):
    with pytest.raises(ConfigurationError, match=None) as caught:
        Sweep(spec)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_not_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("command = box\n")
    with pytest.raises(ConfigurationError, match="not TOML"):
        Sweep(str(path))


def test_run_writes_files_and_table_and_rerun_skips(tmp_path):
    sweep = Sweep(SMALL)
    rows = sweep.run(tmp_path)
    assert sweep.last_run_skipped == 0
    assert [r["status"] for r in rows] == ["done"] * 6
    assert [r["n"] for r in rows] == [20] * 3 + [40] * 3
    for row in rows:
        packing = btr.load(tmp_path / row["file"])
        assert packing.n == row["count"] and packing.meta["seed"] == row["seed"]
        assert row["angle_of_repose_deg"] is None and row["mean_height"] > 0
    assert not list(tmp_path.glob("*.png"))
    table = pq.read_table(tmp_path / "results.parquet")
    assert table.column_names == sweep.columns() and table.num_rows == 6
    assert str(table.schema.field("packing_fraction_bulk").type) == "double"
    with open(tmp_path / "results.csv", newline="") as stream:
        csv_rows = list(csv.DictReader(stream))
    assert [int(r["seed"]) for r in csv_rows] == [1, 2, 3, 1, 2, 3]
    assert csv_rows[0]["angle_of_repose_deg"] == ""
    stamps = {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("*.npz")}
    again = sweep.run(tmp_path)
    assert sweep.last_run_skipped == 6 and again == rows
    assert {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("*.npz")} == stamps


def test_rerun_redoes_a_case_whose_file_is_gone_or_whose_arguments_changed(tmp_path):
    Sweep(SMALL).run(tmp_path)
    os.unlink(tmp_path / "box_n-20_seed-2.npz")
    sweep = Sweep(SMALL)
    sweep.run(tmp_path)
    assert sweep.last_run_skipped == 5
    changed = dict(SMALL, fixed=dict(SMALL["fixed"], width=14))
    sweep = Sweep(changed)
    rows = sweep.run(tmp_path)
    assert sweep.last_run_skipped == 0 and {r["width"] for r in rows} == {14.0}
    assert btr.load(tmp_path / "box_n-20_seed-1.npz").container.width == 14


def test_a_failing_case_is_recorded_and_the_others_go_on(tmp_path):
    # a box narrower than a particle passes the parser and fails in the command
    spec = {"command": "box", "fixed": {"radius": 1.0, "n": 10},
            "grid": {"width": [12.0, 1.0, 10.0]}}
    rows = Sweep(spec).run(tmp_path)
    assert [r["status"] for r in rows] == ["done", "failed", "done"]
    failed = rows[1]
    assert failed["error"] and "\n" not in failed["error"] and failed["n"] is None
    assert not (tmp_path / failed["file"]).exists()
    assert read_results(tmp_path)[1]["status"] == "failed"
    sweep = Sweep(spec)
    sweep.run(tmp_path)      # the failed case is tried again, the others are kept
    assert sweep.last_run_skipped == 2


def test_interrupted_sweep_leaves_a_consistent_table(tmp_path):
    seen = []

    def interrupt(row):
        seen.append(row["file"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        Sweep(SMALL).run(tmp_path, on_result=interrupt)
    rows = read_results(tmp_path)
    assert [r["file"] for r in rows] == seen and all(r["status"] == "done" for r in rows)
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]  # no temporary files
    sweep = Sweep(SMALL)
    rows = sweep.run(tmp_path)
    assert sweep.last_run_skipped == 2 and len(rows) == 6


def test_measures_of_a_heap(tmp_path):
    heap = Sweep({"command": "heap", "fixed": {"n": 300},
                  "grid": {"seed": [1]}}).run(tmp_path / "heap")[0]
    assert heap["status"] == "done" and 0 < heap["angle_of_repose_deg"] < 90
    from btr.analysis import HeapShape

    packing = btr.load(tmp_path / "heap" / heap["file"])
    assert heap["angle_of_repose_deg"] == pytest.approx(HeapShape().compute(packing).angle_deg)


def test_ensemble_statistics_over_seeds(tmp_path):
    rows = [{"count": n, "width": w, "seed": s, "status": st, "m": v}
            for n, w, s, st, v in [(1, 5, 1, "done", 1.0), (1, 5, 2, "done", 3.0),
                                   (2, 5, 1, "done", 4.0), (2, 5, 2, "failed", None),
                                   (1, 6, 1, "done", 7.0)]]
    points = ensemble_statistics(rows, "count", "m")
    assert [(p["group"], p["x"], p["count"]) for p in points] == [
        ({"width": 5}, 1, 2), ({"width": 5}, 2, 1), ({"width": 6}, 1, 1)]
    assert points[0]["mean"] == 2.0 and points[0]["std"] == pytest.approx(np.sqrt(2.0))
    assert points[0]["sem"] == pytest.approx(1.0) and points[1]["std"] == 0.0
    with pytest.raises(ConfigurationError, match="no parameter 'size'"):
        ensemble_statistics(rows, "size", "m")


def test_cli_serial_plot_and_errors(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('command = "box"\n[fixed]\nwidth = 12\nn = 60\n'
                    '[grid]\nradii = [[0.5, 1.0], [1.0, 1.0]]\nseed = [1, 2]\n')
    out = tmp_path / "out"
    picture = tmp_path / "sweep.png"
    code = main(["sweep", str(spec), "-o", str(out), "--serial", "--plot", str(picture),
                 "--x", "radii"])
    err = capsys.readouterr().err
    assert code == 0 and picture.stat().st_size > 1000 and err.count(": done") == 4
    assert len(read_results(out)) == 4
    bad = tmp_path / "bad.toml"
    bad.write_text('command = "box"\n[grid]\nwidth = [10, -1]\n')
    code = main(["sweep", str(bad), "-o", str(tmp_path / "none"), "--serial"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--width" in err
    assert not (tmp_path / "none").exists()
    failing = tmp_path / "failing.toml"
    failing.write_text('command = "box"\n[fixed]\nn = 5\n[grid]\nwidth = [1.0, 12.0]\n')
    assert main(["sweep", str(failing), "-o", str(tmp_path / "f"), "--serial", "-q"]) == 1


def test_help_does_not_import_dask_or_pyarrow():
    code = ("import sys; from btr.cli import build_parser; build_parser(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('dask', 'distributed', 'pyarrow', 'tomllib')))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "[]"


def test_the_example_spec_builds_its_twelve_cases():
    path = os.path.join(os.path.dirname(__file__), "..", "examples", "sweep", "box.toml")
    sweep = Sweep(path)
    assert len(sweep.cases) == 12 and sweep.command == "box"
    assert sweep.cases[-1].argv[-4:] == ["--radii", "0.3,1.0", "--seed", "3"]


def test_quiet_options_are_those_the_command_has():
    powder = Sweep({"command": "powder", "fixed": {"n": 10, "width": 20},
                    "grid": {"cycles": [1, 2]}}).cases[0]
    assert powder.quiet == ["-q"] and powder.params["cycles"] == 1
    drum = Sweep({"command": "drum", "fixed": {"n": 10}, "grid": {"seed": [1]}}).cases[0]
    assert drum.quiet == ["--no-png", "-q"]
    assert drum.full_argv("/tmp/x")[-4:] == ["-o", "/tmp/x/drum_seed-1.npz", "--no-png", "-q"]
