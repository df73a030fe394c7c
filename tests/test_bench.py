"""Tests of btr.bench: the speed benchmark (tiny sizes; the real run is manual)."""
import json
import os
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread

from btr import bench
from btr.errors import ConfigurationError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RECORD_KEYS = {"n", "seconds", "seconds_min", "seconds_max", "runs", "events",
               "events_per_particle", "ns_per_event", "us_per_particle", "surface"}


@pytest.fixture(scope="module")
def tiny():
    """A tiny benchmark run and the progress lines it logged."""
    lines = []
    result = bench.run_benchmark(max_n=3000, min_n=1000, repeats=2, box_n=2000,
                                 box_width=200, measure_compile=False, log=lines.append)
    return result, lines


def test_structure(tiny):
    result, _ = tiny
    assert set(result) >= {"machine", "heap", "heap_exponent", "box", "memory", "compile",
                           "targets"}
    machine = result["machine"]
    assert machine["python"] == ".".join(map(str, sys.version_info[:3]))
    assert machine["numpy"] == np.__version__
    assert {"numba", "cpu_count", "platform"} <= set(machine)
    assert [r["n"] for r in result["heap"]] == [1000, 3000]
    assert result["compile"] is None
    assert result["targets"] == {}  # no target size was run
    assert isinstance(result["heap_exponent"], float)
    assert np.isfinite(result["heap_exponent"])


@pytest.mark.parametrize("which", ["heap0", "heap1", "box"])
def test_records(tiny, which):
    result, _ = tiny
    record = result["box"] if which == "box" else result["heap"][int(which[-1])]
    assert set(record) >= RECORD_KEYS
    assert len(record["runs"]) == 2
    assert record["seconds_min"] <= record["seconds"] <= record["seconds_max"]
    assert record["seconds_min"] == min(record["runs"])
    assert record["seconds_max"] == max(record["runs"])
    assert record["events"] > 0
    assert record["events_per_particle"] == pytest.approx(record["events"] / record["n"])
    assert record["ns_per_event"] == pytest.approx(record["seconds"] / record["events"] * 1e9)
    assert record["us_per_particle"] == pytest.approx(record["seconds"] / record["n"] * 1e6)
    assert 0 < record["surface"] <= record["n"]


def test_box_and_memory(tiny):
    result, _ = tiny
    assert result["box"]["n"] == 2000
    assert result["box"]["width"] == 200.0
    memory = result["memory"]
    assert memory["heap_n"] == 3000 and memory["box_n"] == 2000
    # at least the positions, radii and supports (2 + 1 + 2) * 8 bytes
    assert memory["heap_bytes_per_particle"] >= 40
    assert memory["box_bytes_per_particle"] >= 40


def test_bench_3d_memory_per_sphere_stays_within_its_budget():
    # the arrays of a 3D deposit, counted by tracemalloc as the benchmark
    # does: positions, radii, supports, the (x, y, z, r) rows, links, two hash
    # tables, the insertion points. 10^5 spheres (tables of 2.6 slots per
    # sphere, more than the 2.1 at 10^6): a second copy of the insertion
    # points once took 10^6 spheres from 137 to 153 bytes each (here: 143).
    # Warm first, as the benchmark is: a first call allocates 15 MB more
    bench._box_deposit(1000, 50, 1, 3)
    peak = bench._peak_memory(lambda: bench._box_deposit(100_000, 50, 1, 3))
    assert 100 < peak / 100_000 <= 150


def test_json_serialisable(tiny):
    result, _ = tiny
    text = json.dumps(result, allow_nan=False)
    assert json.loads(text) == result


def test_log_lines(tiny):
    _, lines = tiny
    assert all(isinstance(line, str) for line in lines)
    # warm-up, 2 runs x 2 heaps, exponent, 2 box runs, 2 memory runs
    assert len(lines) >= 1 + 4 + 2 + 2
    assert any("heap N=3000" in line for line in lines)
    assert any("box N=2000" in line for line in lines)


def test_box_skipped():
    result = bench.run_benchmark(max_n=1000, min_n=1000, repeats=1, box_n=0,
                                 measure_compile=False)
    assert result["box"] is None
    assert result["memory"]["box_bytes_per_particle"] is None
    assert result["heap_exponent"] is None  # a single N
    assert [r["n"] for r in result["heap"]] == [1000]
    json.dumps(result, allow_nan=False)
    assert "1000" in bench.format_table(result)


def test_large_repeats():
    result = bench.run_benchmark(max_n=1500, min_n=1000, repeats=2, large_repeats=1,
                                 large_n=1200, box_n=0, measure_compile=False)
    assert [len(r["runs"]) for r in result["heap"]] == [2, 1]


