"""The applications' benchmarks (``btr bench --drum``, ``--powder``) measure
what they say (tiny sizes; the timings themselves are not tested)."""
import pytest

import btr.bench as bench
from btr.errors import ConfigurationError
from btr.cli import main


def test_bench_applications_drum_records_fill_and_steps():
    result = bench.run_drum_benchmark(sizes=(400,), dim=2, steps=2, flowed=0)
    run, = result["runs"]
    assert run["n"] == 400 and len(run["step_seconds"]) == 2
    assert run["median_step_seconds"] > 0 and run["revolution_seconds"] == \
        100 * run["median_step_seconds"]
    assert run["drum_radius"] > 0 and run["flowed_step_seconds"] is None


def test_bench_applications_cli(capsys):
    assert main(["bench", "--drum", "300"]) == 0
    assert "drum 2D N=300" in capsys.readouterr().out


def test_bench_applications_drum_times_the_flowed_bed():
    result = bench.run_drum_benchmark(sizes=(400,), dim=2, steps=2, flowed=6)
    run, = result["runs"]
    assert run["flowed_after"] == 6 and len(run["flowed_step_seconds"]) == 2
    assert run["flowed_events_per_particle"] >= 1.0 and run["events_per_particle"] >= 1.0
    # the revolution is extrapolated from the flowed bed, not from the fill
    assert run["revolution_seconds"] == 100 * run["flowed_median_step_seconds"]


def test_bench_applications_drum_flowed_needs_the_first_steps(capsys):
    with pytest.raises(ConfigurationError, match="at least the 5 steps"):
        bench.run_drum_benchmark(sizes=(300,), steps=5, flowed=3)
    assert main(["bench", "--flowed", "3"]) == 2
    assert "--flowed is an option of --drum" in capsys.readouterr().err
