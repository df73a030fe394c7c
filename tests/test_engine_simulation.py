"""Simulation as a sequence of recorded operations: Deposit, the registry,
the random streams, bodies of new particles, replay."""
import numpy as np
import pytest

import btr
from btr.backend.tolerances import TOL_CONTACT
from btr.engine.operations import OPERATIONS, Deposit, Operation, ParticleState


def test_deposit_is_recorded_as_an_operation_with_its_defaults_resolved():
    sim = btr.Simulation(btr.Box(12.0), seed=4).deposit(30, btr.Uniform(0.4, 0.6))
    meta = sim.packing.meta
    assert meta["operations"] == [{"name": "deposit", "n": 30,
                                   "sizes": {"kind": "uniform", "rmin": 0.4, "rmax": 0.6},
                                   "source": {"kind": "rain", "span": None},
                                   "max_events": 1_000_000}]
    assert meta["steps"] == [{k: v for k, v in meta["operations"][0].items() if k != "name"}]
    assert meta["tolerance"] == TOL_CONTACT
    open_floor = btr.Simulation(btr.OpenFloor(), seed=4).deposit(3)
    assert open_floor.packing.meta["operations"][0]["source"] == {"kind": "point", "x": 0.0}


@pytest.mark.parametrize("dim", [2, 3])
def test_apply_deposit_is_bitwise_the_deposit_call(dim):
    container = btr.PeriodicBox(12.0)
    one = btr.Simulation(container, seed=9, dim=dim).deposit(80, btr.EqualMassPerRadius(0.5, 1))
    two = btr.Simulation(container, seed=9, dim=dim).apply(
        Deposit(80, btr.EqualMassPerRadius(0.5, 1)))
    assert np.array_equal(one.packing.positions, two.packing.positions)
    assert np.array_equal(one.packing.supports, two.packing.supports)


def test_the_random_streams_are_seed_operation_index_and_stream():
    sim = btr.Simulation(btr.Box(10.0), seed=11)
    sim.deposit(0)
    sequence = sim.seed_sequence(1)
    assert sequence.generate_state(2).tolist() \
        == np.random.SeedSequence([11, 1, 1]).generate_state(2).tolist()
    # the radii of the second deposit come from stream [seed, 1, 0]
    sim.deposit(5, btr.Uniform(0.3, 0.5), btr.PointSource(5.0))
    expected = btr.Uniform(0.3, 0.5).sample(5, np.random.default_rng(
        np.random.SeedSequence([11, 1, 0])))
    assert np.array_equal(sim.packing.radii, expected)


def test_the_registry_refuses_unknown_and_malformed_operations():
    assert OPERATIONS["deposit"] is Deposit
    with pytest.raises(btr.ConfigurationError, match="unknown operation 'spin'"):
        Operation.from_dict({"name": "spin"})
    with pytest.raises(btr.ConfigurationError, match="lacks 'sizes'"):
        Operation.from_dict({"name": "deposit", "n": 3})
    with pytest.raises(btr.ConfigurationError, match="mapping"):
        Operation.from_dict([("name", "deposit")])
    with pytest.raises(btr.ConfigurationError, match="particle count"):
        Deposit(-1)
    with pytest.raises(btr.ConfigurationError, match="not an operation"):
        btr.Simulation().apply({"name": "deposit"})


class _Lift(Operation):
    """A test operation: lift every particle by ``dz`` (no randomness)."""

    name = "test-lift"

    def __init__(self, dz):
        self.dz = float(dz)

    def to_dict(self):
        return {"name": self.name, "dz": self.dz}

    @classmethod
    def _from_parameters(cls, data, **options):
        return cls(data["dz"])

    def apply(self, simulation):
        state = simulation.state
        positions = np.array(state.positions)
        positions[:, -1] += self.dz
        simulation.replace_state(ParticleState(positions, state.radii, state.supports,
                                               state.bodies, state.body_supports,
                                               state.surface, state.probe))
        return self


def test_a_new_operation_registers_by_name_and_is_replayed_in_order():
    try:
        sim = btr.Simulation(btr.Box(10.0), seed=3)
        sim.deposit(20, btr.Monodisperse(0.5))
        before = sim.packing
        sim.apply(_Lift(2.0)).deposit(10, btr.Uniform(0.3, 0.5))
        packing = sim.packing
        assert [op["name"] for op in packing.meta["operations"]] == \
            ["deposit", "test-lift", "deposit"]
        # the snapshot taken before is not moved by the later operation
        assert np.array_equal(before.positions[:, 1] + 2.0, packing.positions[:20, 1])
        again = btr.rerun(packing)
        assert np.array_equal(again.positions, packing.positions)
        # the lift took an operation index: the last deposit drew from [3, 2, 0]
        radii = btr.Uniform(0.3, 0.5).sample(10, np.random.default_rng(
            np.random.SeedSequence([3, 2, 0])))
        assert np.array_equal(packing.radii[20:], radii)
    finally:
        del OPERATIONS["test-lift"]


def test_new_particles_are_new_bodies_after_the_initial_ones():
    bed = btr.Simulation(btr.Box(10.0), seed=1).deposit(15, btr.Monodisperse(0.5)).packing
    top = btr.Simulation(btr.Box(10.0), seed=2, packing=bed).deposit(
        10, btr.Monodisperse(0.5)).packing
    assert np.array_equal(top.bodies, np.arange(25))
    assert np.array_equal(top.body_supports[:15], bed.body_supports)
    from btr.packing import body_supports_from_supports

    assert np.array_equal(top.body_supports, body_supports_from_supports(top.supports,
                                                                         top.bodies))
    assert top.initial is bed and top.meta["initial_count"] == 15


def test_bodies_of_several_particles_are_deposited_as_clusters():
    class Dimers(btr.Monodisperse):
        def sample_bodies(self, n, rng, dim=2):
            offsets = np.zeros((2 * n, dim))
            offsets[1::2, 0] = 2.0 * self.radius
            return btr.BodyBatch(np.full(2 * n, self.radius), offsets,
                                 np.repeat(np.arange(n), 2))

    sim = btr.Simulation(btr.Box(10.0), seed=1)
    # the dimers' offsets are relative to their first disk, not to their
    # centre of mass: the engine takes them as given (rigid shapes)
    packing = sim.deposit(3, Dimers(0.5)).packing
    assert packing.n == 6 and packing.n_bodies == 3
    assert btr.validate(packing).ok


def test_body_batches():
    batch = btr.Monodisperse(0.5).sample_bodies(4, np.random.default_rng(0), dim=3)
    assert (batch.n_bodies, batch.n_particles, batch.dim, batch.all_single) == (4, 4, 3, True)
    assert np.array_equal(batch.offsets, np.zeros((4, 3)))
    with pytest.raises(btr.ConfigurationError, match="steps of 0 or 1"):
        btr.BodyBatch(np.ones(2), np.zeros((2, 2)), [0, 2])
    with pytest.raises(btr.ConfigurationError, match="offsets"):
        btr.BodyBatch(np.ones(2), np.zeros((3, 2)), [0, 1])


def test_a_3d_snapshot_keeps_its_surface_after_further_deposits():
    sim = btr.Simulation(btr.PeriodicBox(6.0), seed=2, dim=3).deposit(60, btr.Monodisperse(0.5))
    first = sim.packing
    expected = btr.Simulation(btr.PeriodicBox(6.0), seed=2, dim=3).deposit(
        60, btr.Monodisperse(0.5)).packing.surface
    sim.deposit(40, btr.Monodisperse(0.5))
    assert np.array_equal(first.surface, expected)
    assert sim.packing.surface.shape == (100,)