def test_heap_sizes():
    assert bench.heap_sizes(1000, 1_000_000) == [1000, 3000, 10_000, 30_000, 100_000,
                                                  300_000, 1_000_000]
    assert bench.heap_sizes(1000, 100_000) == [1000, 3000, 10_000, 30_000, 100_000]
    assert bench.heap_sizes(1000, 50_000) == [1000, 3000, 10_000, 30_000, 50_000]
    assert bench.heap_sizes(700, 700) == [700]


@pytest.mark.parametrize("kwargs", [{"max_n": 0}, {"min_n": 5000, "max_n": 1000},
                                    {"repeats": 0}, {"box_width": -1.0},
                                    {"log": "stderr"}])
def test_bad_arguments(kwargs):
    with pytest.raises(ConfigurationError):
        bench.run_benchmark(measure_compile=False, **kwargs)


def test_fit_exponent_synthetic():
    ns = np.array([1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6])
    seconds = 2.5e-7 * ns ** 1.5
    assert abs(bench.fit_exponent(ns, seconds) - 1.5) < 1e-9
    assert abs(bench.fit_exponent(list(ns), list(seconds), min_n=1) - 1.5) < 1e-9


def test_fit_exponent_respects_min_n():
    ns = [1e3, 3e3, 1e4, 3e4, 1e5]
    # slope 1 below 1e4, slope 2 from 1e4 on (continuous at 1e4)
    seconds = [n * 1e-4 if n < 1e4 else (n / 1e4) ** 2 for n in ns]
    assert bench.fit_exponent(ns, seconds, min_n=10_000) == pytest.approx(2.0, abs=1e-9)
    assert bench.fit_exponent(ns[:3], seconds[:3], min_n=1) == pytest.approx(1.0, abs=1e-9)
    full = bench.fit_exponent(ns, seconds, min_n=1)
    assert 1.0 < full < 2.0


def test_fit_exponent_falls_back_to_all_points():
    ns = [1000, 3000, 20_000]
    seconds = [1.0, 3.0 ** 1.5, 20.0 ** 1.5]
    # only one point with N >= 1e4: all three are used
    assert bench.fit_exponent(ns, seconds, min_n=10_000) == pytest.approx(1.5, abs=1e-9)
    assert bench.fit_exponent(ns[:2], seconds[:2], min_n=10 ** 9) == pytest.approx(1.5, abs=1e-9)


@pytest.mark.parametrize("ns, seconds", [([1000], [1.0]), ([1000, 1000], [1.0, 2.0]),
                                         ([1000, 2000], [1.0]), ([1000, 2000], [0.0, 1.0])])
def test_fit_exponent_errors(ns, seconds):
    with pytest.raises(ValueError):
        bench.fit_exponent(ns, seconds)


def test_format_table(tiny):
    result, _ = tiny
    table = bench.format_table(result)
    for record in result["heap"]:
        assert str(record["n"]) in table
    assert "2000" in table  # the box
    assert "exponent" in table
    assert "bytes/particle" in table


def test_format_table_targets_and_compile():
    result = {
        "heap": [dict(n=100_000, seconds=3.0, seconds_min=2.9, seconds_max=3.1,
                      runs=[2.9, 3.0, 3.1], events=10, events_per_particle=1e-4,
                      ns_per_event=3e8, us_per_particle=30.0, surface=5)],
        "heap_exponent": None, "box": None, "memory": None,
        "compile": {"cold_seconds": 7.0, "warm_seconds": 1.0, "compile_seconds": 6.0},
    }
    result["targets"] = bench._evaluate_targets(result)
    assert result["targets"] == {"heap_1e5_seconds": {"limit": 4.0, "measured": 3.0,
                                                      "met": True}}
    table = bench.format_table(result)
    assert "100000" in table and "compile time 6.00 s" in table and ": met" in table


def test_targets_evaluated():
    record = dict(n=1_000_000, seconds=150.0, seconds_min=150.0, seconds_max=150.0,
                  runs=[150.0], events=1, events_per_particle=1.0, ns_per_event=1.0,
                  us_per_particle=1.0, surface=1)
    result = {"heap": [record], "box": dict(record, seconds=1.5, width=1e4),
              "memory": {"heap_n": 1_000_000, "heap_bytes_per_particle": 90.0,
                         "box_n": 1_000_000, "box_bytes_per_particle": 120.0}}
    targets = bench._evaluate_targets(result)
    assert targets == {
        "heap_1e6_seconds": {"limit": 100.0, "measured": 150.0, "met": False},
        "box_1e6_seconds": {"limit": 2.0, "measured": 1.5, "met": True},
        "heap_memory_1e6": {"limit": 100.0, "measured": 90.0, "met": True},
        "box_memory_1e6": {"limit": 100.0, "measured": 120.0, "met": False},
    }
    # a box of another width is not the target's box
    result["box"]["width"] = 500.0
    assert "box_1e6_seconds" not in bench._evaluate_targets(result)


