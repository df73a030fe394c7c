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


@pytest.mark.parametrize("dim, n, width", [(2, 600, 64.0), (3, 2500, 20.0)])
def test_bench_applications_powder_times_each_cycle(dim, n, width):
    result = bench.run_powder_benchmark(systems=((n, width),), blocks=(3.0, 4.0), cycles=2,
                                        dim=dim)
    assert result["parameters"]["dim"] == dim
    assert [run["block"] for run in result["runs"]] == [3.0, 4.0]
    for run in result["runs"]:
        assert run["dim"] == dim and run["n"] == n and run["width"] == width
        assert len(run["cycle_seconds"]) == 2 and run["initial_seconds"] > 0
        assert run["median_cycle_seconds"] == pytest.approx(
            sorted(run["cycle_seconds"])[0] / 2 + sorted(run["cycle_seconds"])[1] / 2)
        assert 0.02 < run["packing_fraction"] < 0.9


def test_bench_applications_powder_cli_3d(capsys):
    assert main(["bench", "--powder", "2500", "--dim", "3", "--blocks", "3"]) == 0
    out = capsys.readouterr().out
    assert "powder 3D N=2500 L=20 l=3:" in out  # sqrt(2500 / 6.25) = 20
    assert main(["bench", "--blocks", "3"]) == 2
    assert "--blocks is an option of --powder" in capsys.readouterr().err
