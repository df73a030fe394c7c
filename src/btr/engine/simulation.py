"""The :class:`Simulation`: a container, a seed and the particles deposited
so far; each operation (:meth:`Simulation.apply`, e.g. a
:meth:`Simulation.deposit` of a batch: a heap, a layer) is recorded so that
:func:`rerun` repeats the run bit for bit."""
import numpy as np

from .. import __version__
from .._checks import count
from ..backend.tolerances import TOL_CONTACT
from ..containers import Container, OpenFloor
from ..errors import ConfigurationError
from ..packing import Packing, body_supports_from_supports
from ..sources import PointSource, UniformRain
from .operations import (APOLLONIAN_RATIO, DEFAULT_MAX_EVENTS, MAX_RADIUS,  # noqa: F401
                         MIN_RADIUS, ApollonianWarning, Deposit, Operation, ParticleState)


class Simulation:
    """Sequential deposition of disks (2D) or spheres (3D) into a container.

    Args:
        container: where to deposit (default: :class:`~btr.containers.OpenFloor`).
            In 3D a box without a depth is square.
        seed: integer seed; the same seed and the same calls give a bitwise
            identical packing.
        packing: an existing :class:`~btr.packing.Packing` to deposit onto
            (its particles and bodies stay where they are; its dimension is
            used). The packings made here keep it as their
            :attr:`~btr.packing.Packing.initial` particles.
        dim: 2 (disks, the default) or 3 (spheres).

    Example:
        >>> import btr
        >>> sim = btr.Simulation(btr.Box(20.0), seed=3)
        >>> sim.deposit(200, btr.Monodisperse(0.5)).packing.n
        200
        >>> btr.validate(sim.packing).ok
        True
    """

    def __init__(self, container=None, seed=0, packing=None, dim=None):
        container = OpenFloor() if container is None else container
        if not isinstance(container, Container):
            raise ConfigurationError(f"not a container: {container!r}")
        if dim is None:
            dim = packing.dim if packing is not None else 2
        if dim not in (2, 3):
            raise ConfigurationError(f"dim must be 2 or 3, got {dim!r}")
        if packing is not None and packing.dim != dim:
            raise ConfigurationError(f"the packing is {packing.dim}D, not {dim}D")
        self.dim = dim
        container = container.for_dim(dim)
        self.container = container
        self.seed = count(seed, "seed")
        self.last_engine = None
        if packing is not None:
            if packing.container.for_dim(dim) != container:
                raise ConfigurationError(
                    f"the packing was made in {packing.container!r}, not {container!r}")
            bodies = body_supports = None  # single particles with derived supports
            if packing.n_bodies != packing.n or not np.array_equal(
                    packing.body_supports,
                    body_supports_from_supports(packing.supports, packing.bodies)):
                bodies = np.array(packing.bodies)
                body_supports = np.array(packing.body_supports)
            self._state = ParticleState(
                np.array(packing.positions), np.array(packing.radii),
                np.array(packing.supports), bodies, body_supports,
                # 3D flags are computed on demand: not for a packing only continued
                np.array(packing.surface) if dim == 2 else None,
                ids=None if packing.stored_ids is None else np.array(packing.stored_ids))
        else:
            self._state = ParticleState.empty(dim)
        self._initial = packing if packing is not None and packing.n else None
        #: number of particles the run started from
        self.initial_count = self._state.n
        self._operations = []
        #: recorded paths of the last deposit (empty unless it had ``record_paths``):
        #: {particle: [(kind, partner, x, y), ...]} in 2D and
        #: {particle: [(kind, support_a, support_b, x, y, z), ...]} in 3D, with
        #: the ``PATH_*`` kinds of :mod:`btr.backend.codes`
        self.paths = {}

    @property
    def n(self):
        """Number of particles deposited so far (including the initial ones)."""
        return self._state.n

    @property
    def state(self):
        """The current :class:`~btr.engine.operations.ParticleState` (for
        operations; do not change its arrays, replace the state)."""
        return self._state

    def replace_state(self, state):
        """Make ``state`` (a :class:`~btr.engine.operations.ParticleState`)
        the current particles; what operations call when they are done."""
        if not isinstance(state, ParticleState):
            raise ConfigurationError(f"not a particle state: {state!r}")
        self._state = state

    @property
    def operations(self):
        """The operations applied so far, each as carried out (a list of
        :class:`~btr.engine.operations.Operation`)."""
        return list(self._operations)

    def seed_sequence(self, stream):
        """The NumPy ``SeedSequence`` of random stream ``stream`` (0: sizes and
        insertion points, 1: the engine) of the next operation:
        ``SeedSequence([seed, operation index, stream])``."""
        return np.random.SeedSequence([self.seed, len(self._operations), stream])

    @property
    def packing(self):
        """The current :class:`~btr.packing.Packing` (a snapshot)."""
        operations = [operation.to_dict() for operation in self._operations]
        meta = {
            "btr_version": __version__,
            "dim": self.dim,
            "container": self.container.to_dict(),
            "seed": self.seed,
            "initial_count": self.initial_count,
            "operations": operations,
            # the deposits in the form of format version 1, for its readers
            "steps": [{key: value for key, value in operation.items() if key != "name"}
                      for operation in operations if operation["name"] == Deposit.name],
            "tolerance": TOL_CONTACT,
        }
        state = self._state
        surface = state.surface
        probe = None
        if surface is None:
            # 3D: computed when first read (a save stores only the probe), and
            # bound to this state: a later operation does not change the snapshot
            probe = self._surface_probe(state)

            def surface():
                return self._surface3d(state)
        return Packing(state.positions, state.radii, state.supports, meta, surface,
                       bodies=state.bodies, body_supports=state.body_supports,
                       initial=self._initial, ids=state.ids, surface_probe=probe)

    @staticmethod
    def _surface_probe(state):
        """The probe of the 3D surface flags: the smallest radius of the last
        deposit (of all spheres, before any)."""
        return state.probe if state.probe is not None else float(state.radii.min())

    def _surface3d(self, state):
        """The surface flags of a 3D state, computed once: the spheres a
        sphere of the smallest radius of the last deposit (of all spheres,
        before any) can still touch."""
        if state.surface is None:
            from .surface3d import touchable  # the coverage kernel, loaded when needed

            state.surface = touchable(state.positions, state.radii, self.container,
                                      self._surface_probe(state))
        return state.surface

    def default_source(self):
        """The source of a deposit given none: a point source at x = 0 (and
        y = 0) on an unbounded floor, uniform rain in a bounded container."""
        if not self.container.bounded:
            return PointSource(0.0)
        return UniformRain()

    def frame_origin(self, source):
        """The horizontal origin of the engine frame for one deposit, ``(d -
        1,)``: on the free axes (neither walled nor periodic, as on an open
        floor) the source's reference point, elsewhere 0.

        Working relative to the source keeps round-off independent of where
        the user put the heap (a heap of small spheres at x = 10^6 would
        otherwise have contact gaps at the resolution of the coordinates).
        """
        origin = np.zeros(self.dim - 1)
        inset = self.container.inset(self.dim)
        periods = self.container.periods(self.dim)
        references = (source.reference_x, source.reference_y)
        for axis in range(self.dim - 1):
            if not inset[axis] and not periods[axis] > 0:
                origin[axis] = float(references[axis]())
        return origin

    def apply(self, operation):
        """Carry out ``operation`` (an :class:`~btr.engine.operations.Operation`)
        and record it; on error the simulation stays as it was.

        Returns:
            self, so that calls chain.
        """
        if not isinstance(operation, Operation):
            raise ConfigurationError(f"not an operation: {operation!r}")
        done = operation.apply(self)
        merged = self._operations[-1].merge(done) if self._operations else None
        if merged is None:
            self._operations.append(done)
        else:
            self._operations[-1] = merged
        return self

    def deposit(self, n, sizes=None, source=None, progress=False,
                max_events=DEFAULT_MAX_EVENTS, record_paths=0, threads=None):
        """Deposit ``n`` particles, one after the other (applies a
        :class:`~btr.engine.operations.Deposit`).

        Args:
            n: number of particles (>= 0).
            sizes: a :class:`~btr.sizes.SizeDistribution` (default radius 1).
            source: a :class:`~btr.sources.Source` (default: point source at
                x = 0 on an open floor, uniform rain in boxes).
            progress: show a progress bar on standard error.
            max_events: bound on the falls and rolls of one particle; a
                particle exceeding it raises :class:`~btr.errors.DepositionError`.
            record_paths: capacity (entries) for recording the path of
                every new particle; read them from :attr:`paths` (0: no
                recording). A path starts where the particle enters (height
                +inf) and has one entry per fall or roll and one for the
                final position: ``2 + events`` entries. If the capacity is
                too small, the deposit raises
                :class:`~btr.errors.DepositionError` at its end and leaves
                the simulation as it was.
            threads: threads of a 2D deposit (the same packing for any
                number; None: ``BTR_THREADS``, else one). See
                :class:`~btr.engine.operations.Deposit`.

        Returns:
            self, so that calls chain.
        """
        return self.apply(Deposit(n, sizes, source, max_events=max_events,
                                  record_paths=record_paths, progress=progress,
                                  threads=threads))

    @classmethod
    def from_meta(cls, meta, base=None, progress=False):
        """Repeat the run described by ``meta`` (from :attr:`Packing.meta`):
        its ``operations``, or for files of format version 1 its ``steps``.

        Args:
            meta: the metadata of a packing made by btr.
            base: the initial particles (a Packing), if the run had any.
            progress: show a progress bar for each deposit.
        """
        from ..containers import container_from_dict

        try:
            sim = cls(container_from_dict(meta["container"]), seed=meta["seed"], packing=base,
                      dim=int(meta.get("dim", 2)))
            if "operations" in meta:
                records = list(meta["operations"])
            else:
                records = [dict(step, name=Deposit.name) for step in meta["steps"]]
            for record in records:
                sim.apply(Operation.from_dict(record, progress=progress))
        except (KeyError, TypeError, ValueError) as error:
            raise ConfigurationError(f"metadata cannot be replayed ({error})") from None
        return sim


