"""The :class:`Simulation`: a container, a seed and the particles deposited
so far; each :meth:`Simulation.deposit` call adds a batch (a heap, a layer)."""
import math
import warnings

import numpy as np

from .. import __version__
from .._checks import count
from ..backend import codes
from ..backend.deposit2d import TOL_CONTACT
from ..containers import Container, OpenFloor
from ..errors import ConfigurationError
from ..packing import Packing
from ..sizes import Monodisperse, SizeDistribution, sizes_from_dict
from ..sources import PointSource, Source, UniformRain, source_from_dict
from .engine2d import Engine2D
from .engine3d import Engine3D
from .surface3d import touchable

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


class Simulation:
    """Sequential deposition of disks (2D) or spheres (3D) into a container.

    Args:
        container: where to deposit (default: :class:`~btr.containers.OpenFloor`).
            In 3D a box without a depth is square.
        seed: integer seed; the same seed and the same calls give a bitwise
            identical packing.
        packing: an existing :class:`~btr.packing.Packing` to deposit onto
            (its particles stay where they are; its dimension is used).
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
            self._positions = np.array(packing.positions)
            self._radii = np.array(packing.radii)
            self._supports = np.array(packing.supports)
            # 3D flags are computed on demand: not for a packing only continued
            self._surface = np.array(packing.surface) if dim == 2 else None
        else:
            self._positions = np.zeros((0, dim))
            self._radii = np.zeros(0)
            self._supports = np.zeros((0, dim), dtype=np.int64)
            self._surface = np.zeros(0, dtype=bool)
        self.initial_count = self._radii.shape[0]
        self._probe = None  # smallest radius of the last 3D deposit
        self._steps = []
        #: recorded paths of the last deposit (empty unless it had ``record_paths``):
        #: {particle: [(kind, partner, x, y), ...]} in 2D and
        #: {particle: [(kind, support_a, support_b, x, y, z), ...]} in 3D, with
        #: the ``PATH_*`` kinds of :mod:`btr.backend.codes`
        self.paths = {}

    @property
    def n(self):
        """Number of particles deposited so far (including the initial ones)."""
        return int(self._radii.shape[0])

    @property
    def packing(self):
        """The current :class:`~btr.packing.Packing` (a snapshot)."""
        meta = {
            "btr_version": __version__,
            "dim": self.dim,
            "container": self.container.to_dict(),
            "seed": self.seed,
            "initial_count": self.initial_count,
            "steps": [dict(step) for step in self._steps],
            "tolerance": TOL_CONTACT,
        }
        surface = self._surface
        if surface is None:
            surface = self._surface3d
        return Packing(self._positions, self._radii, self._supports, meta, surface)

    def _surface3d(self):
        """The surface flags of a 3D packing, computed once per state: the
        spheres a sphere of the smallest radius of the last deposit (of all
        spheres, before any) can still touch."""
        if self._surface is None:
            probe = self._probe if self._probe is not None else float(self._radii.min())
            self._surface = touchable(self._positions, self._radii, self.container, probe)
        return self._surface

    def _default_source(self):
        if isinstance(self.container, OpenFloor):
            return PointSource(0.0)
        return UniformRain()

    def _frame_origin(self, source):
        """The horizontal origin of the engine frame for one deposit, ``(d -
        1,)`` (only an open floor has a free one): the source's reference
        point.

        Working relative to the source keeps round-off independent of where
        the user put the heap (a heap of small spheres at x = 10^6 would
        otherwise have contact gaps at the resolution of the coordinates).
        """
        origin = np.zeros(self.dim - 1)
        if isinstance(self.container, OpenFloor):
            origin[0] = float(source.reference_x())
            if self.dim == 3:
                origin[1] = float(source.reference_y())
        return origin

    def deposit(self, n, sizes=None, source=None, progress=False,
                max_events=DEFAULT_MAX_EVENTS, record_paths=0):
        """Deposit ``n`` particles, one after the other.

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

        Returns:
            self, so that calls chain.
        """
        n = count(n, "particle count")
        max_events = count(max_events, "max_events", minimum=1)
        record_paths = count(record_paths, "record_paths")
        self.paths = {}
        sizes = Monodisperse(1.0) if sizes is None else sizes
        source = self._default_source() if source is None else source
        if not isinstance(sizes, SizeDistribution):
            raise ConfigurationError(f"not a size distribution: {sizes!r}")
        if not isinstance(source, Source):
            raise ConfigurationError(f"not a source: {source!r}")
        step_index = len(self._steps)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, step_index, 0]))
        engine_seed = np.random.SeedSequence([self.seed, step_index, 1]).generate_state(
            1, dtype=np.uint64)[0]
        new_radii = np.asarray(sizes.sample(n, rng), dtype=np.float64)
        if new_radii.shape != (n,) or not np.all(np.isfinite(new_radii)) \
                or np.any(new_radii <= 0):
            raise ConfigurationError("the size distribution produced invalid radii")
        if n and (new_radii.min() < MIN_RADIUS or new_radii.max() > MAX_RADIUS):
            raise ConfigurationError(
                f"radii must lie in [{MIN_RADIUS:g}, {MAX_RADIUS:g}] (squared lengths must "
                f"neither underflow nor overflow)")
        # a copy of our own: a source may hand out its stored points (the
        # user's array), and the engine shifts these into its frame in place
        insert_x = np.array(source.sample(new_radii, self.container, rng, self.dim),
                            dtype=np.float64, order="C")
        step = {"n": n, "sizes": sizes.to_dict(), "source": source.to_dict(),
                "max_events": max_events}
        if n == 0:
            self._steps.append(step)
            return self
        radii = np.concatenate([self._radii, new_radii])
        rmax = float(radii.max())
        self.container.check_radius(rmax, self.dim)
        first = self.n
        total = first + n
        origin = self._frame_origin(source)
        if self.dim == 3:
            self._deposit3d(radii, insert_x, first, total, rmax, engine_seed, max_events,
                            progress, record_paths, origin)
            self._steps.append(step)
            return self
        origin = float(origin[0])
        positions = np.zeros((total, 2))
        positions[:first] = self._positions
        positions[:first, 0] -= origin
        insert_x -= origin
        supports = np.full((total, 2), codes.NONE, dtype=np.int64)
        supports[:first] = self._supports
        engine = Engine2D(self.container, positions, radii, supports, first,
                          float(new_radii.min()), rmax, engine_seed)
        engine.record_paths(record_paths)
        self._run(engine, insert_x, first, total, max_events, progress)
        # only the new rows go back to the user's frame: the old ones stay
        # exactly as they were (x - origin + origin may differ by one ulp)
        positions[first:, 0] += origin
        positions[:first] = self._positions
        if record_paths:
            self.paths = {particle: [(kind, partner, x + origin, y)
                                     for kind, partner, x, y in path]
                          for particle, path in engine.paths().items()}
        self._positions = positions
        self._radii = radii
        self._supports = supports
        self._surface = engine.in_surface
        self._steps.append(step)
        self.last_engine = engine
        return self

    def _deposit3d(self, radii, insert_xy, first, total, rmax, engine_seed, max_events,
                   progress, record_paths, origin):
        ratio = rmax / float(radii.min())
        if ratio > APOLLONIAN_RATIO:
            warnings.warn(
                f"radius ratio {ratio:.3g} exceeds the Apollonian ratio 3 + 2*sqrt(3) = "
                f"{APOLLONIAN_RATIO:.3f}: small spheres can pass between three touching "
                f"large ones and reach deep into the packing; the run may be slower",
                ApollonianWarning, stacklevel=3)
        positions = np.zeros((total, 3))
        positions[:first] = self._positions
        positions[:first, :2] -= origin
        insert_xy -= origin  # in place: one array of insertion points, not two
        supports = np.full((total, 3), codes.NONE, dtype=np.int64)
        supports[:first] = self._supports
        engine = Engine3D(self.container, positions, radii, supports, first, rmax,
                          engine_seed)
        engine.record_paths(record_paths)
        self._run(engine, insert_xy, first, total, max_events, progress)
        # as in 2D, only the new rows go back to the user's frame
        positions[first:, :2] += origin
        positions[:first] = self._positions
        if record_paths:
            origin_x, origin_y = (float(value) for value in origin)
            self.paths = {particle: [(kind, a, b, x + origin_x, y + origin_y, z)
                                     for kind, a, b, x, y, z in path]
                          for particle, path in engine.paths().items()}
        self._positions = positions
        self._radii = radii
        self._supports = supports
        # the 3D engine keeps no surface set: the flags are computed when
        # the packing is asked for (see _surface3d)
        self._surface = None
        self._probe = float(radii[first:].min())
        self.last_engine = engine

    @staticmethod
    def _run(engine, insert_x, first, total, max_events, progress):
        if not progress:
            engine.run(insert_x, first, total, max_events)
            return
        from tqdm import tqdm

        chunk = max(1000, (total - first) // 200)
        with tqdm(total=total - first, unit="particle", unit_scale=True,
                  desc="depositing", leave=False) as bar:
            stop = first
            while stop < total:
                stop = min(total, stop + chunk)
                engine.run(insert_x, first, stop, max_events)
                bar.update(stop - bar.n - first)

    @classmethod
    def from_meta(cls, meta, base=None):
        """Repeat the run described by ``meta`` (from :attr:`Packing.meta`).

        Args:
            meta: the metadata of a packing made by btr.
            base: the initial particles (a Packing), if the run had any.
        """
        from ..containers import container_from_dict

        try:
            sim = cls(container_from_dict(meta["container"]), seed=meta["seed"], packing=base,
                      dim=int(meta.get("dim", 2)))
            for step in meta["steps"]:
                sim.deposit(step["n"], sizes_from_dict(step["sizes"]),
                            source_from_dict(step["source"]),
                            max_events=step.get("max_events", DEFAULT_MAX_EVENTS))
        except (KeyError, TypeError, ValueError) as error:
            raise ConfigurationError(f"metadata cannot be replayed ({error})") from None
        return sim


def rerun(packing, progress=False):
    """Regenerate ``packing`` from its metadata; returns the new Packing.

    The first ``initial_count`` particles (those the run started from) are
    taken from ``packing`` itself.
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
    if not 0 <= initial <= packing.n:
        raise ConfigurationError("metadata cannot be replayed (bad initial_count)")
    base = None
    if initial:
        base = Packing(packing.positions[:initial], packing.radii[:initial],
                       packing.supports[:initial], meta, packing.surface[:initial])
    return Simulation.from_meta(meta, base=base).packing
