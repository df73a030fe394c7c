"""3D segregation and stratification (spheres, vertical axis z) on hand-built
mixtures with known answers, and on a small engine heap."""
import math

import numpy as np
import pytest

import btr
from btr.analysis import Segregation
from btr.analysis.report import STRATIFICATION_SIGNIFICANCE, analyze, plot_report
from btr.errors import ConfigurationError
from btr.packing import Packing

LARGE, SMALL = 0.5, 0.25


def build(positions, radii, container):
    positions = np.asarray(positions, dtype=float)
    n = len(positions)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (n,))
    return Packing(positions, radii, np.full((n, 3), -1, dtype=np.int64),
                   {"container": container.to_dict()})


def grid(nx, ny, nz, x0=0.5, y0=0.5):
    """Centres of a unit simple cubic lattice, the first layer at z = 0.5."""
    x, y, z = np.meshgrid(x0 + np.arange(nx), y0 + np.arange(ny), 0.5 + np.arange(nz),
                          indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)


def cone(angle, height, centre):
    """Unit-grid centres filling z + 0.5 <= height - r tan(angle) around ``centre``."""
    slope = math.tan(math.radians(angle))
    side = np.arange(-math.ceil(height / slope) - 1, math.ceil(height / slope) + 2, 1.0)
    x, y, z = np.meshgrid(side, side, np.arange(0.5, height, 1.0), indexing="ij")
    keep = z + 0.5 <= height - np.hypot(x, y) * slope
    return np.stack([x[keep] + centre[0], y[keep] + centre[1], z[keep]], axis=1)


def volume_fraction(is_small):
    small = np.count_nonzero(is_small) * SMALL ** 3
    return small / (small + np.count_nonzero(~is_small) * LARGE ** 3)


def test_small_core_of_a_heap_shows_in_the_radial_profile_and_the_section():
    centre, core = (3.0, -2.0), 6.3
    positions = cone(35.0, 14.0, centre)
    distance = np.hypot(positions[:, 0] - centre[0], positions[:, 1] - centre[1])
    is_small = distance < core
    heap = build(positions, np.where(is_small, SMALL, LARGE), btr.OpenFloor())
    seg = Segregation(cell=1.0, shuffles=0).compute(heap)
    assert seg.heap_axis == pytest.approx(centre)  # the median centre
    assert seg.small_fraction == pytest.approx(volume_fraction(is_small), rel=1e-12)
    # shells of width 1 from the axis, the distance taken in the x-y plane
    r, fraction = seg.radial_profile
    inside, outside = r + 0.5 <= core, r - 0.5 >= core
    assert inside.sum() == 6 and outside.sum() >= 10
    assert np.all(fraction[inside] == 1.0) and np.all(fraction[outside] == 0.0)
    mixed = fraction[~inside & ~outside]
    assert mixed.size == 1 and 0.0 < mixed[0] < 1.0
    # the section map through the axis: small exactly within |x - x_axis| < core
    x_edges, z_edges, field = seg.field
    assert field.shape == (len(x_edges) - 1, len(z_edges) - 1)
    assert z_edges[0] == 0.0 and z_edges[-1] >= 13.5
    mid = 0.5 * (x_edges[:-1] + x_edges[1:]) - centre[0]
    filled = np.isfinite(field)
    assert np.all(field[(np.abs(mid) + 0.5 < 1.0)[:, None] & filled] == 1.0)
    assert np.all(field[(np.abs(mid) - 0.5 > core)[:, None] & filled] == 0.0)
    # an explicit axis far off changes the answer (the profile is about that axis)
    off = Segregation(cell=1.0, shuffles=0, axis=(centre[0] + 8.0, centre[1])).compute(heap)
    assert off.heap_axis == (centre[0] + 8.0, centre[1])
    assert off.radial_profile[1][0] == 0.0


