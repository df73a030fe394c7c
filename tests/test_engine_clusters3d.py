"""The 3D rigid-cluster driver: dimers and trimers on a floor, on a triangle
of spheres, in a box corner, hanging; seeds; one-sphere bodies against the
3D engine; validity of clump beds (no overlap between bodies, nothing
through the floor or the walls, every body held by cluster_is_stable3d)."""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

import btr
from btr.backend import codes
from btr.engine.clusters3d import cluster_is_stable3d, run_clusters3d
from btr.errors import ConfigurationError, DepositionError
from mixed_batches import assert_same_packing, mixed_against_three


def rotations(n, seed):
    rng = np.random.default_rng(seed)
    q, r = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    return q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]


def centred(points):
    points = np.asarray(points, dtype=float)
    return points - points.mean(axis=0)


DIMER = centred([[0, 0, 0], [1, 0, 0]])
TRIMER = centred([[0, 0, 0], [1, 0, 0], [0.5, math.sqrt(3) / 2, 0]])
TETRA = centred([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / math.sqrt(8)
HEXAPOD = np.vstack([np.zeros((1, 3)), np.eye(3), -np.eye(3)])


def batch(shape, n, seed, width, inset=0.0, rotate=True):
    """Offsets (n M, 3), radii 0.5, body_start from 0, insertion points."""
    rot = rotations(n, seed) if rotate else np.repeat(np.eye(3)[None], n, axis=0)
    offsets = np.einsum("bij,kj->bki", rot, shape).reshape(-1, 3)
    rng = np.random.default_rng(seed + 1)
    insert = rng.uniform(inset, width - inset, size=(n, 2))
    m = len(shape)
    return np.ascontiguousarray(offsets), np.full(n * m, 0.5), np.arange(n + 1) * m, insert


def deposit(container, shape, n, seed, width, inset=0.0, rotate=True, fixed=None,
            fixed_radii=None, insert=None):
    offsets, radii, body_start, points = batch(shape, n, seed, width, inset, rotate)
    if insert is not None:
        points = np.asarray(insert, dtype=float).reshape(-1, 2)
    n_fixed = 0 if fixed is None else len(fixed)
    if n_fixed:
        offsets = np.vstack([fixed, offsets])
        radii = np.concatenate([fixed_radii, radii])
        body_start = body_start + n_fixed
    positions = np.ascontiguousarray(offsets.copy())
    out = run_clusters3d(container, positions, radii, n_fixed, body_start, points, seed,
                         10 ** 5)
    return positions, radii, body_start, out


def check_bed(container, positions, radii, body_start, width):
    """No overlap between bodies, nothing through the floor or walls, every
    body held."""
    n_bodies = len(body_start) - 1
    body = np.full(len(radii), -1)
    for b in range(n_bodies):
        body[body_start[b]:body_start[b + 1]] = b
    periodic = container.periodic
    if periodic:
        tree = cKDTree(np.c_[positions[:, :2], positions[:, 2]], boxsize=[width, width, 1e9])
    else:
        tree = cKDTree(positions)
    for i, j in tree.query_pairs(2 * radii.max()):
        if body[i] == body[j] and body[i] >= 0:
            continue
        d = positions[i] - positions[j]
        if periodic:
            d[:2] -= width * np.round(d[:2] / width)
        assert np.linalg.norm(d) >= (radii[i] + radii[j]) * (1 - 1e-8), (i, j)
    assert np.all(positions[:, 2] >= radii * (1 - 1e-9))
    if not periodic:
        assert np.all(positions[:, :2] >= radii[:, None] * (1 - 1e-9))
        assert np.all(positions[:, :2] <= width - radii[:, None] * (1 - 1e-9))
    else:
        assert np.all((positions[:, :2] >= 0) & (positions[:, :2] < width))
    for b in range(n_bodies):
        rows = np.arange(body_start[b], body_start[b + 1])
        assert cluster_is_stable3d(container, positions, radii, rows, body_start[b]), b


def test_floor_holds_a_body_that_touches_it():
    # as for single spheres, a body that touches the floor is fixed: a tilted
    # dimer or trimer stays as it lands, on its lowest sphere
    box = btr.PeriodicBox(20.0)
    for shape in (DIMER, TRIMER):
        positions, _radii, _, (body_sup, _sup, events) = deposit(box, shape, 1, 4, 20.0)
        assert np.isclose(positions[:, 2].min(), 0.5, rtol=0, atol=1e-12)
        assert positions[:, 2].max() > 0.6
        assert events == 1 and body_sup[0, 0, 1] == codes.FLOOR
        # a flat one lands flat, all spheres on the floor
        positions, _, _, (body_sup, _, _) = deposit(box, shape, 1, 4, 20.0, rotate=False)
        assert np.allclose(positions[:, 2], 0.5, rtol=0, atol=1e-12)
        assert list(body_sup[0, :len(shape), 1]) == [codes.FLOOR] * len(shape)


def test_trimer_on_a_triangle_of_spheres():
    # three touching fixed spheres on the floor, a trimer dropped onto them
    s3 = math.sqrt(3.0)
    fixed = np.array([[5.0, 5.0, 0.5], [6.0, 5.0, 0.5], [5.5, 5.0 + s3 / 2, 0.5]])
    box = btr.PeriodicBox(20.0)
    for seed in range(6):
        positions, radii, body_start, _ = deposit(
            box, TRIMER, 1, seed, 20.0, fixed=fixed, fixed_radii=np.full(3, 0.5),
            insert=[[5.5 + 0.1 * seed, 5.3]])
        check_bed(box, positions, radii, np.r_[0, 1, 2, body_start], 20.0)


def test_flat_trimer_comes_to_rest_on_a_triangle_of_spheres():
    # a horizontal trimer exactly above a triangle of spheres (each sphere
    # above a pocket): it lands with three contacts at once and is held
    s3 = math.sqrt(3.0)
    fixed = np.array([[5.0, 5.0, 0.5], [6.0, 5.0, 0.5], [5.5, 5.0 + s3 / 2, 0.5]])
    positions, radii, body_start, (body_sup, _sup, events) = deposit(
        btr.PeriodicBox(20.0), TRIMER, 1, 0, 20.0, rotate=False, fixed=fixed,
        fixed_radii=np.full(3, 0.5), insert=[[5.5 + 1e-3, 5.0 + s3 / 6]])
    assert events >= 1
    assert np.all(positions[3:, 2] > 0.6)  # on the spheres, not on the floor
    assert set(body_sup[0, :, 1]) <= {0, 1, 2}
    check_bed(btr.PeriodicBox(20.0), positions, radii, np.r_[0, 1, 2, body_start], 20.0)


def test_dimer_in_a_box_corner():
    box = btr.Box(6.0, 6.0)
    for seed in range(5):
        positions, radii, body_start, _ = deposit(box, DIMER, 1, seed, 6.0,
                                                  insert=[[1.0, 1.0]])
        check_bed(box, positions, radii, body_start, 6.0)
    # many dimers into a small box: they fill the corners and the walls hold them
    positions, radii, body_start, _ = deposit(box, DIMER, 60, 3, 6.0, inset=1.0)
    check_bed(box, positions, radii, body_start, 6.0)
    assert np.isclose(positions[:, :2].min(), 0.5) and np.isclose(positions[:, :2].max(), 5.5)


def test_hanging_hook():
    # a fixed sphere high above the floor; an L-shaped cluster whose short arm
    # lands on it comes to hang: one contact, its centre of mass below it
    fixed = np.array([[10.0, 10.0, 20.0]])
    hook = centred([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 0, -1], [2, 0, -2], [2, 0, -3],
                    [2, 0, -4], [2, 0, -5]])
    offsets = hook.copy()
    radii = np.full(9, 0.5)
    positions = np.vstack([fixed, offsets])
    g_offset = -hook[0]  # from the hook sphere to the centre of mass
    insert = np.array([[10.0 + g_offset[0] + 0.2, 10.0]])
    body_sup, _sup, _events = run_clusters3d(btr.PeriodicBox(40.0), positions, radii, 1,
                                           np.array([1, 9]), insert, 1, 10 ** 4)
    assert positions[1:, 2].min() > 5.0  # it did not reach the floor
    contacts = [b for b in body_sup[0, :, 1] if b != codes.NONE]
    assert contacts == [0]
    g = positions[1:].mean(axis=0)
    d = g - positions[0]
    assert math.hypot(d[0], d[1]) <= 1e-9 * np.linalg.norm(d)
    assert d[2] < 0
    assert cluster_is_stable3d(btr.PeriodicBox(40.0), positions, radii, np.arange(1, 9), 1)


def test_dimer_balanced_on_top_of_a_sphere_leaves_by_a_drawn_direction():
    # a vertical dimer exactly above a sphere: its centre of mass is exactly
    # above the contact, so the direction is drawn from the seed
    fixed = np.array([[10.0, 10.0, 0.5]])
    shape = centred([[0, 0, 0], [0, 0, 1]])
    finals = []
    for seed in (1, 2, 3, 1):
        positions, _radii, _body_start, _ = deposit(
            btr.PeriodicBox(20.0), shape, 1, seed, 20.0, rotate=False, fixed=fixed,
            fixed_radii=np.full(1, 0.5), insert=[[10.0, 10.0]])
        assert np.all(positions[1:, 2] <= 0.5 + 1e-12)  # toppled onto the floor
        finals.append(positions[1:].copy())
    assert np.array_equal(finals[0], finals[3])  # same seed: the same bits
    assert not np.array_equal(finals[0], finals[1]) or not np.array_equal(finals[0], finals[2])


@pytest.mark.parametrize("shape", [DIMER, TETRA, HEXAPOD], ids=["dimer", "tetra", "hexapod"])
def test_seed_reproducible_bitwise(shape):
    box = btr.PeriodicBox(16.0)
    a = deposit(box, shape, 150, 7, 16.0)
    b = deposit(box, shape, 150, 7, 16.0)
    assert np.array_equal(a[0], b[0])
    assert np.array_equal(a[3][0], b[3][0]) and np.array_equal(a[3][1], b[3][1])


@pytest.mark.parametrize("shape", [DIMER, TRIMER, TETRA, HEXAPOD],
                         ids=["dimer", "trimer", "tetra", "hexapod"])
def test_beds_are_valid_periodic_and_walled(shape):
    for container, inset in ((btr.PeriodicBox(16.0), 0.0), (btr.Box(16.0, 16.0), 2.0)):
        positions, radii, body_start, (body_sup, sup, _events) = deposit(
            container, shape, 250, 11, 16.0, inset=inset)
        check_bed(container, positions, radii, body_start, 16.0)
        # every body records what holds it
        assert np.all(body_sup[:, 0, 1] != codes.NONE)
        assert sup.shape == (len(radii), 3)


def test_deposit_onto_an_existing_bed():
    box = btr.PeriodicBox(16.0)
    first = deposit(box, TETRA, 100, 5, 16.0)
    positions0, radii0 = first[0], first[1]
    positions, radii, body_start, _ = deposit(box, HEXAPOD, 80, 6, 16.0, fixed=positions0,
                                              fixed_radii=radii0)
    check_bed(box, positions, radii, np.r_[first[2][:-1], body_start], 16.0)


def single_sphere_case(container, radii, seed, width, source=None):
    n = len(radii)
    rng = np.random.default_rng(seed)
    points = rng.uniform(1.0, width - 1.0, size=(n, 2))
    sim = btr.Simulation(container, seed=seed, dim=3)
    engine_seed = sim.seed_sequence(1).generate_state(1, dtype=np.uint64)[0]
    if source is not None:
        points = np.array(source.sample(np.asarray(radii, float), container, rng, 3))
    sim.deposit(n, btr.Explicit(radii), source or btr.InsertionPoints(points),
                record_paths=10 ** 5)
    positions = np.zeros((n, 3))
    out = run_clusters3d(container, positions, np.asarray(radii, float), 0, np.arange(n + 1),
                         points, engine_seed, 10 ** 5)
    grooves = sum(any(e[0] == codes.PATH_GROOVE for e in path) for path in sim.paths.values())
    return sim.packing, positions, out, grooves


@pytest.mark.parametrize("container, source", [
    (btr.PeriodicBox(12.0), None), (btr.Box(12.0), None),
    (btr.OpenFloor(), btr.PointSource(0.0, 0.0))], ids=["periodic", "box", "heap"])
@pytest.mark.parametrize("sizes", ["equal", "0.5-1"])
def test_one_sphere_bodies_give_the_3d_engine_packing(container, source, sizes):
    """Bit for bit, positions and supports (the same keyed draws)."""
    n = 250
    radii = (np.full(n, 0.5) if sizes == "equal"
             else np.random.default_rng(5).uniform(0.5, 1.0, n))
    packing, positions, (body_sup, sup, _), grooves = single_sphere_case(container, radii, 2,
                                                                          12.0, source)
    assert np.array_equal(positions, packing.positions)
    assert grooves > 10  # the hinge (the engine's groove) was exercised
    assert np.array_equal(sup, packing.supports)
    assert np.array_equal(body_sup[:, :, 1], packing.supports)


def turned(shape, count, seed):
    """``count`` copies of ``shape`` (radius 0.5), uniformly turned."""
    return [([0.5] * len(shape), shape @ rot.T) for rot in rotations(count, seed)]


@pytest.mark.parametrize("container, equal, source", [
    (btr.Box(8.0, 8.0), True, None), (btr.Box(8.0, 8.0), False, None),
    (btr.PeriodicBox(12.0), True, None), (btr.PeriodicBox(12.0), False, None),
    (btr.OpenFloor(), True, btr.PointSource(0.0, 0.0)),
    (btr.OpenFloor(), False, btr.PointSource(0.0, 0.0)),
], ids=["box-equal", "box-mixed", "periodic-equal", "periodic-mixed", "heap-equal",
        "heap-mixed"])
def test_singles_in_a_batch_of_clusters_are_the_engine(container, equal, source):
    """Singles, dimers and tetrahedra, singles in ONE deposit: bit for bit
    the three deposits (engine, cluster kernel, engine) with the same engine
    seed (see the 2D test for what must be shared: the extreme radii, the
    size of the hash tables, at most 512 spheres here, and the frame)."""
    rng = np.random.default_rng(7)
    before = np.full(120, 0.5) if equal else rng.uniform(0.5, 0.9, 120)
    after = np.full(120, 0.5) if equal else rng.uniform(0.5, 0.9, 120)
    if not equal:
        before[0] = 0.9
    bodies = turned(DIMER, 20, 3) + turned(TETRA, 15, 4)
    n = len(before) + len(bodies) + len(after)
    points = rng.uniform(1.5, 6.5, (n, 2))
    points[::5] = 4.0  # exactly on top of one another
    one, three = mixed_against_three(container, before, bodies, after, points, seed=3, dim=3,
                                     source=source)
    assert_same_packing(one, three)
    assert btr.validate(one).ok


def test_errors_name_the_cluster():
    offsets, radii, body_start, points = batch(HEXAPOD, 3, 1, 16.0)
    with pytest.raises(DepositionError, match="cluster 0 .first particle 0. did not come"):
        run_clusters3d(btr.PeriodicBox(16.0), offsets.copy(), radii, 0, body_start, points,
                       1, 0)
    with pytest.raises(ConfigurationError):
        run_clusters3d(btr.PeriodicBox(6.0), offsets.copy(), radii, 0, body_start, points,
                       1, 100)
    with pytest.raises(ConfigurationError):
        run_clusters3d(btr.Drum(20.0), offsets.copy(), radii, 0, body_start, points, 1, 100)


def test_through_the_simulation_api():
    # btr.Simulation(..., dim=3).deposit(n, btr.Clumps(shape)) routes to this
    # driver; the packing validates (including btr.validate's cluster
    # stability, which calls cluster_is_stable3d) and reruns bit for bit
    hexapod = btr.Clump(np.full(7, 0.5), HEXAPOD)
    for container in (btr.PeriodicBox(16.0), btr.Box(12.0)):
        sim = btr.Simulation(container, seed=3, dim=3)
        sim.deposit(120, btr.Clumps(hexapod))
        packing = sim.packing
        assert packing.positions.shape == (840, 3)
        assert btr.validate(packing).ok
        assert np.array_equal(btr.rerun(packing).positions, packing.positions)


@pytest.mark.parametrize("container", [btr.PeriodicBox(12.0), btr.Box(12.0)],
                         ids=["periodic", "box"])
@pytest.mark.parametrize("shape", [np.zeros((1, 3)), DIMER, TRIMER, TETRA, HEXAPOD],
                         ids=["single", "dimer", "trimer", "tetra", "hexapod"])
def test_degenerate_lattice_of_insertion_points(container, shape):
    # unrotated bodies dropped on a lattice of spacing one diameter: exact
    # ties everywhere (centres of mass exactly above a sphere, crests,
    # several simultaneous contacts, a sphere touching two of a body)
    grid = np.arange(1.0, 11.01, 1.0)
    points = np.array([[x, y] for x in grid for y in grid])
    n = 300 if len(shape) < 7 else 150
    insert = points[np.arange(n) % len(points)]
    if not container.periodic:
        reach = np.abs(shape).max() + 0.5
        insert = np.clip(insert, reach, 12.0 - reach)
    positions, radii, body_start, _ = deposit(container, shape, n, 1, 12.0, rotate=False,
                                              insert=insert)
    check_bed(container, positions, radii, body_start, 12.0)


@pytest.mark.parametrize("seed", [3000124, 3000167, 3000213])
def test_a_body_wedged_in_a_creep_is_held(seed):
    # stress scan runs (stress/scan_clusters3d.py): in 3000124 a body of four
    # spheres cycled through pivots on four spheres, a hinge and a fall, each
    # lowering its centre of mass by 1e-9..2e-8 (steps set by the contact
    # tolerance), until the 10^5 event limit; now it is held by its contacts
    # within JAM_GAP. 3000167 and 3000213 failed the stability check of a
    # first version that checked with the wide contacts alone (more contacts
    # are also more pivots): a body is held by either set
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "stress" / "scan_clusters3d.py"
    spec = importlib.util.spec_from_file_location("scan_clusters3d", path)
    scan = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(scan)
    scan.one_run(seed)  # deposits and checks the bed (overlaps, walls, every body held)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("case, message", [
    ("starts_from_zero", "body_start must rise from n_fixed"),
    ("empty_body", "at least one row per body"),
    ("short_insert", "one entry position"),
    ("radii", "radii must have shape"),
])
def test_bad_body_arguments_are_refused_before_the_kernel(dim, case, message):
    # the kernels index without bounds checks: a body_start that does not
    # begin at n_fixed once overwrote the fixed rows and crashed the process
    from btr.engine.clusters import run_clusters
    fixed, new = 4, 6
    positions = np.zeros((fixed + new, dim))
    positions[:fixed, 0] = np.arange(fixed) * 2.0 + 1.0
    positions[:fixed, -1] = 1.0
    positions[fixed + 1::2, 0] = 2.0  # bodies of two touching particles
    radii = np.ones(fixed + new)
    body_start = np.array([fixed, fixed + 2, fixed + 4, fixed + new])
    insert = np.full((3, dim - 1), 5.0)
    if case == "starts_from_zero":
        body_start = np.array([0, fixed, fixed + 2, fixed + 4, fixed + new])
        insert = np.full((4, dim - 1), 5.0)
    elif case == "empty_body":
        body_start = np.array([fixed, fixed + 2, fixed + 2, fixed + new])
    elif case == "short_insert":
        insert = insert[:2]
    else:
        radii = radii[:-1]
    box = btr.Box(20.0) if dim == 2 else btr.Box(20.0, 20.0)
    with pytest.raises(ConfigurationError, match=message):
        run_clusters(box, positions, radii, fixed, body_start, insert.reshape(-1) if dim == 2
                     else insert, 1, 1000)
