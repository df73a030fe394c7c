"""The scan script of stress/ (not part of the package: loaded by its path)."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

import btr

SCRIPT = Path(__file__).resolve().parent.parent / "stress" / "scan_insertion_grids.py"


@pytest.fixture(scope="module")
def scan():
    spec = importlib.util.spec_from_file_location("scan_insertion_grids", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_stress_scan_stream_depends_on_the_seed_alone(scan):
    # the README quotes run 15 336 of `--container box --seed 12` as the
    # event-limit error fixed by the crest rule: the stream must stay the same
    # (NumPy keeps its Generator streams stable in practice, without promising
    # it: a new NumPy that changes them fails here, and the README's quote
    # must then be redone)
    rng = np.random.default_rng(12)
    for _ in range(15_336):
        numbers = scan.draw(rng, "box")
    assert numbers == ("box", 11.787666778444468, 2.7838585708494406, 574, 1e-09,
                       566492068, 482917465)


def test_stress_scan_configuration_is_the_regression_case(scan):
    sim, points = scan.configuration("box", 11.787666778444468, 2.7838585708494406, 81,
                                     1e-09, 566492068, 482917465)
    assert points.shape == (81, 2)
    assert np.all(points >= 0.5) and np.all(points <= [11.287666778444468, 2.2838585708494406])
    sim.deposit(81, btr.Monodisperse(0.5), btr.InsertionPoints(points), max_events=10_000)
    assert btr.validate(sim.packing).ok


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("container", ["box", "periodic", "open"])
def test_stress_scan_runs_and_reports(scan, container, dim, capsys):
    assert scan.main(["--container", container, "--seconds", "0.3", "--seed", "5",
                      "--dim", str(dim)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{container} ({dim}D): ")
    assert " ok" in out


def test_stress_scan_2d_reports_a_failure(scan, monkeypatch, capsys):
    # a failing run is counted, reported with its configuration, and makes
    # the exit status 1 (every run made to fail)
    monkeypatch.setattr(scan, "run", lambda numbers, dim: "DepositionError: made up")
    assert scan.main(["--container", "box", "--seconds", "0.2", "--dim", "2"]) == 1
    out = capsys.readouterr().out
    assert "DepositionError: made up" in out and "first 'DepositionError" in out


def test_stress_scan_makes_one_run_at_least(scan, capsys):
    assert scan.main(["--container", "open", "--seconds", "0"]) == 0
    assert capsys.readouterr().out.startswith("open (3D): 1 runs")
