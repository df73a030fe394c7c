"""The drum wall in the 3D kernel: the root searches of
:mod:`btr.backend.groove3d` against dense sampling of the motions, and
single spheres in an empty or nearly empty drum against closed forms."""
import math

import numpy as np
import pytest

import btr
from btr.backend import codes, groove3d
from btr.backend.deposit3d import trace
from btr.backend.paths import PathBuffer
from btr.engine.engine3d import Engine3D
from btr.backend import deposit3d

SAMPLES = 200_001


def test_quartic_roots_agree_with_numpy_on_random_quartics():
    rng = np.random.default_rng(5)
    for _ in range(300):
        coeffs = rng.normal(size=5)
        count, *roots = groove3d.quartic_roots(*coeffs, -3.0, 3.0)
        expected = np.roots(coeffs[::-1])
        real = np.sort(expected[(np.abs(expected.imag) < 1e-12)
                                & (np.abs(expected.real) <= 3.0)].real)
        assert count == real.size
        np.testing.assert_allclose(roots[:count], real, rtol=1e-9, atol=1e-12)


def test_quartic_roots_of_a_double_root_and_exact_zeros():
    # (u - 1)^2 (u + 2) u: roots -2, 0 and the double 1 (touching, value 0 there)
    c = np.polynomial.polynomial.polyfromroots([1.0, 1.0, -2.0, 0.0])
    count, *roots = groove3d.quartic_roots(*c, -5.0, 5.0)
    # the double root is found where rounding makes the values change sign
    # (once or twice), next to 1
    assert count in (3, 4)
    assert roots[0] == -2.0 and abs(roots[1]) <= 1e-15
    assert all(abs(root - 1.0) < 1e-7 for root in roots[2:count])


def _circle_points(u, o, rc, u1, u2):
    c = (1.0 - u * u) / (1.0 + u * u)
    s = 2.0 * u / (1.0 + u * u)
    return o + rc * (c[:, None] * u1 + s[:, None] * u2)


def _random_frame(rng):
    u1 = rng.normal(size=3)
    u1 /= np.linalg.norm(u1)
    u2 = rng.normal(size=3)
    u2 -= u2.dot(u1) * u1
    u2 /= np.linalg.norm(u2)
    return u1, u2


def test_circle_cylinder_hit_is_the_first_crossing_of_dense_samples():
    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(400):
        rho = rng.uniform(2.0, 20.0)
        axis = np.array([0.0, 0.0, rho + 0.5])  # x, (y unused), z of the axis
        u1, u2 = _random_frame(rng)
        rc = rng.uniform(0.5, 2.0)
        # a circle whose start lies inside the cylinder, near its wall
        angle = rng.uniform(-math.pi, math.pi)
        start = axis + (rho - rng.uniform(0.0, 1.5)) * np.array([math.sin(angle), 0.0,
                                                                   -math.cos(angle)])
        o = start - rc * u1
        hi = rng.choice([rng.uniform(0.2, 5.0), math.inf])
        found = groove3d.circle_cylinder_hit(o[0] - axis[0], o[2] - axis[2], u1[0], u1[2], u2[0],
                                             u2[2], rc, rho, 0.0, hi)
        top = min(hi, 50.0)
        u = np.linspace(0.0, top, SAMPLES)
        points = _circle_points(u, o, rc, u1, u2)
        outside = np.hypot(points[:, 0] - axis[0], points[:, 2] - axis[2]) > rho
        if found == math.inf:
            assert not outside.any()
            continue
        checked += 1
        first = u[np.argmax(outside)] if outside.any() else math.inf
        # no sample before the root is beyond the wall; the root is a crossing
        assert first >= found - 1e-12
        point = _circle_points(np.array([found]), o, rc, u1, u2)[0]
        assert abs(math.hypot(point[0] - axis[0], point[2] - axis[2]) - rho) <= 1e-9 * rho
    assert checked > 50


