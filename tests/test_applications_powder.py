"""The powder: fragmentation of a packing into blocks and connected
fragments, the initial chains, the drop positions, and small runs of the
cycles (validity, seeds, rerun, the per-cycle table)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

import btr
from btr.applications.powder import (Powder, PowderCycle, PowderStart, block_index,
                                     body_batch, chains, fitted_positions, fragment_labels,
                                     random_rotations, strip_fraction)
from btr.backend.tolerances import TOL_CONTACT
from btr.engine.operations import Operation
from btr.errors import ConfigurationError
from btr.neighbors import contact_pairs


@pytest.fixture(scope="module")
def box_packing():
    return btr.Simulation(btr.Box(80.0), seed=5).deposit(1500, btr.Uniform(0.9, 1.1)).packing


def _check_fragments(packing, block, offset):
    labels, blocks = fragment_labels(packing.positions, packing.radii, packing.container,
                                     block, offset)
    n = packing.n
    # blocks partition the particles by the cell of their centre
    cells = np.floor((packing.positions - offset) / block).astype(np.int64)
    for b in np.unique(blocks):
        members = cells[blocks == b]
        assert np.all(members == members[0])
    assert len({tuple(c) for c in cells}) == blocks.max() + 1
    # each fragment lies in one block
    for f in np.unique(labels):
        assert np.unique(blocks[labels == f]).size == 1
    # fragments are the connected components of the in-block contact graph:
    # connected (no fragment splits) and maximal (no in-block contact joins two)
    i, j, *_ = contact_pairs(packing.positions, packing.radii, packing.container, TOL_CONTACT)
    same_block = blocks[i] == blocks[j]
    assert np.all(labels[i[same_block]] == labels[j[same_block]])
    for f in np.unique(labels):
        rows = np.flatnonzero(labels == f)
        inside = np.isin(i, rows) & np.isin(j, rows)
        local = {row: k for k, row in enumerate(rows)}
        graph = coo_matrix((np.ones(inside.sum()), ([local[a] for a in i[inside]],
                                                    [local[b] for b in j[inside]])),
                           shape=(rows.size, rows.size))
        assert connected_components(graph, directed=False)[0] == 1
    # numbered by their first particle
    _, first = np.unique(labels, return_index=True)
    assert np.all(np.diff(first) > 0)
    assert labels.shape == (n,)
    return labels


def test_fragments_are_maximal_connected_parts_of_blocks(box_packing):
    rng = np.random.default_rng(3)
    for block in (6.0, 15.0, 40.0):
        labels = _check_fragments(box_packing, block, rng.uniform(0.0, block, 2))
        assert labels.max() + 1 >= (80.0 / block) ** 2 / 4


def test_a_block_larger_than_the_packing_is_one_fragment_if_connected(box_packing):
    labels, blocks = fragment_labels(box_packing.positions, box_packing.radii,
                                     box_packing.container, 1000.0, np.zeros(2))
    assert np.all(blocks == 0)
    # a dense box rain is connected through its contacts (few rattlers at most)
    assert np.bincount(labels).max() > 0.95 * box_packing.n


@settings(max_examples=25, deadline=None)
@given(st.floats(0.5, 20.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_block_index_is_the_cell_of_the_centre(block, fx, fy):
    rng = np.random.default_rng(0)
    points = rng.uniform(-50, 50, (200, 2))
    offset = np.array([fx, fy]) * block
    index = block_index(points, block, offset)
    cells = np.floor((points - offset) / block).astype(np.int64)
    same = index[:, None] == index[None, :]
    assert np.array_equal(same, np.all(cells[:, None] == cells[None, :], axis=2))


def test_body_batch_offsets_are_from_the_centre_of_mass():
    positions = np.array([[0.0, 0.0], [3.0, 0.0], [10.0, 10.0]])
    radii = np.array([1.0, 2.0, 1.0])
    batch, centre = body_batch(positions, radii, np.array([0, 0, 1]))
    # weights r^2 in 2D: (0 * 1 + 3 * 4) / 5
    assert centre[0] == pytest.approx([12.0 / 5.0, 0.0])
    assert np.allclose(batch.offsets[2], 0.0)
    assert batch.n_bodies == 2 and batch.body.tolist() == [0, 0, 1]
    rotation = random_rotations(2, 2, np.random.default_rng(1))
    turned, _ = body_batch(positions, radii, np.array([0, 0, 1]), rotation)
    gap = np.linalg.norm(turned.offsets[1] - turned.offsets[0])
    assert gap == pytest.approx(3.0)


def test_random_rotations_are_rotations():
    for dim in (2, 3):
        rotation = random_rotations(50, dim, np.random.default_rng(dim))
        eye = np.einsum("kij,kil->kjl", rotation, rotation)
        assert np.allclose(eye, np.eye(dim))
        assert np.allclose(np.linalg.det(rotation), 1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_chains_touch_in_a_row_about_their_centre_of_mass(dim):
    batch = chains(3, 11, btr.Uniform(0.9, 1.1), np.random.default_rng(2), dim)
    assert batch.n_particles == 11 and batch.n_bodies == 4
    assert np.bincount(batch.body).tolist() == [3, 3, 3, 2]
    for b in range(batch.n_bodies):
        rows = np.flatnonzero(batch.body == b)
        offsets, radii = batch.offsets[rows], batch.radii[rows]
        centre = np.sum(offsets * radii[:, None] ** dim, axis=0)
        assert np.allclose(centre, 0.0, atol=1e-12)
        gaps = np.linalg.norm(np.diff(offsets, axis=0), axis=1)
        assert np.allclose(gaps, radii[1:] + radii[:-1], rtol=1e-12)


def test_fitted_positions_keep_every_particle_between_the_walls():
    rng = np.random.default_rng(7)
    batch = chains(5, 500, btr.Uniform(0.9, 1.1), rng, 2)
    x = fitted_positions(batch, [(0.0, 30.0)], rng)
    reach_lo = np.array([np.min(batch.offsets[batch.body == b, 0] - batch.radii[batch.body == b])
                         for b in range(batch.n_bodies)])
    reach_hi = np.array([np.max(batch.offsets[batch.body == b, 0] + batch.radii[batch.body == b])
                         for b in range(batch.n_bodies)])
    assert np.all(x + reach_lo >= 0.0) and np.all(x + reach_hi <= 30.0)
    batch3 = chains(3, 300, btr.Uniform(0.9, 1.1), rng, 3)
    xy = fitted_positions(batch3, [(0.0, 20.0), (0.0, 8.0)], rng)
    assert xy.shape == (100, 2)
    with pytest.raises(ConfigurationError, match="wider than the box"):
        fitted_positions(batch, [(0.0, 5.0)], rng)


def test_bad_configurations_are_one_line_errors():
    with pytest.raises(ConfigurationError, match="smaller than the largest particle"):
        Powder(100, 100.0, block=0.5)
    with pytest.raises(ConfigurationError, match="wider than the box"):
        Powder(100, 100.0, block=50)
    with pytest.raises(ConfigurationError, match="initial cluster"):
        Powder(100, 100.0, block=5, initial_cluster=0)
    with pytest.raises(ConfigurationError, match="depth"):
        Powder(100, 100.0, depth=10.0, block=5)
    with pytest.raises(ConfigurationError):
        Powder(100, 100.0, block=5).run(-1)
    with pytest.raises(ConfigurationError):
        PowderCycle(-1.0)
    with pytest.raises(ConfigurationError):
        PowderStart(10, 0)


def test_operations_round_trip_through_their_records():
    for operation in (PowderStart(100, 3, 0.9, 1.1), PowderCycle(30.0, rotate=False)):
        record = operation.to_dict()
        assert Operation.from_dict(record).to_dict() == record


def test_single_particles_start_as_the_ordinary_rain():
    powder = Powder(400, 40.0, block=5, initial_cluster=1, seed=3).run(0)
    plain = btr.Simulation(btr.Box(40.0), seed=3).deposit(400, btr.Uniform(0.9, 1.1)).packing
    assert np.array_equal(powder.packing.positions, plain.positions)
    row = powder.table[0]
    assert row["cycle"] == 0 and row["n_fragments"] == 400
    assert row["fragment_sizes"] == {"1": 400}
    height = btr.analysis.SurfaceHeight().compute(plain).mean_height
    assert row["mean_height"] == pytest.approx(height)
    assert row["packing_fraction"] == pytest.approx(
        400 * np.pi * np.mean(plain.radii ** 2) / (40.0 * height))
    assert 0.7 < row["packing_fraction"] < 0.9


def test_strip_fraction_in_3d_uses_the_volume():
    packing = btr.Simulation(btr.Box(8.0, 6.0), seed=1, dim=3).deposit(
        100, btr.Monodisperse(0.5)).packing
    phi = strip_fraction(packing, 2.0)
    assert phi == pytest.approx(100 * np.pi / 6.0 / (8.0 * 6.0 * 2.0))


# ---- runs of the cycles (the engine's cluster deposit) ----

def _small(seed=2, **options):
    options = {"initial_cluster": 3, "block": 5.0, **options}
    return Powder(600, 50.0, seed=seed, **options)


@pytest.fixture(scope="module")
def small_run():
    return _small().run(3)


def test_a_small_powder_run_validates_and_keeps_its_particles(small_run):
    packing = small_run.packing
    assert packing.n == 600
    assert btr.validate(packing).ok
    assert len(small_run.table) == 4
    assert [row["cycle"] for row in small_run.table] == [0, 1, 2, 3]
    # every particle keeps its radius: the radii are a permutation of the start's
    start = btr.Simulation(btr.Box(50.0), seed=2)
    start.apply(PowderStart(600, 3))
    assert np.array_equal(np.sort(packing.radii), np.sort(start.packing.radii))
    # the bodies are the last cycle's fragments, in drop order
    assert packing.n_bodies == small_run.table[-1]["n_fragments"]
    sizes = np.bincount(packing.bodies)
    counted = {str(s): int(c) for s, c in zip(*np.unique(sizes, return_counts=True))}
    assert counted == small_run.table[-1]["fragment_sizes"]


def test_the_table_holds_the_papers_measures(small_run):
    for row in small_run.table:
        assert set(row) == {"cycle", "mean_height", "packing_fraction",
                            "packing_fraction_bulk", "n_fragments", "fragment_sizes",
                            "seconds"}
        assert sum(int(s) * c for s, c in row["fragment_sizes"].items()) == 600
        assert 0.0 < row["packing_fraction"] < 0.91
    assert small_run.table[0]["fragment_sizes"] == {"3": 200}
    assert small_run.packing.meta["powder"]["table"] == small_run.table


def test_the_same_seed_gives_the_same_run_and_another_seed_another(small_run):
    again = _small().run(3)
    assert np.array_equal(again.packing.positions, small_run.packing.positions)
    other = _small(seed=9).run(3)
    assert not np.array_equal(other.packing.positions[:50], small_run.packing.positions[:50])
    offsets = [op.offset for op in small_run.simulation.operations[1:]]
    assert not np.array_equal(offsets[0], offsets[1])
    assert np.array_equal(offsets[0], again.simulation.operations[1].offset)
    assert all(np.all((offset >= 0) & (offset < 5.0 * 2.0)) for offset in offsets)


def test_rerun_replays_a_powder_run_bit_for_bit(small_run, tmp_path):
    path = tmp_path / "powder.npz"
    small_run.packing.save(path)
    loaded = btr.load(path)
    replayed = btr.rerun(loaded)
    assert np.array_equal(replayed.positions, loaded.positions)
    assert np.array_equal(replayed.radii, loaded.radii)
    assert np.array_equal(replayed.bodies, loaded.bodies)


def test_the_observer_sees_every_cycle_and_a_run_continues():
    seen = []
    powder = _small(seed=4, initial_cluster=1, rotate=False)
    powder.run(1, observer=lambda record, packing: seen.append((record["cycle"], packing.n)))
    powder.run(1, observer=lambda record, packing: seen.append((record["cycle"], packing.n)))
    assert seen == [(0, 600), (1, 600), (2, 600)]
    assert powder.cycles_done == 2


def test_paper_figures_10_and_11_from_a_small_run(tmp_path):
    from btr.paper.powder import PAPER_FIT, figure10, figure11, paper_heights

    fig10 = figure10(tmp_path / "fig10.png", n=800, width=60.0, block=5.0, cycles=2)
    assert (tmp_path / "fig10.png").stat().st_size > 1000
    assert set(fig10["packing_fraction"]) == {0, 2}
    assert all(count > 0 for count in fig10["surface_particles"].values())
    fig11 = figure11(tmp_path / "fig11.png", n=800, width=60.0, block=5.0, cycles=5)
    assert (tmp_path / "fig11.png").stat().st_size > 1000
    assert len(fig11["heights"]) == 6
    # the paper's fit scales with N / L: the paper's own system gives its numbers
    assert paper_heights(0.0, 6_000_000, 8000.0) == pytest.approx(PAPER_FIT[0] - PAPER_FIT[1])
    assert paper_heights(0.0, 3_000_000, 8000.0) == pytest.approx(
        (PAPER_FIT[0] - PAPER_FIT[1]) / 2)


def test_a_small_3d_powder_run_validates_and_reruns():
    powder = Powder(300, 15.0, dim=3, block=2.5, initial_cluster=3, seed=1).run(2)
    packing = powder.packing
    assert packing.n == 300 and packing.dim == 3
    assert btr.validate(packing).ok
    assert np.array_equal(btr.rerun(packing).positions, packing.positions)
    assert packing.n_bodies == powder.table[-1]["n_fragments"]
    assert all(0.0 < row["packing_fraction"] < 0.75 for row in powder.table)


@pytest.mark.parametrize("block", [2.5, 6.0, 1e4])
def test_the_lean_labels_are_those_of_the_pair_list(box_packing, block):
    # walled containers take the union-find kernel, periodic ones the pair
    # list of contact_pairs; a period far wider than the packing has no seam
    offset = np.array([0.3, 1.7])
    lean, _ = fragment_labels(box_packing.positions, box_packing.radii, box_packing.container,
                              block, offset)
    paired, _ = fragment_labels(box_packing.positions, box_packing.radii,
                                btr.PeriodicBox(400.0), block, offset)
    assert np.array_equal(lean, paired)


def test_a_3d_powder_continued_from_its_file_is_the_run_in_one_go(tmp_path):
    one_go = Powder(300, 15.0, dim=3, block=2.5, seed=4).run(3).packing
    path = tmp_path / "part.npz"
    Powder(300, 15.0, dim=3, block=2.5, seed=4).run(1).packing.save(path)
    continued = Powder.continued(btr.load(path)).run(2).packing
    for name in ("positions", "radii", "supports", "bodies", "body_supports"):
        assert np.array_equal(getattr(one_go, name), getattr(continued, name)), name
    assert one_go.meta["operations"] == continued.meta["operations"]


def test_continued_refuses_a_record_that_does_not_fit(tmp_path):
    packing = Powder(200, 40.0, block=4.0, seed=2).run(1).packing
    meta = dict(packing.meta)
    meta["operations"] = meta["operations"][:1]
    broken = btr.Packing(packing.positions, packing.radii, packing.supports, meta,
                         bodies=packing.bodies, body_supports=packing.body_supports)
    with pytest.raises(ConfigurationError, match="does not match"):
        Powder.continued(broken)
