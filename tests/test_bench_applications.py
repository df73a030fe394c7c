"""The applications' benchmarks (``btr bench --drum``, ``--powder``) measure
what they say (tiny sizes; the timings themselves are not tested)."""
import btr.bench as bench
from btr.cli import main


def test_bench_applications_drum_records_fill_and_steps():
    result = bench.run_drum_benchmark(sizes=(400,), dim=2, steps=2)
    run, = result["runs"]
    assert run["n"] == 400 and len(run["step_seconds"]) == 2
    assert run["median_step_seconds"] > 0 and run["revolution_seconds"] == \
        100 * run["median_step_seconds"]
    assert run["drum_radius"] > 0


def test_bench_applications_cli(capsys):
    assert main(["bench", "--drum", "300"]) == 0
    assert "drum 2D N=300" in capsys.readouterr().out
