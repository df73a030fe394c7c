"""Checkpoints: the state of a long run, written now and then, to finish it
after the process was killed (``btr ... --checkpoint FILE``, ``btr resume``).

A checkpoint is a packing file (:mod:`btr.packing`) with a ``checkpoint``
entry in its metadata (:data:`CHECKPOINT_FORMAT`, version
:data:`CHECKPOINT_VERSION`):

* between operations (a drum between two steps, the powder between two
  cycles) its arrays are the state of the simulation and its metadata the
  operations carried out, as in any packing that btr writes;
* inside a deposit (:class:`Chunks`) its rows are those of the simulation
  before the deposit followed by the particles of the deposit fixed so far,
  and ``checkpoint["deposit"]`` holds the deposit as carried out (its
  source resolved), ``done`` of ``n`` particles fixed. The deposit's rows
  are in the engine frame, shifted by ``-frame_origin`` (0 except on an
  open floor with the source away from the origin), so that the continued
  run computes with exactly the numbers of a run in one piece; their 3D
  surface flags are not computed (all False).

The continued run (:func:`resume`) gives bitwise the positions, radii,
supports, bodies, surface flags and ids of the run in one piece: a deposit's
sizes and insertion points are drawn at once for all its particles from the
operation's seeded generator (so they are drawn again and the fixed ones
skipped), and the kernels' tie-breaks are keyed on (seed, particle), so an
engine rebuilt from the fixed particles continues as the first one would.
Counters of events are not kept (nothing in a packing's metadata holds
them).

``checkpoint["application"]`` is free for the caller (the command line
stores its command and output paths there).

Example:
    >>> import os, tempfile
    >>> import btr
    >>> from btr.checkpoint import Chunks, resume
    >>> from btr.engine.operations import Deposit
    >>> path = os.path.join(tempfile.mkdtemp(), "run.ckpt.npz")
    >>> sim = btr.Simulation(btr.Box(20.0), seed=4)
    >>> _ = sim.apply(Deposit(400, btr.Monodisperse(0.5), chunks=Chunks(path, every=0.0)))
    >>> again = resume(path)  # the last checkpoint, written before the last chunk
    >>> bool((again.packing.positions == sim.packing.positions).all())
    True
"""
import time

import numpy as np

from .errors import ConfigurationError, PackingFileError
from .packing import Packing, body_supports_from_supports, load

CHECKPOINT_FORMAT = "btr-checkpoint"
CHECKPOINT_VERSION = 1
#: a chunk takes about this long (seconds), at most the checkpoint interval
CHUNK_SECONDS = 1.0
#: the shortest chunk aimed at (seconds; ``every = 0`` writes after each)
MIN_CHUNK_SECONDS = 0.005
#: bounds on the particles of one chunk
MIN_CHUNK, MAX_CHUNK, FIRST_CHUNK = 16, 1 << 22, 256


class Chunks:
    """Run a deposit in chunks and write a checkpoint to ``path`` after a
    chunk when ``every`` seconds have passed since the last one (the
    ``chunks`` option of :class:`~btr.engine.operations.Deposit`).

    Chunks are sized from the measured speed so that one takes about
    ``min(every, 1)`` seconds (at least :data:`MIN_CHUNK_SECONDS`); their
    size does not change the result.

    Args:
        path: the checkpoint file (written atomically), or None: no writes
            (only ``resume``).
        every: seconds of run time between two checkpoints (>= 0; 0: after
            every chunk).
        application: JSON-ready dict stored as ``checkpoint["application"]``.
        resume: ``(positions, supports)`` of the deposit's particles fixed by
            an interrupted run (engine frame, ``(k, d)``), or None.
        extra_meta: entries added to the checkpoint's metadata (e.g. the
            drum's records).
    """

    def __init__(self, path, every=60.0, application=None, resume=None, extra_meta=None):
        every = float(every)
        if not every >= 0.0:
            raise ConfigurationError(f"the checkpoint interval must be >= 0, got {every!r}")
        self.path = path
        self.every = every
        self.application = application
        self.resume = resume
        self.extra_meta = dict(extra_meta or {})
        self.target = max(MIN_CHUNK_SECONDS, min(CHUNK_SECONDS, every))
        self.written = 0
        self._chunk = FIRST_CHUNK
        self._simulation = self._record = None
        self._last_write = self._chunk_start = time.monotonic()
        self._chunk_particles = 0

    def begin(self, simulation, record, origin):
        """Called by the deposit before it runs: the simulation (its state
        the rows before the deposit), the deposit as carried out (a dict),
        the engine frame's origin ``(d - 1,)``."""
        self._simulation = simulation
        self._record = record
        self._origin = [float(value) for value in origin]
        self._last_write = self._chunk_start = time.monotonic()

    def size(self):
        """The number of particles of the next chunk."""
        self._chunk_start = time.monotonic()
        return self._chunk

    def done(self, engine, first, stop):
        """After a chunk: particles ``first .. stop-1`` of the engine are the
        deposit's fixed so far; write a checkpoint if it is time."""
        now = time.monotonic()
        elapsed = now - self._chunk_start
        chunk = self._chunk
        if elapsed > 0:
            chunk = int(chunk * self.target / elapsed)
        # grow by at most 4 per chunk: the first particles of a deposit are fast
        self._chunk = max(MIN_CHUNK, min(MAX_CHUNK, 4 * self._chunk, chunk))
        if self.path is None or now - self._last_write < self.every:
            return
        surface = None
        if engine.positions.shape[1] == 2:
            surface = engine.in_surface[:stop]
        write(self.path, self._simulation, engine.positions[first:stop],
              engine.supports[first:stop], engine.radii[first:stop], surface,
              deposit=self._record, origin=self._origin, application=self.application,
              extra_meta=self.extra_meta)
        self.written += 1
        # the interval counts run time: the writing does not eat into it
        self._last_write = time.monotonic()