def test_flank_profile_sees_a_small_skin_under_the_surface():
    centre, angle, height = (0.0, 0.0), 35.0, 14.0
    positions = cone(angle, height, centre)
    distance = np.hypot(*positions[:, :2].T)
    depth = height - distance * math.tan(math.radians(angle)) - (positions[:, 2] + 0.5)
    is_small = depth < 4.0  # a conical skin four diameters thick
    heap = build(positions, np.where(is_small, SMALL, LARGE), btr.OpenFloor())
    seg = Segregation(cell=1.0, layer=1.0, shuffles=0).compute(heap)
    r, fraction = seg.flank_profile
    assert np.all(fraction[np.isfinite(fraction)] == 1.0) and np.isfinite(fraction).sum() >= 18
    # the whole heap (radial profile) and a thick layer hold large spheres in the core
    assert np.all(seg.radial_profile[1][r < 10] < 0.5)
    thick = Segregation(cell=1.0, layer=8.0, shuffles=0).compute(heap).flank_profile[1]
    assert np.all(thick[r < 10] < 0.5)


@pytest.mark.parametrize("layers", [2, 3])
def test_horizontal_layers_in_a_box_are_horizontal_stripes(layers):
    positions = grid(40, 24, 36)
    is_small = (np.floor((positions[:, 2] - 0.5) / layers) % 2) == 1
    bed = build(positions, np.where(is_small, SMALL, LARGE), btr.Box(40.0, 24.0))
    seg = Segregation(cell=1.0).compute(bed)
    assert seg.heap_axis is None and seg.radial_profile is None and seg.flank_profile is None
    field = seg.field[2]
    assert field.shape == (40, 36)  # x and z; y averaged
    assert np.all(field[:, ((np.arange(36) // layers) % 2) == 1] == 1.0)
    assert np.all(field[:, ((np.arange(36) // layers) % 2) == 0] == 0.0)
    strat = seg.stratification
    assert strat["spacing"] == pytest.approx(2 * layers, rel=0.05)
    assert abs((strat["orientation_deg"] + 90.0) % 180.0 - 90.0) < 2.0  # along x
    assert strat["significance"] > 10.0
    result = analyze(bed)
    assert result["small_fraction"] == pytest.approx(volume_fraction(is_small), rel=1e-12)
    assert result["stratification"]["detected"]
    # (analyze's cells of one radius leave every other row of this lattice
    # empty, so only the orientation is compared)
    assert abs((result["stratification"]["bed"]["orientation_deg"] + 90.0) % 180.0
               - 90.0) < 2.0


def test_the_section_through_the_axis_sees_its_own_stripes():
    # inclined layers (normal 30 deg from +x in the x-z plane) in the slab
    # |y| <= 1 through the axis, layers at right angles to them elsewhere
    positions = grid(81, 21, 40, x0=-40.0, y0=-10.0)
    x, y, z = positions.T
    in_slab = np.abs(y) <= 1.0
    normal = np.where(in_slab, math.radians(30.0), math.radians(120.0))
    is_small = (np.floor((x * np.cos(normal) + z * np.sin(normal)) / 4.0) % 2) == 1
    block = build(positions, np.where(is_small, SMALL, LARGE), btr.OpenFloor())
    seg = Segregation(cell=1.0, slab=2.0).compute(block)
    assert seg.heap_axis == (0.0, 0.0) and seg.used_slab == 2.0
    strat = seg.stratification
    assert strat["spacing"] == pytest.approx(8.0, rel=0.05)
    assert abs((strat["orientation_deg"] - 120.0 + 90.0) % 180.0 - 90.0) < 2.0
    assert strat["significance"] > 10.0
    # a slab thick enough to hold the other layers finds those
    other = Segregation(cell=1.0, slab=20.0).compute(block).stratification
    assert abs((other["orientation_deg"] - 30.0 + 90.0) % 180.0 - 90.0) < 2.0


def test_random_mixture_shows_no_stratification():
    rng = np.random.default_rng(4)
    positions = grid(40, 40, 40)
    is_small = rng.random(len(positions)) < 0.4
    bed = build(positions, np.where(is_small, SMALL, LARGE), btr.PeriodicBox(40.0, 40.0))
    seg = Segregation(cell=1.0).compute(bed)
    assert seg.stratification["significance"] < 1.2
    assert seg.small_fraction == pytest.approx(0.4 * 0.125 / (0.4 * 0.125 + 0.6), abs=0.005)
    result = analyze(bed)
    assert not result["stratification"]["detected"]
    assert result["stratification"]["significance"] < STRATIFICATION_SIGNIFICANCE
    # the same positions in an open floor: the section through the axis
    heap = build(positions, bed.radii, btr.OpenFloor())
    assert Segregation(cell=1.0, slab=4.0).compute(heap).stratification["significance"] < 1.3


def test_analyze_leaves_out_the_layering_at_the_floor():
    # a random mixture whose floor layer is all small: one horizontal band
    rng = np.random.default_rng(5)
    positions = grid(40, 40, 30)
    is_small = (rng.random(len(positions)) < 0.4) | (positions[:, 2] < 1.0)
    bed = build(positions, np.where(is_small, SMALL, LARGE), btr.Box(40.0))
    whole = Segregation(cell=LARGE).compute(bed).stratification
    assert whole["significance"] > STRATIFICATION_SIGNIFICANCE
    assert abs((whole["orientation_deg"] + 90.0) % 180.0 - 90.0) < 2.0
    strat = analyze(bed)["stratification"]
    assert strat["bed"]["region"] == pytest.approx((0.5, 39.5, 2.0, 29.5))
    assert not strat["detected"] and strat["significance"] < 1.2


def test_configuration_errors():
    with pytest.raises(ConfigurationError):
        Segregation(slab=0.0)
    same = build(grid(4, 4, 4), 0.5, btr.OpenFloor())
    with pytest.raises(ConfigurationError, match="different sizes"):
        Segregation().compute(same)
    mixed = build(grid(4, 4, 4), np.tile([0.5, 0.25], 32), btr.OpenFloor())
    with pytest.raises(ConfigurationError, match="section"):
        Segregation(axis=(0.0, 100.0)).compute(mixed)


def test_engine_heap_of_two_sizes(tmp_path):
    heap = btr.Simulation(btr.OpenFloor(), seed=1, dim=3).deposit(
        3000, btr.Discrete([0.5, 1.0], [0.5, 0.5])).packing
    result = analyze(heap)
    # equal numbers of radii 0.5 and 1: a volume fraction near 1/9
    assert result["small_fraction"] == pytest.approx(1.0 / 9.0, abs=0.03)
    strat = result["stratification"]
    assert set(strat) == {"left", "right", "significance", "detected"}
    assert isinstance(strat["detected"], bool)
    for name in ("left", "right"):
        part = strat[name]
        x0, x1, z0, z1 = part["region"]
        assert x0 < x1 and 0.0 < z0 < z1 < result["height"]
        for key in ("orientation_deg", "spacing", "contrast", "anisotropy", "null_anisotropy",
                    "significance"):
            assert math.isfinite(part[key]), (name, key)
        assert 0.0 <= part["orientation_deg"] < 180.0 and part["spacing"] > 0.0
    assert math.isfinite(strat["significance"])
    seg = Segregation().compute(heap)
    for r, fraction in (seg.radial_profile, seg.flank_profile):
        filled = np.isfinite(fraction)
        assert filled.sum() >= 3 and np.all((fraction[filled] >= 0) & (fraction[filled] <= 1))
    # small spheres gather near the axis (percolation), none at the rim
    assert seg.radial_profile[1][0] > 2 * seg.small_fraction
    plot_report(heap, tmp_path / "heap.png")
    assert (tmp_path / "heap.png").stat().st_size > 0
