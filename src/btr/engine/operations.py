"""Operations: the steps a :class:`~btr.engine.simulation.Simulation` records.

Each step of a run is an :class:`Operation` with a name and its parameters;
the metadata of a packing lists them (``meta["operations"]``, each
:meth:`Operation.to_dict`), and :func:`btr.rerun` replays them with
:meth:`Operation.from_dict`. Today there is one, :class:`Deposit`; steps
that move particles (rotate, lift, fragment) are further subclasses, each
registered by its ``name``.

Random streams: operation number ``k`` of a run with seed ``s`` draws from
``SeedSequence([s, k, 0])`` (sizes, insertion points) and ``[s, k, 1]`` (the
engine), given by :meth:`Simulation.seed_sequence
<btr.engine.simulation.Simulation.seed_sequence>`; the same seed and the
same operations give a bitwise identical packing.

Example:
    >>> import btr
    >>> from btr.engine.operations import Deposit, Operation
    >>> sim = btr.Simulation(btr.Box(10.0), seed=1)
    >>> _ = sim.apply(Deposit(20, btr.Monodisperse(0.5)))
    >>> record = sim.packing.meta["operations"][0]
    >>> record["name"], record["n"], record["source"]["kind"]
    ('deposit', 20, 'rain')
    >>> Operation.from_dict(record).to_dict() == record
    True
"""
import abc
import functools
import math
import warnings

import numpy as np

from .._checks import count
from ..backend import codes
from ..errors import ConfigurationError
from ..packing import body_supports_from_supports
from ..sizes import Monodisperse, SizeDistribution, sizes_from_dict
from ..sources import Source, source_from_dict

#: 2D deposits of fewer particles take well under a second: without an
#: explicit ``threads`` they run sequentially
PARALLEL_MIN_PARTICLES = 20_000

#: Rmax / Rmin above which a small sphere passes through the gap between
#: three touching large ones
APOLLONIAN_RATIO = 3.0 + 2.0 * math.sqrt(3.0)


class ApollonianWarning(UserWarning):
    """The radius ratio exceeds the Apollonian ratio (3D): the run may be slower."""


#: default bound on the events (falls and rolls) of one particle
DEFAULT_MAX_EVENTS = 1_000_000
#: radii outside this range would make squared lengths under- or overflow
MIN_RADIUS = 1e-100
MAX_RADIUS = 1e100


class ParticleState:
    """The particles of a simulation between two operations.

    An operation never changes a state in place: it builds a new one and
    hands it to :meth:`Simulation.replace_state
    <btr.engine.simulation.Simulation.replace_state>`, so a packing taken
    before keeps its arrays.

    Attributes:
        positions: ``(N, d)`` float64 centres, in body order.
        radii: ``(N,)`` float64.
        supports: ``(N, d)`` int64 per-particle supports.
        bodies: ``(N,)`` int64 body of each particle (as
            :attr:`btr.packing.Packing.bodies`), or None: every particle its
            own body (nothing to store while all bodies are single).
        body_supports: ``(B, d, 2)`` int64 (as
            :attr:`btr.packing.Packing.body_supports`), or None (only with
            ``bodies`` None): derived from ``supports`` when needed.
        surface: ``(N,)`` bool, or None where it is computed on demand (3D).
        probe: the smallest radius of the last 3D deposit (the probe of the
            3D surface flags), or None.
        ids: ``(N,)`` int64 identity of each particle, kept by operations
            that reorder the particles (the drum), or None: the row index.
    """

    def __init__(self, positions, radii, supports, bodies, body_supports, surface=None,
                 probe=None, ids=None):
        self.positions = positions
        self.radii = radii
        self.supports = supports
        self.bodies = bodies
        self.body_supports = body_supports
        self.surface = surface
        self.probe = probe
        self.ids = ids

    @classmethod
    def empty(cls, dim):
        """No particles, in ``dim`` dimensions."""
        return cls(np.zeros((0, dim)), np.zeros(0), np.zeros((0, dim), dtype=np.int64),
                   None, None, np.zeros(0, dtype=bool))

    @property
    def n(self):
        """Number of particles."""
        return int(self.radii.shape[0])

    @property
    def n_bodies(self):
        """Number of bodies."""
        return self.n if self.bodies is None else int(self.body_supports.shape[0])