def write(path, simulation, new_positions=None, new_supports=None, new_radii=None,
          new_surface=None, deposit=None, origin=None, application=None, extra_meta=None):
    """Write a checkpoint of ``simulation`` to ``path`` (atomically).

    Args:
        path: the file.
        simulation: a :class:`~btr.engine.simulation.Simulation`; its state
            and operations are saved.
        new_positions, new_supports, new_radii: the rows of an unfinished
            deposit fixed so far, ``(k, d)``, ``(k, d)``, ``(k,)``, in the
            engine frame; None between operations.
        new_surface: 2D: the surface flags of all rows (``(n + k,)``), or None.
        deposit: the unfinished deposit as carried out (its ``to_dict()``).
        origin: the engine frame's origin of that deposit, ``(d - 1,)``.
        application: JSON-ready dict for the caller.
        extra_meta: entries added to the metadata.
    """
    snapshot = simulation.packing
    state = simulation.state
    meta = snapshot.meta
    meta.update(extra_meta or {})
    entry = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
             "application": application or {}, "deposit": None}
    if new_positions is None:
        meta["checkpoint"] = entry
        # 3D flags nobody asked for stay uncomputed (the file keeps their probe)
        lazy = snapshot.dim == 3 and not snapshot.surface_computed
        Packing(snapshot.positions, snapshot.radii, snapshot.supports, meta,
                None if lazy else snapshot.surface, bodies=state.bodies,
                body_supports=state.body_supports, initial=snapshot.initial, ids=state.ids,
                surface_probe=snapshot.surface_probe if lazy else None).save(path)
        return
    first, k = state.n, new_positions.shape[0]
    dim = simulation.dim
    entry.update(deposit=deposit, first=first, done=k, n=int(deposit["n"]),
                 frame_origin=list(origin))
    meta["checkpoint"] = entry
    supports = np.concatenate([state.supports, new_supports])
    bodies = body_supports = ids = None
    if state.bodies is not None:
        bodies = np.concatenate([state.bodies, state.n_bodies + np.arange(k)])
        body_supports = np.concatenate(
            [state.body_supports, body_supports_from_supports(supports, bodies, start=first)])
    if state.ids is not None:
        ids = np.concatenate([state.ids, int(state.ids.max(initial=-1)) + 1 + np.arange(k)])
    surface = np.zeros(first + k, dtype=bool) if dim == 3 or new_surface is None \
        else new_surface
    Packing(np.concatenate([state.positions, new_positions]),
            np.concatenate([state.radii, new_radii]), supports, meta, surface,
            bodies=bodies, body_supports=body_supports, initial=snapshot.initial,
            ids=ids).save(path)


def remove(path):
    """Remove the checkpoint ``path`` of a finished run and the temporary
    files that writes of it killed half-way left beside it (see
    :mod:`btr._atomic`)."""
    import glob
    import os

    path = os.fspath(path)
    directory, name = os.path.split(os.path.abspath(path))
    extension = os.path.splitext(name)[1]
    pattern = os.path.join(glob.escape(directory), f".{glob.escape(name)}.*{extension}")
    for leftover in glob.glob(pattern):
        os.unlink(leftover)
    if os.path.exists(path):
        os.unlink(path)


def load_checkpoint(path):
    """Read a checkpoint: ``(packing, entry)``, the packing file and its
    ``checkpoint`` metadata entry.

    Raises:
        PackingFileError: not a readable packing file, or a packing without
            a checkpoint entry of a version this btr reads.
    """
    packing = load(path)
    entry = packing.meta.get("checkpoint")
    if not isinstance(entry, dict) or entry.get("format") != CHECKPOINT_FORMAT:
        raise PackingFileError(f"{path} is a packing, not a btr checkpoint")
    if entry.get("version") != CHECKPOINT_VERSION:
        raise PackingFileError(
            f"{path}: unsupported checkpoint version {entry.get('version')!r}")
    return packing, entry