def test_write_plot(tiny, tmp_path):
    result, _ = tiny
    path = tmp_path / "bench.png"
    bench.write_plot(result, path)
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = imread(str(path))
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    assert sorted(os.listdir(tmp_path)) == ["bench.png"]
    # overwriting also goes through a temporary file
    bench.write_plot(json.loads(json.dumps(result)), str(path))
    assert sorted(os.listdir(tmp_path)) == ["bench.png"]


def test_write_plot_failure_leaves_nothing(tiny, tmp_path, monkeypatch):
    result, _ = tiny
    with pytest.raises(ValueError):
        bench.write_plot({"heap": []}, tmp_path / "empty.png")
    target = tmp_path / "kept.png"
    target.write_bytes(b"old")

    def failing_savefig(self, stream, **kwargs):
        stream.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", failing_savefig)
    with pytest.raises(OSError, match="disk full"):
        bench.write_plot(result, target)
    assert sorted(os.listdir(tmp_path)) == ["kept.png"]
    assert target.read_bytes() == b"old"


def test_write_plot_does_not_touch_pyplot(tiny, tmp_path):
    result, _ = tiny
    before = sys.modules.get("matplotlib.pyplot")
    bench.write_plot(result, tmp_path / "p.png")
    assert sys.modules.get("matplotlib.pyplot") is before


def test_time_subprocess_trivial():
    env = dict(os.environ)
    env["BTR_BENCH_TEST"] = "42"
    seconds = bench._time_subprocess(
        "import os, sys; sys.exit(0 if os.environ['BTR_BENCH_TEST'] == '42' else 3)", env)
    assert 0 < seconds < 30


def test_time_subprocess_failure():
    with pytest.raises(RuntimeError, match="status 7"):
        bench._time_subprocess("import sys; sys.stderr.write('boom'); sys.exit(7)",
                               dict(os.environ))


def test_measure_compile_cleans_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    code = ("import os; d = os.environ['NUMBA_CACHE_DIR']; assert os.path.isdir(d); "
            "open(os.path.join(d, 'marker'), 'a').close()")
    result = bench._measure_compile(code)
    assert set(result) == {"cold_seconds", "warm_seconds", "compile_seconds"}
    assert result["compile_seconds"] == pytest.approx(
        result["cold_seconds"] - result["warm_seconds"])
    assert os.listdir(tmp_path) == []


def test_measure_compile_real():
    """A real cold start: the kernels compile (several seconds), then load."""
    result = bench.run_benchmark(max_n=1000, min_n=1000, repeats=1, box_n=0,
                                 measure_compile=True)
    compile_ = result["compile"]
    assert compile_["cold_seconds"] > compile_["warm_seconds"] > 0
    assert compile_["compile_seconds"] > 0
    json.dumps(result, allow_nan=False)


def test_bench_3d_small_run_and_its_targets(tmp_path):
    result = bench.run_benchmark(max_n=2000, min_n=1000, repeats=1, box_n=3000, box_width=12.0,
                                 measure_compile=False, dim=3)
    assert result["parameters"]["dim"] == 3
    assert [r["n"] for r in result["heap"]] == [1000, 2000]
    assert all(r["surface"] is None and r["events_per_particle"] > 1 for r in result["heap"])
    assert result["box"]["width"] == 12.0 and result["box"]["n"] == 3000
    reference = result["reference"]
    n_ref, width_ref = bench.REFERENCE_3D
    assert reference["n"] == n_ref and reference["width"] == width_ref
    # the reference case is a target whatever the other sizes: it is always run
    assert set(result["targets"]) == {"reference_us_per_sphere"}
    target = result["targets"]["reference_us_per_sphere"]
    assert target["limit"] == 6.0 and target["measured"] == reference["us_per_particle"]
    table = bench.format_table(result)
    assert "3D heap of spheres" in table and "SALTED" in table and "periodic box 12" in table
    bench.write_plot(result, tmp_path / "b3.png")
    assert imread(tmp_path / "b3.png").ndim == 3


def test_bench_3d_targets_from_a_synthetic_result():
    record = dict(n=1_000_000, seconds=100.0, seconds_min=99.0, seconds_max=101.0,
                  runs=[100.0], events=1, events_per_particle=1.0, ns_per_event=1.0,
                  us_per_particle=100.0, surface=None)
    result = {"parameters": {"dim": 3}, "heap": [record],
              "box": dict(record, seconds=40.0, width=bench.BOX_WIDTH_3D),
              "reference": dict(record, n=100_000, us_per_particle=7.0),
              "memory": {"heap_n": 1_000_000, "heap_bytes_per_particle": 140.0,
                         "box_n": 1_000_000, "box_bytes_per_particle": 160.0}}
    targets = bench._evaluate_targets(result)
    assert {key: t["met"] for key, t in targets.items()} == {
        "reference_us_per_sphere": False, "box_1e6_seconds": False,
        "heap_1e6_seconds": True, "heap_memory_1e6": True, "box_memory_1e6": False}