#: operation classes by name (each subclass with a ``name`` registers here)
OPERATIONS = {}
#: the modules that define the operations of the applications, by name: a
#: replay imports the module when it meets the name (``import btr`` loads
#: no application)
OPERATION_MODULES = {
    "drum_rotation": "btr.applications.drum",
    "powder_start": "btr.applications.powder",
    "powder_cycle": "btr.applications.powder",
}


def operation_class(name):
    """The :class:`Operation` subclass recorded as ``name``, importing the
    module that defines it when needed; None for an unknown name."""
    if name not in OPERATIONS and isinstance(name, str) and name in OPERATION_MODULES:
        import importlib

        importlib.import_module(OPERATION_MODULES[name])
    return OPERATIONS.get(name)


class Operation(abc.ABC):
    """One recorded step of a simulation.

    Subclasses set ``name`` (the key in files), implement :meth:`to_dict`,
    :meth:`_from_parameters` and :meth:`apply`.
    """

    name = ""
    #: the run-time options (not recorded) that :meth:`from_dict` passes on
    runtime_options = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.name:
            OPERATIONS[cls.name] = cls

    @abc.abstractmethod
    def to_dict(self):
        """JSON-ready description: ``{"name": ..., parameters...}`` (inverse of
        :meth:`from_dict`)."""

    @classmethod
    def from_dict(cls, data, **options):
        """The operation described by ``data`` (from :meth:`to_dict`).

        Args:
            data: a mapping with ``name`` and the operation's parameters.
            **options: run-time options that are not recorded; those the
                operation does not take (not in its ``runtime_options``)
                are ignored, so a replay can offer ``progress`` to all.

        Raises:
            ConfigurationError: not a mapping, an unknown name, a name of
                another kind of operation than ``cls``, or bad parameters.
        """
        if not isinstance(data, dict):
            raise ConfigurationError("operation description must be a mapping")
        target = operation_class(data.get("name"))
        if target is None:
            raise ConfigurationError(f"unknown operation {data.get('name')!r}")
        if not issubclass(target, cls):
            raise ConfigurationError(f"operation {target.name!r} is not a {cls.__name__}")
        options = {key: value for key, value in options.items()
                   if key in target.runtime_options}
        try:
            return target._from_parameters(data, **options)
        except KeyError as missing:
            raise ConfigurationError(f"operation {target.name!r} lacks {missing}") from None

    @classmethod
    @abc.abstractmethod
    def _from_parameters(cls, data, **options):
        """The operation from the parameters of ``data`` (a mapping with its
        ``name``); KeyError for a missing one."""

    @abc.abstractmethod
    def apply(self, simulation):
        """Carry the operation out on ``simulation`` (through
        :meth:`~btr.engine.simulation.Simulation.replace_state`).

        Returns:
            The operation as carried out, every default resolved: what the
            metadata records and a rerun replays. On error the simulation is
            left as it was.
        """

    def merge(self, later):
        """One operation equivalent to this one followed by ``later`` (both
        as carried out), or None if they do not merge (the default). A
        simulation records the merged operation instead of both: many
        steps of a drum make one record."""
        return None

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items() if k != "name")
        return f"{type(self).__name__}({args})"


