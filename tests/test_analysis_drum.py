"""Drum analyses on beds whose answers are known by construction."""
import math

import numpy as np
import pytest

import btr
from btr.analysis.drum import (
    DrumSurface,
    FlowingLayer,
    RadialSegregation,
    WallLayer,
    tracer_orbits,
)
from btr.applications.drum import rotate

RADIUS = 50.0


def _packing(positions, radii, angle=0.0, ids=None):
    positions = np.asarray(positions, dtype=float)
    meta = {"container": btr.Drum(RADIUS).to_dict(), "drum": {"steps": 0, "angle": angle}}
    return btr.Packing(positions, np.asarray(radii, dtype=float),
                       np.full(positions.shape, -1), meta, ids=ids)


def _tilted_bed(slope_deg, spacing=1.0, radius=0.5):
    """Disks on a square lattice inside the drum below a line through the
    axis rising at ``slope_deg``."""
    xs, ys = np.meshgrid(np.arange(-RADIUS, RADIUS, spacing), np.arange(0.0, 2 * RADIUS, spacing))
    points = np.column_stack([xs.ravel(), ys.ravel()])
    inside = np.hypot(points[:, 0], points[:, 1] - RADIUS) <= RADIUS - radius
    below = points[:, 1] - radius <= RADIUS + math.tan(math.radians(slope_deg)) * points[:, 0]
    points = points[inside & below]
    return _packing(points, np.full(len(points), radius))


@pytest.mark.parametrize("slope", [0.0, 30.0, -20.0])
def test_analysis_drum_surface_angle_of_a_tilted_bed(slope):
    surface = DrumSurface().compute(_tilted_bed(slope))
    assert surface.angle == pytest.approx(slope, abs=2.0)
    assert surface.x.size == surface.height.size > 10


def test_analysis_drum_segregation_of_a_core_and_a_ring():
    angles = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    core = np.column_stack([5 * np.cos(angles), RADIUS / 2 + 5 * np.sin(angles)])
    ring = np.column_stack([20 * np.cos(angles), RADIUS / 2 + 20 * np.sin(angles)])
    middle = np.column_stack([12 * np.cos(angles), RADIUS / 2 + 12 * np.sin(angles)])
    positions = np.vstack([core, middle, ring])
    radii = np.concatenate([np.full(300, 0.2), np.full(300, 0.5), np.full(300, 1.0)])
    result = RadialSegregation().compute(_packing(positions, radii))
    assert result.index == pytest.approx(15.0 / RADIUS, rel=1e-9)
    assert result.centres_index == pytest.approx(0.0, abs=1e-9)
    mixed = RadialSegregation().compute(_packing(positions, np.full(900, 0.5)))
    assert abs(mixed.index) < 0.05   # equal radii: random thirds


def test_analysis_drum_flowing_layer_and_tracers_of_a_rigid_turn():
    bed = _tilted_bed(10.0)
    ids = np.arange(bed.n)[::-1].copy()
    before = _packing(bed.positions, bed.radii, ids=ids)
    turned = rotate(bed.positions, (0.0, RADIUS), math.radians(5.0))
    order = np.random.default_rng(0).permutation(bed.n)
    after = _packing(turned[order], bed.radii[order], angle=5.0, ids=ids[order])
    layer = FlowingLayer(before, 5.0).compute(after)
    assert layer.fraction == 0.0 and layer.thickness == 0.0
    moved = turned[order].copy()
    moved[:10, 1] -= 0.2   # ten particles slide down by 0.4 radii
    layer = FlowingLayer(before, 5.0).compute(_packing(moved, bed.radii[order], 5.0,
                                                       ids[order]))
    assert layer.flowing.sum() == 10
    orbits = tracer_orbits([before, after], ids[:3])
    np.testing.assert_allclose(orbits[1], orbits[0], atol=1e-9)


def test_analysis_drum_wall_layer_finds_a_chain_above_the_surface():
    bed = _tilted_bed(0.0)
    theta = np.radians(np.arange(5.0, 60.0, 1.2))   # a chain up the right wall
    rho = RADIUS - 0.5
    chain = np.column_stack([rho * np.cos(theta), RADIUS + rho * np.sin(theta)])
    packing = _packing(np.vstack([bed.positions, chain]),
                       np.full(bed.n + len(chain), 0.5))
    layer = WallLayer().compute(packing)
    assert layer.count >= len(chain) - 6 and layer.highest == pytest.approx(58.6, abs=0.5)
    assert WallLayer().compute(bed).count == 0


def test_analysis_drum_refuses_other_containers():
    box = btr.Simulation(btr.Box(10.0), seed=1).deposit(30, btr.Monodisperse(0.5)).packing
    with pytest.raises(btr.ConfigurationError, match="drum"):
        RadialSegregation().compute(box)


def test_analysis_drum_info_and_analyze_on_a_drum_file(tmp_path):
    from btr.analysis import analyze, info

    drum = btr.RotatingDrum(2000, btr.EqualMassPerRadius(0.3, 1.0), fill=0.5, seed=4).run(3)
    packing = drum.packing
    report = analyze(packing)
    # the bulk window lies inside the bed: the rule's bulk fraction, 4 contacts
    assert 0.75 < report["packing_fraction_bulk"] < 0.88
    assert abs(report["mean_contacts_bulk"] - 4.0) < 0.1
    assert report["surface_angle_deg"] == DrumSurface().compute(packing).angle
    assert report["segregation_index"] == RadialSegregation().compute(packing).index
    assert info(packing)["mean_contacts"] > 3.5
