"""The 2D kernel's drum wall: paths without fixing, the coverage beyond the
wall, the candidate buffer of a roll along the wall."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from trace2d import rests_without_fixing

import btr
from btr.backend import codes, deposit2d
from btr.backend.coverage2d import FULL, NBINS, boundary_mask, outside_circle_mask
from btr.engine.engine2d import Engine2D


def test_drum_trace_without_fixing_gives_each_rest_on_the_unchanged_packing():
    container = btr.Drum(20.0)
    sim = btr.Simulation(container, seed=5)
    sim.deposit(300, btr.Uniform(0.4, 0.6), btr.UniformRain())
    base = sim.packing
    rng = np.random.default_rng(4)
    batch = 12
    radii = np.concatenate([base.radii, rng.uniform(0.4, 0.6, batch)])
    # spread over the drum, the walls included (rolls along them)
    insert_x = rng.uniform(-19.0, 19.0, batch)
    insert_x[:2] = (-19.4, 19.4)
    _, sequential = rests_without_fixing(base, radii, insert_x, container)
    assert np.any(sequential.supports[base.n:] == codes.DRUM_WALL)


def _bin_points(b, count=33):
    """Angles spread over bin ``b`` (its ends included)."""
    width = 2.0 * math.pi / NBINS
    return b * width + np.linspace(0.0, width, count)


@settings(max_examples=300, deadline=None)
@given(st.floats(0.05, 3.0), st.floats(0.0, 1.0), st.floats(0.0, 2.0 * math.pi),
       st.floats(0.05, 3.0))
def test_outside_circle_mask_sets_only_bins_beyond_the_wall(rho, depth, angle, extra):
    # a probe circle of radius rho whose centre is ``depth`` of its radius
    # inside (or outside) a wall circle of radius ``reach``
    reach = rho + extra + 5.0
    distance = reach - rho * (2.0 * depth - 0.5)
    dx, dy = -distance * math.cos(angle), -distance * math.sin(angle)  # the axis
    mask = int(outside_circle_mask(dx, dy, rho, reach))
    clear = []
    for b in range(NBINS):
        theta = _bin_points(b)
        px, py = rho * np.cos(theta), rho * np.sin(theta)
        distance_to_axis = np.hypot(px - dx, py - dy)
        if mask >> b & 1:
            assert np.all(distance_to_axis > reach)  # conservative: wholly beyond the wall
        elif np.all(distance_to_axis > reach + 1e-6 * rho):
            clear.append(b)
    # an arc beyond the wall wider than two bins has all its bins set (a
    # narrower one may be left unset: conservative, as for pairs of disks)
    wide = sum(1 for b in range(NBINS) if np.all(
        np.hypot(rho * np.cos(_bin_points(b)) - dx, rho * np.sin(_bin_points(b)) - dy) > reach))
    if wide >= 3:
        assert not clear, f"bins {clear} beyond the wall not set"


def test_a_disk_on_the_wall_is_covered_beyond_it():
    container = btr.Drum(10.0)
    table = container.kernel_table(2)
    # at the lowest point: the lower half of its probe circle is beyond the wall
    mask = int(boundary_mask(table, 0.0, 0.5, 0.5, 0.5))
    set_bins = [b for b in range(NBINS) if mask >> b & 1]
    assert set_bins and all(b >= NBINS // 2 for b in set_bins)
    assert len(set_bins) > NBINS // 3
    # near the axis, nothing
    assert int(boundary_mask(table, 0.0, 10.0, 0.5, 0.5)) == 0
    assert boundary_mask(table, 0.0, 10.0, 0.5, 20.0) == FULL


def test_the_engine_resumes_with_a_larger_buffer_when_the_kernel_asks(monkeypatch):
    # a roll along the wall keeps few candidates in practice (those it hits
    # first end it), so the kernel's request is simulated once here
    container = btr.Drum(25.0)
    rng = np.random.default_rng(7)
    n = 240
    radii = rng.uniform(0.2, 0.6, n)
    insert_x = rng.uniform(-24.0, 24.0, n)
    insert_x[::5] = np.sign(insert_x[::5]) * (25.0 - radii[::5])  # onto the wall
    kernel = deposit2d.deposit
    asked = []

    def full_once(state, coverage, grid, columns, bounds, scratch, paths, insert, heights,
                  first_new, start, stop, *args):
        if not asked and start > 0:
            asked.append(scratch.buf.shape[0])
            out = kernel(state, coverage, grid, columns, bounds, scratch, paths, insert,
                         heights, first_new, start, n // 2, *args)
            assert out[0] == codes.OK
            return codes.BUFFER_FULL, n // 2, 0
        return kernel(state, coverage, grid, columns, bounds, scratch, paths, insert, heights,
                      first_new, start, stop, *args)

    def run():
        positions = np.zeros((n, 2))
        supports = np.full((n, 2), codes.NONE, dtype=np.int64)
        engine = Engine2D(container, positions, radii, supports, 0, float(radii.min()),
                          float(radii.max()), np.uint64(11))
        engine.run(insert_x[:1], 0, 1, 100_000)
        engine.run(insert_x, 0, n, 100_000)
        return engine

    normal = run()
    monkeypatch.setattr(deposit2d, "deposit", full_once)
    resumed = run()
    assert asked and resumed.buffer_columns == 2 * normal.buffer_columns
    np.testing.assert_array_equal(resumed.positions, normal.positions)
    np.testing.assert_array_equal(resumed.supports, normal.supports)