class Deposit(Operation):
    """Deposit ``n`` particles, one after the other (a heap, a layer).

    Args:
        n: number of bodies (>= 0): single particles, or rigid clusters
            when ``sizes`` makes bodies of several particles (a
            :class:`~btr.clumps.Clumps` or :class:`~btr.clumps.ExplicitBodies`;
            they go to :func:`btr.engine.clusters.deposit_bodies`).
        sizes: a :class:`~btr.sizes.SizeDistribution` (default radius 1).
        source: a :class:`~btr.sources.Source`; None: the simulation's
            default (a point source at x = 0 on an unbounded floor, uniform
            rain in a bounded container), resolved when applied.
        max_events: bound on the falls and rolls of one particle; a particle
            exceeding it raises :class:`~btr.errors.DepositionError`.
        record_paths: capacity for recording the paths of the new particles
            (not recorded in the metadata; see
            :meth:`Simulation.deposit <btr.engine.simulation.Simulation.deposit>`).
        progress: show a progress bar on standard error (not recorded).
        chunks: a :class:`btr.checkpoint.Chunks` (not recorded), or None: run
            in chunks of particles, calling its ``done(...)`` after each
            (checkpoints) and, with its ``resume``, start from the
            particles of an interrupted run of the same deposit. The result
            is bitwise that of a run in one piece.
        threads: threads of a 2D deposit of single disks (not recorded: the
            packing is the same bits for any number); None: ``BTR_THREADS``,
            else one (:func:`btr.backend.jit.default_threads`).
    """

    name = "deposit"
    runtime_options = ("progress", "record_paths", "chunks", "threads")

    def __init__(self, n, sizes=None, source=None, max_events=DEFAULT_MAX_EVENTS,
                 record_paths=0, progress=False, chunks=None, threads=None):
        self.threads = None if threads is None else count(threads, "threads", minimum=1)
        self.n = count(n, "particle count")
        self.chunks = chunks
        self.max_events = count(max_events, "max_events", minimum=1)
        self.record_paths = count(record_paths, "record_paths")
        self.progress = bool(progress)
        self.sizes = Monodisperse(1.0) if sizes is None else sizes
        self.source = source
        if not isinstance(self.sizes, SizeDistribution):
            raise ConfigurationError(f"not a size distribution: {self.sizes!r}")
        if source is not None and not isinstance(source, Source):
            raise ConfigurationError(f"not a source: {source!r}")

    def to_dict(self):
        return {"name": self.name, "n": self.n, "sizes": self.sizes.to_dict(),
                "source": None if self.source is None else self.source.to_dict(),
                "max_events": self.max_events}

    @classmethod
    def _from_parameters(cls, data, **options):
        source = data.get("source")
        return cls(data["n"], sizes_from_dict(data["sizes"]),
                   None if source is None else source_from_dict(source),
                   max_events=data.get("max_events", DEFAULT_MAX_EVENTS), **options)

    def apply(self, simulation):
        simulation.paths = {}
        source = simulation.default_source() if self.source is None else self.source
        dim = simulation.dim
        # a law that depends on the dimension is recorded as drawn
        sizes = self.sizes.for_dim(dim)
        done = Deposit(self.n, sizes, source, self.max_events)
        container = simulation.container
        state = simulation.state
        rng = np.random.default_rng(simulation.seed_sequence(0))
        engine_seed = simulation.seed_sequence(1).generate_state(1, dtype=np.uint64)[0]
        batch = sizes.sample_bodies(self.n, rng, dim)
        new_radii = batch.radii
        if batch.n_bodies != self.n:
            raise ConfigurationError("the size distribution produced invalid radii")
        if not np.all(np.isfinite(new_radii)) or np.any(new_radii <= 0):
            raise ConfigurationError("the size distribution produced invalid radii")
        n = self.n
        if n and (new_radii.min() < MIN_RADIUS or new_radii.max() > MAX_RADIUS):
            raise ConfigurationError(
                f"radii must lie in [{MIN_RADIUS:g}, {MAX_RADIUS:g}] (squared lengths must "
                f"neither underflow nor overflow)")
        if self.chunks is not None and (self.record_paths or not batch.all_single):
            raise ConfigurationError("checkpoints are not available for clusters or "
                                     "recorded paths")
        if not batch.all_single:
            # rigid clusters: their own kernels (btr.engine.clusters)
            if self.record_paths:
                raise ConfigurationError("paths are not recorded for clusters")
            if not np.all(np.isfinite(batch.offsets)):
                raise ConfigurationError("the bodies' offsets must be finite")
            if batch.dim != dim:
                raise ConfigurationError(
                    f"the bodies are {batch.dim}D, the simulation is {dim}D")
            from .clusters import deposit_bodies

            simulation.replace_state(deposit_bodies(
                simulation, state, batch, source, rng, engine_seed, self.max_events,
                self.progress))
            simulation.last_engine = None
            return done
        # the insertion points, in chunks where the source draws them one
        # particle after the other (the same numbers as all at once: 8 bytes
        # a particle less for the large runs)
        insertions = _insertion_chunks(source, new_radii, container, rng, dim)
        insert_x = next(insertions, None)  # the first chunk: its errors come first
        if n == 0:
            return done
        # all radii: the new ones themselves when the state is empty (a copy
        # of 8 bytes a particle less for the large runs)
        radii = np.concatenate([state.radii, new_radii]) if state.n else new_radii
        rmax = float(radii.max())
        container.check_radius(rmax, dim)
        first = state.n
        total = first + n
        origin = simulation.frame_origin(source)
        if self.chunks is not None:
            self.chunks.begin(simulation, done.to_dict(), origin)
        run = _deposit3d if dim == 3 else _deposit2d
        positions, supports, surface, probe, engine, paths = run(
            simulation, state, radii, new_radii, _chain(insert_x, insertions), first, total,
            rmax, engine_seed, self.max_events, self.progress, self.record_paths, origin,
            self.chunks, **({"threads": self.threads} if dim == 2 else {}))
        bodies = body_supports = None  # single particles: nothing to store
        if state.bodies is not None:
            bodies = np.concatenate([state.bodies, state.n_bodies + batch.body])
            body_supports = np.concatenate(
                [state.body_supports,
                 body_supports_from_supports(supports, bodies, start=first)])
        ids = None  # the row index, unless an operation reordered the particles
        if state.ids is not None:
            ids = np.concatenate([state.ids, int(state.ids.max(initial=-1)) + 1
                                  + np.arange(n, dtype=np.int64)])
        simulation.replace_state(ParticleState(positions, radii, supports, bodies,
                                               body_supports, surface, probe, ids=ids))
        simulation.paths = paths
        simulation.last_engine = engine
        return done


