"""Heap shape, segregation and stratification on configurations with known answers."""
import math

import numpy as np
import pytest

import btr
from btr.analysis import HeapShape, Segregation, stripe_analysis
from btr.analysis.report import analyze
from btr.cli import main
from btr.packing import Packing


def synthetic(positions, radii, kind="open"):
    n = len(radii)
    container = {"kind": kind} if kind == "open" else {"kind": kind, "width": 400.0}
    return Packing(positions, radii, np.full((n, 2), -1), {"container": container})


@pytest.mark.parametrize("angle", [25.0, 40.0, 55.0])
def test_cone_of_known_angle(angle):
    # disks of radius 0.5 on a unit grid filling y <= H - |x| tan(angle)
    slope = math.tan(math.radians(angle))
    height = 80.0
    xs, ys = np.meshgrid(np.arange(-200, 201, 1.0), np.arange(0.5, height, 1.0), indexing="ij")
    keep = ys + 0.5 <= height - np.abs(xs) * slope
    positions = np.stack([xs[keep], ys[keep]], axis=1)
    shape = HeapShape().compute(synthetic(positions, np.full(len(positions), 0.5)))
    assert shape.angle_left_deg == pytest.approx(angle, abs=1.0)
    assert shape.angle_right_deg == pytest.approx(angle, abs=1.0)
    assert shape.height == pytest.approx(height, abs=1.0)
    assert shape.base_radius == pytest.approx(height / slope, rel=0.05)


def test_equal_disk_heap_has_the_crystal_angle(crystal_heap):
    shape = HeapShape().compute(crystal_heap)
    assert shape.angle_deg == pytest.approx(60.0, abs=1.0)


@pytest.mark.parametrize("normal_deg, half_period", [(0.0, 5.0), (30.0, 4.0), (120.0, 6.0)])
def test_hand_built_stripes_are_found(normal_deg, half_period):
    xs, ys = np.meshgrid(np.arange(0, 200, 1.0), np.arange(0, 200, 1.0), indexing="ij")
    xs, ys = xs.ravel(), ys.ravel()
    normal = math.radians(normal_deg)
    small = (np.floor((xs * math.cos(normal) + ys * math.sin(normal)) / half_period) % 2) == 1
    packing = synthetic(np.stack([xs, ys + 0.5], axis=1), np.where(small, 0.25, 0.5), "box")
    strat = Segregation(cell=1.0).compute(packing).stratification
    assert strat["spacing"] == pytest.approx(2 * half_period, rel=0.05)
    orientation = (normal_deg + 90.0) % 180.0
    difference = abs((strat["orientation_deg"] - orientation + 90.0) % 180.0 - 90.0)
    assert difference < 2.0
    assert strat["significance"] > 10.0


def test_random_mixture_shows_no_stratification():
    rng = np.random.default_rng(4)
    xs, ys = np.meshgrid(np.arange(0, 200, 1.0), np.arange(0, 200, 1.0), indexing="ij")
    small = rng.random(xs.size) < 0.4
    packing = synthetic(np.stack([xs.ravel(), ys.ravel() + 0.5], axis=1),
                        np.where(small, 0.25, 0.5), "box")
    seg = Segregation(cell=1.0).compute(packing)
    assert seg.stratification["significance"] < 1.2
    assert seg.small_fraction == pytest.approx(0.4 * 0.25 / (0.4 * 0.25 + 0.6), abs=0.02)


def test_radial_profile_sees_small_particles_near_the_axis():
    xs, ys = np.meshgrid(np.arange(-100, 101, 1.0), np.arange(0.5, 50, 1.0), indexing="ij")
    xs, ys = xs.ravel(), ys.ravel()
    small = np.abs(xs) < 30
    seg = Segregation(cell=5.0, shuffles=0).compute(
        synthetic(np.stack([xs, ys], axis=1), np.where(small, 0.25, 0.5)))
    distance, fraction = seg.radial_profile
    assert np.all(fraction[distance < 25] == 1.0) and np.all(fraction[distance > 35] == 0.0)


def test_stripe_analysis_needs_data():
    assert math.isnan(stripe_analysis(np.full((3, 3), np.nan), 1.0)["spacing"])


def test_bidisperse_heap_is_stratified_along_its_flanks():
    packing = btr.Simulation(btr.OpenFloor(), seed=1).deposit(
        40_000, btr.Discrete([0.5, 1.0], [0.5, 0.5])).packing
    result = analyze(packing)
    strat = result["stratification"]
    assert strat["detected"]
    # stripes run parallel to the flanks
    assert abs(strat["left"]["orientation_deg"] - result["angle_of_repose_left_deg"]) < 15
    assert abs(strat["right"]["orientation_deg"] - (180 - result["angle_of_repose_right_deg"])) < 15


def test_analyze_command_json_keys(tmp_path, capsys, small_heap):
    path = tmp_path / "heap.npz"
    small_heap.save(path)
    assert main(["analyze", str(path), "--json", "--png", str(tmp_path / "a.png")]) == 0
    import json

    result = json.loads(capsys.readouterr().out)
    for key in ("n", "dim", "packing_fraction_bulk", "mean_contacts_bulk", "mean_height",
                "angle_of_repose_deg", "height", "base_radius", "stratification"):
        assert key in result
    assert (tmp_path / "a.png").exists()