def simulation_from(packing, rows=None):
    """A :class:`~btr.engine.simulation.Simulation` in the state of
    ``packing`` (its first ``rows`` rows, default all) with its recorded
    operations, as the run that wrote it left it: further operations draw
    the same numbers as they would have there.

    Raises:
        ConfigurationError: the metadata does not describe such a state.
    """
    from .applications import drum, powder  # noqa: F401 (their operations register)
    from .containers import container_from_dict
    from .engine.operations import Operation, ParticleState
    from .engine.simulation import Simulation

    meta = packing.meta
    try:
        sim = Simulation(container_from_dict(meta["container"]), seed=meta["seed"],
                         packing=packing.initial, dim=int(meta.get("dim", packing.dim)))
        operations = [Operation.from_dict(record) for record in meta["operations"]]
        initial_count = int(meta.get("initial_count", 0))
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigurationError(f"the checkpoint's metadata is damaged ({error})") from None
    if sim.initial_count != initial_count:
        raise ConfigurationError("the checkpoint's initial particles do not match its metadata")
    rows = packing.n if rows is None else int(rows)
    if not 0 <= rows <= packing.n:
        raise ConfigurationError("the checkpoint's row count is damaged")
    part = slice(0, rows)
    positions = np.array(packing.positions[part])
    radii = np.array(packing.radii[part])
    supports = np.array(packing.supports[part])
    bodies_all = packing.bodies[part]
    bodies = body_supports = None  # single particles: nothing to store (as Simulation does)
    n_bodies = int(bodies_all[-1]) + 1 if rows else 0
    stored = np.array(packing.body_supports[:n_bodies])
    if n_bodies != rows or not np.array_equal(
            stored, body_supports_from_supports(supports, bodies_all)):
        bodies, body_supports = np.array(bodies_all), stored
    ids = None if packing.stored_ids is None else np.array(packing.stored_ids[part])
    surface = np.array(packing.surface[part]) if sim.dim == 2 else None
    probe = None
    if sim.dim == 3 and rows:
        probe = _probe3d(operations, radii)
    # the simulation has no public way to take recorded operations: these
    # are its own records, read back
    sim._operations = operations
    sim.replace_state(ParticleState(positions, radii, supports, bodies, body_supports,
                                    surface, probe, ids=ids))
    return sim


def _probe3d(operations, radii):
    """The probe radius of a 3D state's surface flags: what the operations
    that made it left (a deposit: its smallest radius; a drum step: the
    smallest of all), else None (the smallest radius)."""
    from .engine.operations import Deposit

    if operations and isinstance(operations[-1], Deposit) and operations[-1].n:
        return float(radii[-operations[-1].n:].min())
    return float(radii.min())


def resume(path, progress=False, application=None, every=None, checkpoint_path=None):
    """Finish the deposit a checkpoint was written in; the
    :class:`~btr.engine.simulation.Simulation` after it.

    A checkpoint written between operations gives the simulation in that
    state (the caller carries on, e.g. with more drum steps).

    Args:
        path: the checkpoint file.
        progress: show a progress bar.
        application: keep writing checkpoints with this ``application``
            entry (with ``every``); None: no further checkpoints.
        every: seconds between further checkpoints.
        checkpoint_path: where to write them (default: ``path``).

    Raises:
        PackingFileError: not a btr checkpoint.
        ConfigurationError: a damaged checkpoint.
    """
    from .engine.operations import Deposit

    packing, entry = load_checkpoint(path)
    record = entry.get("deposit")
    if record is None:
        return simulation_from(packing)
    try:
        first, done, n = int(entry["first"]), int(entry["done"]), int(entry["n"])
        origin = np.array(entry["frame_origin"], dtype=np.float64)
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigurationError(f"the checkpoint's metadata is damaged ({error})") from None
    if not (0 <= first and 0 <= done <= n and first + done == packing.n
            and origin.shape == (packing.dim - 1,)):
        raise ConfigurationError("the checkpoint's progress does not match its particles")
    sim = simulation_from(packing, first)
    rows = slice(first, first + done)
    chunks = Chunks(None if application is None else (checkpoint_path or path),
                    every=60.0 if every is None else every, application=application,
                    resume=(np.array(packing.positions[rows]), np.array(packing.supports[rows])))
    deposit = Deposit.from_dict(record, progress=progress, chunks=chunks)
    if deposit.n != n:
        raise ConfigurationError("the checkpoint's progress does not match its deposit")
    expected = sim.frame_origin(deposit.source) if deposit.source is not None else None
    if expected is None or not np.array_equal(expected, origin):
        raise ConfigurationError("the checkpoint's frame does not match its deposit")
    if not np.array_equal(packing.radii[rows], _deposit_radii(sim, deposit)[:done]):
        raise ConfigurationError("the checkpoint's radii are not those its deposit draws")
    sim.apply(deposit)
    return sim


def _deposit_radii(simulation, deposit):
    """The radii the next deposit of ``simulation`` draws (as Deposit does)."""
    rng = np.random.default_rng(simulation.seed_sequence(0))
    return deposit.sizes.sample_bodies(deposit.n, rng, simulation.dim).radii