def _deposit2d(simulation, state, radii, new_radii, insert_x, first, total, rmax,
               engine_seed, max_events, progress, record_paths, origin, chunks=None,
               threads=None):
    origin = float(origin[0])
    positions = np.zeros((total, 2))
    positions[:first] = state.positions
    positions[:first, 0] -= origin
    supports = np.full((total, 2), codes.NONE, dtype=np.int64)
    supports[:first] = state.supports
    from .engine2d import Engine2D  # the 2D kernels only for 2D runs

    fixed = _resumed_rows(chunks, positions, supports, first, total)
    engine = Engine2D(simulation.container, positions, radii, supports, fixed,
                      float(new_radii.min()), rmax, engine_seed)
    engine.record_paths(record_paths)
    run = engine.run
    if threads is None:  # BTR_THREADS, for deposits where it can matter; else one
        from ..backend.jit import default_threads

        threads = default_threads() if total - first >= PARALLEL_MIN_PARTICLES else 1
    if threads > 1:  # the same bits, in parallel
        run = functools.partial(engine.run_threads, threads=threads)
    _run(engine, insert_x, first, total, max_events, progress, origin, chunks, run)
    # only the new rows go back to the user's frame: the old ones stay
    # exactly as they were (x - origin + origin may differ by one ulp)
    positions[first:, 0] += origin
    positions[:first] = state.positions
    paths = {}
    if record_paths:
        paths = {particle: [(kind, partner, x + origin, y) for kind, partner, x, y in path]
                 for particle, path in engine.recorded_paths().items()}
    return positions, supports, engine.in_surface, state.probe, engine, paths


def _deposit3d(simulation, state, radii, new_radii, insert_xy, first, total, rmax,
               engine_seed, max_events, progress, record_paths, origin, chunks=None):
    ratio = rmax / float(radii.min())
    if ratio > APOLLONIAN_RATIO:
        # user -> Simulation.deposit -> Simulation.apply -> Deposit.apply -> here
        warnings.warn(
            f"radius ratio {ratio:.3g} exceeds the Apollonian ratio 3 + 2*sqrt(3) = "
            f"{APOLLONIAN_RATIO:.3f}: small spheres can pass between three touching "
            f"large ones and reach deep into the packing; the run may be slower",
            ApollonianWarning, stacklevel=5)
    positions = np.zeros((total, 3))
    positions[:first] = state.positions
    positions[:first, :2] -= origin
    supports = np.full((total, 3), codes.NONE, dtype=np.int64)
    supports[:first] = state.supports
    from .engine3d import Engine3D  # the 3D kernels only for 3D runs

    fixed = _resumed_rows(chunks, positions, supports, first, total)
    engine = Engine3D(simulation.container, positions, radii, supports, fixed, rmax,
                      engine_seed)
    engine.record_paths(record_paths)
    _run(engine, insert_xy, first, total, max_events, progress, origin, chunks)
    # as in 2D, only the new rows go back to the user's frame
    positions[first:, :2] += origin
    positions[:first] = state.positions
    paths = {}
    if record_paths:
        origin_x, origin_y = (float(value) for value in origin)
        paths = {particle: [(kind, a, b, x + origin_x, y + origin_y, z)
                            for kind, a, b, x, y, z in path]
                 for particle, path in engine.recorded_paths().items()}
    # the 3D engine keeps no surface set: the flags are computed when the
    # packing is asked for, with the smallest radius of this deposit
    return positions, supports, None, float(new_radii.min()), engine, paths