def _groove_case(rng):
    """A wall-sphere groove with a start on it: (ax, az, rho, p, s, sigma,
    t0, t_end) or None."""
    rho = rng.uniform(3.0, 30.0)
    ax, az = 0.0, rho + rng.uniform(0.5, 1.0)
    s = rng.uniform(1.0, 2.0)
    # p inside, within s of the cylinder of radius rho
    angle = rng.uniform(-1.4, 1.4)
    depth = rng.uniform(0.05, 0.95) * s
    p = np.array([ax + (rho - depth) * math.sin(angle), rng.uniform(0.0, 5.0),
                  az - (rho - depth) * math.cos(angle)])
    # a start on the curve: a phi where q > 0
    k0, k1, k2 = groove3d.groove_q_coefficients(ax, az, rho, p[0], p[2], s)
    ts = np.linspace(-3.0, 3.0, 20001)
    q = (k0 + k1 * ts + k2 * ts * ts) / (1.0 + ts * ts)
    inside = ts[(q > 0.01) & (np.abs(ts) > 1e-3)]
    if inside.size == 0:
        return None
    t0 = float(rng.choice(inside))
    sigma = float(rng.choice([-1.0, 1.0]))
    t_end = groove3d.groove_end(t0, ax, az, rho, p[0], p[2], s)
    return ax, az, rho, p, s, sigma, t0, t_end


def _groove_points(ts, ax, az, rho, p, s, sigma):
    """The groove's centres at ``ts`` (tan(phi / 2)), computed independently
    of the kernel: on the cylinder at angle phi, on p's contact sphere."""
    phi = 2.0 * np.arctan(np.asarray(ts, dtype=float))
    x = ax + rho * np.sin(phi)
    z = az - rho * np.cos(phi)
    q = s * s - (x - p[0]) ** 2 - (z - p[2]) ** 2
    y = p[1] + sigma * np.sqrt(np.maximum(q, 0.0))
    return np.column_stack([x, y, z])


def test_groove_points_lie_on_the_cylinder_and_the_contact_sphere():
    rng = np.random.default_rng(3)
    for _ in range(50):
        case = _groove_case(rng)
        if case is None:
            continue
        ax, az, rho, p, s, sigma, t0, t_end = case
        ts = np.linspace(t0, t_end, 101)[:-1]
        points = _groove_points(ts, ax, az, rho, p, s, sigma)
        np.testing.assert_allclose(np.hypot(points[:, 0] - ax, points[:, 2] - az), rho,
                                   rtol=1e-13)
        np.testing.assert_allclose(np.linalg.norm(points - p, axis=1), s, rtol=1e-6)
        # the kernel's points are these
        kernel = np.array([groove3d.groove_point(t, ax, az, rho, p[0], p[1], p[2], s, sigma)[:3]
                           for t in ts])
        np.testing.assert_allclose(kernel, points, rtol=1e-12, atol=1e-12 * rho)
        # the height decreases along the motion (towards t = 0)
        assert np.all(np.diff(points[:, 2]) <= 1e-12)


def test_groove_end_is_the_lowest_line_or_where_the_branch_ends():
    rng = np.random.default_rng(4)
    for _ in range(200):
        case = _groove_case(rng)
        if case is None:
            continue
        ax, az, rho, p, s, sigma, t0, t_end = case
        k0, k1, k2 = groove3d.groove_q_coefficients(ax, az, rho, p[0], p[2], s)
        ts = np.linspace(t0, t_end, SAMPLES)
        q = (k0 + k1 * ts + k2 * ts * ts) / (1.0 + ts * ts)
        assert q[:-1].min() > -1e-9 * s * s  # no earlier end of the branch
        if t_end != 0.0:
            assert abs(q[-1]) <= 1e-9 * s * s


