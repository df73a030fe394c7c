"""btr.validate on packings of rigid clusters: each kind of defect planted
and caught, and random small clusters on random beds validate."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import btr
from btr.backend import codes
from btr.engine.clusters import cluster_is_stable

BOX = btr.Box(10.0)


def packing(positions, radii, bodies, container=BOX):
    positions = np.asarray(positions, dtype=float)
    supports = np.full(positions.shape, codes.NONE, dtype=np.int64)
    return btr.Packing(positions, radii, supports, {"container": container.to_dict()},
                       bodies=bodies)


def test_valid_dimer_on_a_disk_and_the_floor():
    # a fixed disk, then a dimer with one disk on it and one on the floor
    a = np.array([2.0, 0.5])
    b = a + np.array([math.cos(1.0), math.sin(1.0)])
    c = b + np.array([1.0, 0.0])
    c[1] = b[1]
    p = packing([a, b, c], [0.5, 0.5, 0.5], [0, 1, 1])
    report = btr.validate(p)
    # b rests on a, c is in the air to the right: the dimer pivots down
    assert not report.ok and report.counts["unsupported"] == 1
    # now put c on the floor: fixed by the floor
    c = b + np.array([math.sqrt(1 - (b[1] - 0.5) ** 2), 0.5 - b[1]])
    assert btr.validate(packing([a, b, c], [0.5] * 3, [0, 1, 1])).ok


def test_overlap_between_clusters_is_caught():
    p = packing([[1, 0.5], [2, 0.5], [2.9, 0.5], [3.9, 0.5]], [0.5] * 4, [0, 0, 1, 1])
    report = btr.validate(p)
    assert report.counts["overlap"] == 1
    assert report.problems[0]["particles"] == [1, 2]


def test_floating_cluster_is_caught():
    p = packing([[1, 0.5], [2, 0.5], [5, 3.0], [6, 3.0]], [0.5] * 4, [0, 0, 1, 1])
    report = btr.validate(p)
    assert report.counts["unsupported"] == 1
    assert any(problem.get("body") == 1 for problem in report.problems)
    assert not cluster_is_stable(BOX, p.positions, p.radii, [2, 3], 2)


def test_cluster_that_can_pivot_down_is_caught():
    # a horizontal dimer balanced on one disk off its centre of mass
    p = packing([[3.0, 0.5], [3.3, 0.5 + math.sqrt(1 - 0.09)],
                 [4.3, 0.5 + math.sqrt(1 - 0.09)]], [0.5] * 3, [0, 1, 1])
    report = btr.validate(p)
    assert report.counts["unsupported"] == 1
    assert "fall or pivot lowers" in "\n".join(report.lines())


def test_disconnected_cluster_is_caught():
    p = packing([[1, 0.5], [3, 0.5]], [0.5, 0.5], [0, 0])
    report = btr.validate(p)
    assert report.counts["disconnected"] == 1
    assert "not connected" in "\n".join(report.lines())


def test_overlap_inside_a_cluster_is_caught():
    p = packing([[1, 0.5], [1.8, 0.5]], [0.5, 0.5], [0, 0])
    assert btr.validate(p).counts["overlap"] == 1


def test_cluster_through_the_wall_and_below_the_floor():
    p = packing([[0.3, 0.5], [1.3, 0.5], [5, 0.4], [6, 0.4]], [0.5] * 4, [0, 0, 1, 1])
    report = btr.validate(p)
    assert report.counts["through_wall"] == 1 and report.counts["below_floor"] == 2


def test_hanging_cluster_is_valid():
    """A hook hanging from a disk (g directly below it) is stable by the
    kinematic rule, though the cone test of single particles would refuse it."""
    from test_engine_clusters2d import hook, kernel

    radii, offsets = hook()
    w = np.asarray(radii) ** 2
    g = w @ np.asarray(offsets, float) / w.sum()
    positions, all_radii, _, _ = kernel(btr.Box(20.0), [[10.0, 10.0]], [0.5],
                                        [(radii, offsets)], [10.1 + g[0]])
    report = btr.validate(packing(positions, all_radii, [0] + [1] * 6, btr.Box(20.0)))
    # the lone fixed disk P floats (planted as the fixed packing); the hook is fine
    assert report.counts["unsupported"] == 1 and report.problems[-1]["particle"] == 0
    assert report.counts["disconnected"] == 0


def test_deposited_clumps_validate_and_check_cli(tmp_path, capsys):
    from btr.cli import main

    chain = btr.Clump([0.5, 0.5, 0.5], [[0, 0], [1, 0], [2, 0]])
    p = btr.Simulation(btr.Box(12.0), seed=3).deposit(150, btr.Clumps(chain)).packing
    report = btr.validate(p)
    assert report.ok, report.lines()
    path = tmp_path / "c.npz"
    p.save(path)
    assert main(["check", str(path)]) == 0
    assert capsys.readouterr().out.startswith("valid")


def random_cluster(draw_radius, draw_angle, size):
    radii = [draw_radius()]
    centres = [np.zeros(2)]
    for _ in range(size - 1):
        r = draw_radius()
        angle = draw_angle()
        anchor = len(centres) - 1
        d = radii[anchor] + r
        centres.append(centres[anchor] + d * np.array([math.cos(angle), math.sin(angle)]))
        radii.append(r)
    return np.array(radii), np.array(centres)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(0, 120), st.sampled_from(["box", "periodic"]),
       st.integers(1, 12))
def test_random_clusters_on_random_beds_validate(seed, bed, kind, count):
    rng = np.random.default_rng(seed)
    container = btr.Box(14.0) if kind == "box" else btr.PeriodicBox(14.0)
    sim = btr.Simulation(container, seed=seed)
    if bed:
        sim.deposit(bed, btr.Uniform(0.3, 0.7))
    shapes = []
    for _ in range(3):
        radii, centres = random_cluster(lambda: rng.uniform(0.3, 0.7),
                                        lambda: rng.uniform(0, 2 * math.pi),
                                        int(rng.integers(2, 5)))
        try:
            shapes.append(btr.Clump(radii, centres))
        except btr.ConfigurationError:
            continue  # a chain folded onto itself
    if not shapes:
        return
    p = sim.deposit(count, btr.Clumps(shapes)).packing
    report = btr.validate(p)
    assert report.ok, report.lines()
    assert p.n_bodies == bed + count


def test_3d_stability_from_nearby_candidates_is_the_brute_force_decision():
    # bodies of a small 3D powder (fragments of chains, walls and floor),
    # held and lifted or shifted: the check against the spheres near the body
    # decides as the check against every earlier sphere
    from btr.applications.powder import Powder
    from btr.engine.clusters3d import CANDIDATE_GAP, cluster_is_stable3d
    from btr.neighbors import contact_pairs

    powder = Powder(1500, 16.0, dim=3, block=2.5, initial_cluster=3, seed=4).run(1)
    p = powder.simulation.packing
    container = p.container.for_dim(3)
    starts = np.asarray(p.body_starts)
    bodies = np.asarray(p.bodies)
    rng = np.random.default_rng(0)
    decisions = []
    for body in rng.choice(np.flatnonzero(np.diff(starts) > 1), 25, replace=False):
        start, end = int(starts[body]), int(starts[body + 1])
        for shift in (np.zeros(3), np.array([0.0, 0.0, 0.3]), rng.normal(0.0, 0.05, 3)):
            positions = p.positions.copy()
            positions[start:end] += shift
            i, j = contact_pairs(positions, p.radii, container, CANDIDATE_GAP)[:2]
            upper, lower = np.maximum(i, j), np.minimum(i, j)
            near = lower[(upper >= start) & (upper < end) & (lower < start)]
            rows = np.arange(start, end)
            brute = cluster_is_stable3d(container, positions, p.radii, rows, start)
            assert cluster_is_stable3d(container, positions, p.radii, rows, start,
                                       candidates=near) == brute
            decisions.append(brute)
    assert True in decisions and False in decisions  # both outcomes were compared
    assert btr.validate(p).ok and bodies.max() + 1 == starts.size - 1