#: insertion points drawn at once by a source that draws them in order
INSERTION_CHUNK = 1 << 20


def _insertion_chunks(source, new_radii, container, rng, dim):
    """The insertion points of ``new_radii`` as ``(start, points)``: points
    of rows ``start..start+len-1`` of the deposit, in chunks of
    :data:`INSERTION_CHUNK` for sources that draw point after point
    (``draws_in_order``), else all at once. Each chunk is a float64 array of
    our own: a source may hand out its stored points (the user's array),
    and the engine shifts them into its frame in place."""
    n = new_radii.shape[0]
    chunk = INSERTION_CHUNK if getattr(source, "draws_in_order", False) else max(n, 1)
    for start in range(0, max(n, 1), chunk):
        stop = min(n, start + chunk)
        yield start, np.array(source.sample(new_radii[start:stop], container, rng, dim),
                              dtype=np.float64, order="C")


def _chain(first, rest):
    if first is not None:
        yield first
    yield from rest


def _resumed_rows(chunks, positions, supports, first, total):
    """Copy the rows an interrupted run of this deposit had fixed (engine
    frame) into ``positions`` and ``supports``; the number of fixed rows."""
    if chunks is None or chunks.resume is None:
        return first
    done_positions, done_supports = chunks.resume
    fixed = first + done_positions.shape[0]
    if done_positions.shape != (fixed - first, positions.shape[1]) \
            or done_supports.shape != done_positions.shape or fixed > total:
        raise ConfigurationError("the checkpoint's particles do not fit this deposit")
    positions[first:fixed] = done_positions
    supports[first:fixed] = done_supports
    return fixed


def _run(engine, insertions, first, total, max_events, progress, origin, chunks=None,
         run=None):
    """Run ``engine`` over the new particles ``first..total-1`` (those it has
    not fixed yet: a resumed deposit starts after its checkpoint's rows),
    whose insertion points come in chunks ``(start, points)`` (user frame;
    shifted by ``origin`` into the engine's, in place). With ``chunks`` (a
    :class:`btr.checkpoint.Chunks`), the kernel stops after each of its
    chunks of particles to let it write a checkpoint. ``run`` runs the
    kernel (default ``engine.run``; the parallel 2D deposit is another)."""
    run = engine.run if run is None else run
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total - first, initial=engine.n_fixed - first, unit="particle",
                   unit_scale=True, desc="depositing", leave=False)
    try:
        for start, points in insertions:
            points -= origin  # in place: one array of insertion points, not two
            offset = first + start
            stop = offset + points.shape[0]
            if stop > engine.n_fixed:
                _run_chunk(engine, run, points, offset, stop, max_events, bar, chunks, first,
                           total)
    finally:
        if bar is not None:
            bar.close()


def _run_chunk(engine, run, insert_x, offset, end, max_events, bar, chunks, first, total):
    """Particles ``engine.n_fixed..end-1``, entering at ``insert_x[n - offset]``."""
    if bar is None and chunks is None:
        run(insert_x, offset, end, max_events)
        return
    step = max(1000, (total - first) // 200)
    stop = engine.n_fixed
    while stop < end:
        done = stop
        stop = min(end, stop + (chunks.size() if chunks is not None else step))
        # a restart of the kernel at a particle changes nothing (its draws
        # are keyed on the particle), so chunks give the same rows
        run(insert_x, offset, stop, max_events)
        if bar is not None:
            bar.update(stop - done)
        if chunks is not None and stop < total:
            chunks.done(engine, first, stop)