def rerun(packing, progress=False):
    """Regenerate ``packing`` from its metadata; returns the new Packing.

    The run starts from the packing's stored initial particles
    (:attr:`Packing.initial <btr.packing.Packing.initial>`); a packing
    without them (a file of format version 1) starts from its first
    ``initial_count`` rows, where such a run left them.
    """
    meta = packing.meta
    try:
        dim = int(meta.get("dim", 2))
    except (TypeError, ValueError):
        dim = None
    if dim != packing.dim:
        raise ConfigurationError(f"metadata cannot be replayed (its dim {meta.get('dim')!r} "
                                 f"is not that of the {packing.dim}D positions)")
    try:
        initial = int(meta.get("initial_count", 0))
    except (TypeError, ValueError):
        raise ConfigurationError("metadata cannot be replayed (bad initial_count)") from None
    base = packing.initial
    if base is not None:
        if base.n != initial:
            raise ConfigurationError(
                f"metadata cannot be replayed (initial_count {initial} but {base.n} "
                f"initial particles)")
    elif not 0 <= initial <= packing.n:
        raise ConfigurationError("metadata cannot be replayed (bad initial_count)")
    elif initial:
        first_rows = slice(0, initial)
        bodies = packing.bodies[first_rows]
        base = Packing(packing.positions[first_rows], packing.radii[first_rows],
                       packing.supports[first_rows], meta, packing.surface[first_rows],
                       bodies=bodies,
                       body_supports=packing.body_supports[:int(bodies[-1]) + 1])
    return Simulation.from_meta(meta, base=base, progress=progress).packing