def test_groove_sphere_hit_is_the_first_contact_of_dense_samples():
    rng = np.random.default_rng(6)
    hits = 0
    for _ in range(600):
        case = _groove_case(rng)
        if case is None:
            continue
        ax, az, rho, p, s, sigma, t0, t_end = case
        # another sphere near the groove
        ts = np.linspace(t0, t_end, SAMPLES)
        points = _groove_points(ts[::2000], ax, az, rho, p, s, sigma)
        near = points[rng.integers(points.shape[0])]
        sq = rng.uniform(1.0, 2.0)
        q = near + rng.normal(size=3) * 0.5
        q = q + (q - near) / np.linalg.norm(q - near) * rng.uniform(0.7, 1.05) * sq
        found = groove3d.groove_sphere_hit(t0, t_end, False, ax, az, rho, p[0], p[1], p[2], s,
                                           sigma, q[0], q[1], q[2], sq)
        dense = _groove_points(ts, ax, az, rho, p, s, sigma)
        inside = np.linalg.norm(dense - q, axis=1) < sq
        if math.isnan(found):
            assert not inside[1:].any() or inside.all()
            continue
        hits += 1
        # no sample strictly before the hit is inside the other contact sphere
        before = (ts - found) * np.sign(t_end - t0) < -1e-12
        assert not inside[before].any()
        if found != t0:
            point = _groove_points([found], ax, az, rho, p, s, sigma)[0]
            assert abs(np.linalg.norm(point - q) - sq) <= 1e-8 * sq
    assert hits > 50


def _multipliers(ts, ax, az, rho, p, s, sigma):
    """(K, 2): the groove's two multipliers (up to positive factors) at ``ts``."""
    points = _groove_points(ts, ax, az, rho, p, s, sigma)
    n_wall = np.column_stack([ax - points[:, 0], np.zeros(len(ts)), az - points[:, 2]]) / rho
    n_p = (points - p) / s
    cosine = np.sum(n_wall * n_p, axis=1)
    return np.column_stack([n_wall[:, 2] - cosine * n_p[:, 2], n_p[:, 2] - cosine * n_wall[:, 2]])


def test_groove_release_is_the_first_sign_change_of_the_multipliers():
    rng = np.random.default_rng(7)
    released = 0
    for _ in range(300):
        case = _groove_case(rng)
        if case is None:
            continue
        ax, az, rho, p, s, sigma, t0, t_end = case
        found = groove3d.groove_release(t0, t_end, ax, az, rho, p[0], p[2], s)
        ts = np.linspace(t0, t_end, 20001)
        values = _multipliers(ts, ax, az, rho, p, s, sigma)
        if not (values[0] > 0.0).all():
            continue  # not a groove the kernel rolls in: a support does not push
        # a multiplier that stops pushing on the way
        drops = [(ts[np.argmax(values[:, k] < 0.0)] if (values[:, k] < 0.0).any() else None)
                 for k in range(2)]
        drops = [d for d in drops if d is not None]
        if math.isnan(found):
            assert not drops
            continue
        released += 1
        first = min(drops, key=lambda d: abs(d - t0))
        step = abs(ts[1] - ts[0])
        assert abs(first - found) <= step * 1.01
    assert released > 10


def _engine(container, positions, radii):
    n = positions.shape[0]
    total = radii.shape[0]
    pos = np.zeros((total, 3))
    pos[:n] = positions
    supports = np.full((total, 3), codes.NONE, dtype=np.int64)
    return Engine3D(container, pos, radii, supports, n, float(radii.max()), np.uint64(3))


def _run(engine, insert_xy, fix=True, rests=None, record=0):
    paths = PathBuffer(np.zeros((record, 3)), np.zeros((record, 4), dtype=np.int64),
                       np.zeros(3, dtype=np.int64))
    first = engine.n_fixed
    rests = np.zeros((0, 6)) if rests is None else rests
    status, particle, extra = trace(first, first + insert_xy.shape[0], fix, insert_xy,
                                    np.empty(0), first, engine.rmax, *engine.spheres, *engine.grid, *engine.bounds,
                                    np.uint64(1), 100_000, *deposit3d.scratch_arrays(4096),
                                    *paths, np.zeros(3, dtype=np.int64), rests)
    assert status == codes.OK, (status, particle, extra)
    return paths


