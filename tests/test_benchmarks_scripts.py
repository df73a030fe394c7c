"""Smoke tests of the measurement scripts in ``benchmarks/`` that the README
quotes (tiny sizes, each in its own interpreter as a user runs it): they run,
and print what they are read for. The figures themselves are not tested."""
import json
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "benchmarks"

pytestmark = pytest.mark.skipif(not BENCHMARKS.is_dir(),
                                reason="benchmarks/ is not beside the tests")


def run(script, *args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT / "src")] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                               if p]))
    done = subprocess.run([sys.executable, str(BENCHMARKS / script), *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def _refuse(constant):
    raise ValueError(f"{constant} is not JSON")


def test_benchmarks_fragments_replay_prints_its_fingerprint():
    out = run("clusters3d_speed.py", "fragments", 3000, 40, 5)
    assert "fragments (blocks of 5 diameters)" in out
    assert "fingerprint" in out and "per event" in out


def test_benchmarks_drum_avalanche_is_json_even_without_long_rollers():
    out = run("drum_measure.py", "avalanche", 2000, 8)
    # strict JSON: NaN (a mean over no long rollers) is not JSON
    record = json.loads(out.strip().splitlines()[-1], parse_constant=_refuse)
    assert record["part"] == "avalanche" and record["n"] == 2000
    assert record["events_per_disk"] >= 1.0
    if record["long_rollers"] == 0:
        assert record["long_mean_events"] is None


def test_benchmarks_powder_memory_3d_stages():
    out = run("powder_memory.py", 3000, 30, 1, 5, 3, "norestore")
    assert "cycle seconds" in out