@pytest.mark.parametrize("x", [0.0, 0.3, -2.2, 3.9, -4.5])
def test_a_sphere_alone_lands_on_the_wall_in_closed_form_and_rolls_to_the_lowest_line(x):
    radius_drum, r = 5.0, 0.5
    container = btr.Drum(radius_drum).for_dim(3)
    engine = _engine(container, np.zeros((0, 3)), np.array([r]))
    paths = _run(engine, np.array([[x, 2.0]]), record=16)
    count = int(paths.count[0])
    kinds = paths.info[:count, 1]
    assert kinds[0] == codes.PATH_START and kinds[1] == codes.PATH_FALL
    rho = radius_drum - r
    # the landing height, exactly the closed form
    assert paths.xyz[1, 2] == radius_drum - math.sqrt((rho - x) * (rho + x))
    assert paths.xyz[1, 0] == x
    final = engine.spheres.positions[0]
    assert abs(final[0]) <= 1e-12 * radius_drum
    assert abs(final[2] - r) <= 1e-12 * radius_drum
    assert final[1] == 2.0  # along the axis the wall is level
    assert engine.spheres.supports[0].tolist() == [codes.DRUM_WALL, codes.NONE, codes.NONE]
    if x != 0.0:
        assert codes.PATH_ROLL in kinds.tolist()


def test_a_sphere_at_the_edge_of_the_drum_lands_on_the_equator_and_rolls_down():
    container = btr.Drum(4.0).for_dim(3)
    engine = _engine(container, np.zeros((0, 3)), np.array([0.5]))
    _run(engine, np.array([[3.5, 1.0]]))
    assert abs(engine.spheres.positions[0, 0]) <= 1e-12
    assert abs(engine.spheres.positions[0, 2] - 0.5) <= 1e-12


def test_a_sphere_beside_another_on_the_wall_slides_round_it_to_the_lowest_line():
    # the second sphere rolls off the first (at the lowest line) within the
    # plane y = const and meets the wall beside it: stable in 2D, but in 3D
    # the crest of the wall-sphere groove (the groove descends both ways
    # along y), so it leaves along the groove, round the first sphere, to
    # the lowest line beside it
    radius_drum, r = 5.0, 0.5
    container = btr.Drum(radius_drum).for_dim(3)
    engine = _engine(container, np.array([[0.0, 3.0, r]]), np.array([r, r]))
    paths = _run(engine, np.array([[0.2, 3.0]]), record=32)
    kinds = paths.info[:int(paths.count[0]), 1].tolist()
    assert codes.PATH_GROOVE in kinds
    rest = engine.spheres.positions[1]
    assert abs(rest[0]) <= 1e-12 and abs(rest[2] - r) <= 1e-12
    assert abs(abs(rest[1] - 3.0) - 2 * r) <= 1e-12
    assert engine.spheres.supports[1, 0] == codes.DRUM_WALL


def test_drum_trace_without_fixing_gives_each_rest_on_the_unchanged_packing():
    container = btr.Drum(6.0)
    sim = btr.Simulation(container, seed=2, dim=3)
    sim.deposit(120, btr.Uniform(0.5, 1.0), btr.UniformRain())
    base = sim.packing
    rng = np.random.default_rng(1)
    batch = 10
    radii = np.concatenate([base.radii, rng.uniform(0.5, 1.0, batch)])
    xy = np.column_stack([rng.uniform(-4.9, 4.9, batch), rng.uniform(0.0, 12.0, batch)])
    engine = _engine(container.for_dim(3), base.positions, radii)
    rests = np.zeros((batch, 6))
    _run(engine, xy, fix=False, rests=rests)
    for k in range(batch):
        alone = _engine(container.for_dim(3), base.positions,
                        np.concatenate([base.radii, radii[base.n + k:base.n + k + 1]]))
        _run(alone, xy[k:k + 1])
        np.testing.assert_array_equal(rests[k, :3], alone.spheres.positions[base.n])
        np.testing.assert_array_equal(rests[k, 3:], alone.spheres.supports[base.n])
