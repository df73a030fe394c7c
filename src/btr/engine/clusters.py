"""Deposits of rigid clusters (bodies of several particles), issue 13.

:class:`~btr.engine.operations.Deposit` routes a batch of bodies that are
not all single particles here (:func:`deposit_bodies`); the work is done by
:func:`run_clusters2d` (the kernel :mod:`btr.backend.cluster2d`) or, in 3D,
``btr.engine.clusters3d.run_clusters3d``, both with the signature of the
clusters contract::

    run_clusters{2d,3d}(container, positions, radii, n_fixed, body_start,
                        insert, seed, max_events, progress=False)
        -> (body_supports (B, d, 2), supports (N - n_fixed, d), events)

The one-particle bodies of such a batch go to the single-particle engine
(:class:`SingleEngine`): a body of one particle is exactly a single disk or
sphere, and makes the engine's packing bit for bit.

:func:`cluster_is_stable` is the kinematic stability test that
:func:`btr.validate` applies to multi-particle bodies.
"""
import itertools
import math

import numpy as np

from ..backend import codes
from ..backend.table import AXIS, CYLINDER, MARKER, OFFSET, PLANE, SIDE, TYPE
from ..backend.tolerances import TOL_CONTACT, TOL_DIRECTION, TOL_LEVEL
from ..errors import ConfigurationError, DepositionError

#: bodies per compiled call when a progress bar is shown
_PROGRESS_CHUNK = 200
#: the most rows whose hash grid and supports are int32 (more: int64)
_INT32_ROWS = np.iinfo(np.int32).max


def _planes_only(container, dim):
    table = container.kernel_table(dim)
    if np.any(table[:, TYPE] == CYLINDER):
        raise ConfigurationError(f"clusters cannot be deposited in {container!r} (a curved "
                                 f"wall): only floors, plane walls and periodic sides")
    if not np.any((table[:, TYPE] == PLANE) & (table[:, AXIS] == dim - 1)
                  & (table[:, SIDE] > 0)):
        raise ConfigurationError(f"{container!r} has no floor")
    return np.ascontiguousarray(table)


def _next_power_of_two(value):
    return 1 << max(int(value - 1).bit_length(), 10)


def check_body_arguments(positions, radii, n_fixed, body_start, insert, dim):
    """Refuse arguments of :func:`run_clusters2d` / ``run_clusters3d`` that
    the compiled kernels would index out of bounds (they check nothing):
    ``positions`` (N, dim), ``radii`` (N,), ``0 <= n_fixed <= N``,
    ``body_start`` (B + 1,) from ``n_fixed`` to ``N`` with every body at
    least one row, ``insert`` B positions of ``dim - 1`` coordinates.

    Raises:
        ConfigurationError: naming what does not fit.
    """
    shape = np.shape(positions)
    if len(shape) != 2 or shape[1] != dim:
        raise ConfigurationError(f"positions must have shape (N, {dim}), got {shape}")
    total = shape[0]
    if np.shape(radii) != (total,):
        raise ConfigurationError(f"radii must have shape ({total},), got {np.shape(radii)}")
    if not 0 <= n_fixed <= total:
        raise ConfigurationError(f"n_fixed must lie in [0, {total}], got {n_fixed}")
    starts = np.asarray(body_start)
    if starts.ndim != 1 or starts.size < 1 or starts[0] != n_fixed or starts[-1] != total \
            or np.any(np.diff(starts) < 1):
        raise ConfigurationError(
            f"body_start must rise from n_fixed = {n_fixed} to N = {total} with at least one "
            f"row per body, got {starts.size} entries from "
            f"{starts[0] if starts.size else None} to {starts[-1] if starts.size else None}")
    if np.size(insert) != (starts.size - 1) * (dim - 1):
        raise ConfigurationError(f"insert must hold one entry position ({dim - 1} "
                                 f"coordinates) for each of the {starts.size - 1} bodies, got "
                                 f"an array of shape {np.shape(insert)}")


def run_clusters2d(container, positions, radii, n_fixed, body_start, insert, seed, max_events,
                   progress=False):
    """Deposit rigid clusters of disks one after the other (2D).

    Bodies of one disk go to the single-disk engine
    (:class:`SingleEngine`): they make exactly its packing, bit for bit;
    the runs of larger bodies between them go to the cluster kernel
    :func:`btr.backend.cluster2d.run`.

    Args:
        container: a btr container (floor, plane walls, periodic x).
        positions: ``(N, 2)`` float64 (engine frame: floor at y = 0, x in
            [0, period) for a periodic box); rows ``< n_fixed`` the fixed
            packing, rows ``>= n_fixed`` the offsets of each new disk from
            its body's centre of mass (rotated) on entry, its final centre
            on return (written in place).
        radii: ``(N,)`` float64.
        n_fixed: number of fixed rows.
        body_start: ``(B + 1,)`` int64 first row of each new body;
            ``body_start[0] = n_fixed``, ``body_start[B] = N``.
        insert: ``(B,)`` abscissa of each body's centre of mass when it
            enters (fitted between the walls, folded into the period).
        seed: uint64 engine seed (tie-breaking draws).
        max_events: the most events (falls and pivots) of one body.
        progress: show a progress bar on standard error.

    Returns:
        ``(body_supports (B, 2, 2) int64, supports (N - n_fixed, 2) int64,
        events int)``.

    Raises:
        DepositionError: a body exceeds ``max_events``, makes no progress,
            or the geometry became inconsistent (an overlap); the message
            names the body (its index in this batch and its first row).
    """
    check_body_arguments(positions, radii, n_fixed, body_start, insert, 2)
    body_supports, supports, events = _run_clusters2d(
        container, positions, radii, n_fixed, body_start, insert, seed, max_events, progress)
    # int64 once the kernels' grids, the engine and its columns are gone
    return body_supports, supports.astype(np.int64, copy=False), events


def _run_clusters2d(container, positions, radii, n_fixed, body_start, insert, seed, max_events,
                    progress):
    """:func:`run_clusters2d` with the supports as the kernels write them:
    int32 where the rows fit (half the memory of a powder cycle's supports,
    which are held with everything else through the call)."""
    from ..backend import cluster2d, deposit2d

    table = _planes_only(container, 2)
    period = float(container.kernel_periods(2)[0])
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    body_start = np.ascontiguousarray(body_start, dtype=np.int64)
    insert = np.ascontiguousarray(insert, dtype=np.float64)
    n = radii.shape[0]
    n_bodies = body_start.shape[0] - 1
    # the hash grid and the supports in int32 where the rows fit (the
    # engine's own grid is int32 too): the same values, half the memory
    index = np.int32 if n < _INT32_ROWS else np.int64
    body_supports = np.full((n_bodies, 2, 2), codes.NONE, dtype=np.int64)
    if n_bodies == 0:
        return body_supports, np.full((n - n_fixed, 2), codes.NONE, dtype=index), 0
    rmax = float(radii.max())
    probe = float(radii.min())
    h = 2.0 * rmax
    ncx = 0
    if period > 0.0:
        ncx = max(1, int(period // h))
        h = max(h, period / ncx)
    head = np.full(_next_power_of_two(n), -1, dtype=index)
    nxt = np.full(n, -1, dtype=index)
    # the floor is at y = 0: an empty column is scanned from there
    coltop = np.zeros(ncx if ncx > 0 else cluster2d.COLTOP_SLOTS)
    cluster2d.build_grid(positions, radii, n_fixed, head, nxt, h, ncx, coltop, period)
    largest = int(np.max(np.diff(body_start)))
    acc = np.zeros(largest, dtype=np.bool_)
    order = np.zeros(largest, dtype=np.int64)
    sorted_d = np.zeros(largest)
    sorted_k = np.zeros(largest, dtype=np.int64)
    cap = cluster2d.MAX_BODY_CONTACTS
    ck = np.zeros(cap, dtype=np.int64)
    cj = np.zeros(cap, dtype=np.int64)
    cn = np.zeros((cap, 4))
    counters = np.zeros(3, dtype=np.int64)
    seed = np.uint64(seed)

    singles = None  # the single-disk engine, made at the first single body
    if np.any(np.diff(body_start) == 1):
        supports_all = np.full((n, 2), codes.NONE, dtype=index)
        supports = supports_all[n_fixed:]  # the same rows: the kernel's view, and the engine's
    else:
        supports = np.full((n - n_fixed, 2), codes.NONE, dtype=index)
    events = 0

    def make_singles(first):
        """The engine, at the first single body ``first``."""
        smallest = radii[body_start[:-1][np.diff(body_start) == 1]].min()
        return SingleEngine(container, positions, radii, supports_all, int(body_start[first]),
                            smallest, rmax, seed)

    def call(first, last):
        nonlocal singles, events
        if body_start[first + 1] - body_start[first] == 1:
            # single disks go to the single-disk engine (bitwise its packing)
            rows = slice(int(body_start[first]), int(body_start[last]))
            if singles is None:
                singles = make_singles(first)
            events += singles.deposit(rows.start, rows.stop,
                                      insert[first:last] + positions[rows, 0], max_events)
            _single_body_supports(body_supports[first:last], supports_all[rows], rows.start)
            cluster2d.insert_rows(positions, radii, rows.start, rows.stop, head, nxt, h, ncx,
                                  coltop, period)
            return
        status, failed, extra = cluster2d.run(
            positions, radii, n_fixed, body_start[first:last + 1], insert[first:last], table,
            period, probe, rmax, seed, int(max_events), head, nxt, h, ncx, coltop, acc, order,
            sorted_d, sorted_k, ck, cj, cn, body_supports[first:last], supports, counters)
        if status != codes.OK:
            _raise_for_body(status, first + failed, int(body_start[first + failed]), extra,
                            max_events)

    runs = body_runs(body_start)
    if progress or singles_absent(runs):
        _by_runs(body_start, call, progress)
        return body_supports, supports, int(counters[0]) + events
    # the runs in one compiled loop (:func:`btr.backend.cluster2d.run_mixed`)
    table_of_runs = np.array(runs, dtype=np.int64).reshape(-1, 3)
    single_x = insert + positions[body_start[:-1], 0]
    r = 0
    if not runs[0][2]:
        call(runs[0][0], runs[0][1])
        r = 1
    singles = make_singles(runs[r][0])
    engine = singles.engine
    engine_before = engine.events
    fixed = np.zeros(1, dtype=np.int64)
    while r < len(runs):
        columns = engine._columns()
        scratch = deposit2d.make_scratch(engine.col_ids.shape[1], engine.buffer_columns)
        fixed[0] = engine.n_fixed
        status, r, who, extra = cluster2d.run_mixed(
            table_of_runs, r, body_start, insert, single_x, positions, radii, n_fixed, table,
            period, probe, rmax, seed, int(max_events), head, nxt, h, ncx, coltop, acc, order,
            sorted_d, sorted_k, ck, cj, cn, body_supports, supports, counters, fixed,
            engine.masks, engine.in_surface, engine.probe, engine.head, engine.next,
            float(engine.cell), int(engine.ncx), columns.data, columns.ids, columns.count,
            columns.x0, columns.width, columns.clamp, *scratch, engine.path_xyz,
            engine.path_info, engine.path_count, engine.counters, supports_all)
        # the old columns are not held while they grow (old and new at once
        # were the peak of a powder cycle)
        del columns, scratch
        engine.n_fixed = int(fixed[0])
        if status == codes.OK:
            break
        first, last, single = runs[r]
        if not single:
            _raise_for_body(status, who, int(body_start[who]), extra, max_events)
        # the engine stopped in this run (its columns must grow, or an error
        # to raise): the engine's own driver finishes the run
        singles.deposit(int(body_start[first]), int(body_start[last]), single_x[first:last],
                        max_events)
        cluster2d.finish_singles(first, last, body_start, positions, radii, supports_all,
                                 body_supports, head, nxt, h, ncx, coltop, period)
        r += 1
    return body_supports, supports, int(counters[0]) + events + engine.events - engine_before


def singles_absent(runs):
    """Whether none of ``runs`` (:func:`body_runs`) is of single particles."""
    return not any(single for _, _, single in runs)


def body_runs(body_start):
    """The maximal runs of consecutive bodies that are all single particles
    or all of several: ``[(first, last, single), ...]`` (bodies ``first ..
    last - 1``)."""
    single = np.diff(body_start) == 1
    if single.size == 0:
        return []
    edges = np.concatenate([[0], np.flatnonzero(single[1:] != single[:-1]) + 1,
                            [single.size]])
    return [(int(a), int(b), bool(single[a])) for a, b in itertools.pairwise(edges)]


def _by_runs(body_start, call, progress):
    """``call(first, last)`` over the bodies in order, in runs that are all
    single particles or all clusters, in chunks of :data:`_PROGRESS_CHUNK`
    bodies with a progress bar."""
    runs = body_runs(body_start)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=body_start.shape[0] - 1, unit="body", desc="depositing", leave=False)
    try:
        for begin, end, _ in runs:
            step = _PROGRESS_CHUNK if bar is not None else end - begin
            for first in range(begin, end, step):
                last = min(end, first + step)
                call(first, last)
                if bar is not None:
                    bar.update(last - first)
    finally:
        if bar is not None:
            bar.close()


def _single_body_supports(body_supports, supports, first_row):
    """The body supports of one-particle bodies (rows ``first_row ..``) from
    the per-particle ``supports`` of the engine: ``(row, s)`` in each slot
    whose entry ``s`` is not NONE, as the cluster kernels record them."""
    rows = np.arange(first_row, first_row + supports.shape[0], dtype=np.int64)
    held = supports != codes.NONE
    body_supports[:, :supports.shape[1], 0] = np.where(held, rows[:, None], codes.NONE)
    body_supports[:, :supports.shape[1], 1] = supports


class SingleEngine:
    """The single-particle engine of the dimension beside a cluster kernel:
    the one-particle bodies of a batch of clusters go through it, so they
    make exactly the packing (positions and supports, bit for bit, the same
    keyed draws) of a deposit of single particles.

    The engine is made with the particles fixed so far, as a deposit of
    single particles would; before each run of single bodies, the particles
    the cluster kernel fixed since the last run are registered in its state
    in order (:func:`btr.backend.cluster2d.register_rows`, in 3D
    :func:`btr.backend.cluster3d.insert_rows`): the state a new engine
    would build from them.

    Args:
        container: the container.
        positions: ``(N, d)`` the cluster kernel's positions (engine frame).
        radii: ``(N,)``.
        supports: ``(N, d)`` int64 or int32 (where the rows fit): the engine
            writes the rows it fixes.
        n_fixed: the particles fixed before the first single body.
        probe: the smallest radius of the single bodies.
        rmax: the largest radius.
        seed: the engine seed (uint64).
        xyzr: 3D: ``(N, 4)`` the engine's sphere rows, shared with the
            cluster kernel's grid (rows below ``n_fixed`` are set here); None:
            its own.
    """

    def __init__(self, container, positions, radii, supports, n_fixed, probe, rmax, seed,
                 xyzr=None):
        self.dim = positions.shape[1]
        if self.dim == 2:
            from .engine2d import Engine2D

            self.engine = Engine2D(container, positions, radii, supports, n_fixed,
                                   float(probe), float(rmax), seed)
        else:
            from .engine3d import Engine3D

            self.engine = Engine3D(container, positions, radii, supports, n_fixed,
                                   float(rmax), seed, xyzr=xyzr)
            self._level = np.zeros(2, dtype=np.int64)

    def deposit(self, start, stop, insert, max_events):
        """Fix the single particles ``start .. stop - 1`` entering at
        ``insert[n - start]`` (engine frame; ``(K,)`` in 2D, ``(K, 2)`` in
        3D) after registering what was fixed since the last call; returns
        the events."""
        engine = self.engine
        self._catch_up(start)
        before = engine.events
        engine.run(np.ascontiguousarray(insert, dtype=np.float64), start, stop,
                   int(max_events))
        return engine.events - before

    def _catch_up(self, stop):
        engine = self.engine
        if self.dim == 3:
            from ..backend import cluster3d

            if engine.n_fixed < stop:
                grid = engine.grid
                cluster3d.insert_rows(engine.n_fixed, stop, engine.positions, engine.radii,
                                      engine.spheres.xyzr, grid.head, grid.links, grid.top,
                                      grid.cell, grid.ncx, grid.ncy, self._level)
                engine.n_fixed = stop
            return
        from ..backend import cluster2d

        while engine.n_fixed < stop:
            columns = engine._columns()
            failed = cluster2d.register_rows(
                engine.n_fixed, stop, engine.positions, engine.radii, engine.masks,
                engine.in_surface, engine.probe, engine.head, engine.next, float(engine.cell),
                int(engine.ncx), columns.data, columns.ids, columns.count, columns.x0,
                columns.width, columns.clamp, engine.bounds.table,
                float(engine.bounds.periods[0]))
            del columns  # not held while the columns grow
            if failed < 0:
                engine.n_fixed = stop
            else:
                # as the engine grows its columns for a particle of its own
                engine.n_fixed = int(failed)
                engine._grow_for(engine.n_fixed)
                engine._rebuild()


def _raise_for_body(status, body, row, extra, max_events):
    what = f"cluster {body} (first particle {row})"
    if status == codes.MAX_EVENTS:
        raise DepositionError(f"{what} did not come to rest within {max_events} events")
    if status == codes.OVERLAP:
        raise DepositionError(f"internal error: {what} overlaps particle {extra}")
    if status == codes.TOO_MANY_CONTACTS:
        raise DepositionError(f"{what} has more than {extra} contacts at once")
    if status == codes.STUCK:
        raise DepositionError(f"{what} made no progress for many events (event {extra})")
    raise DepositionError(f"{what} could not be deposited (status {status})")


def run_clusters(container, positions, radii, n_fixed, body_start, insert, seed, max_events,
                 progress=False):
    """:func:`run_clusters2d` or, for ``(N, 3)`` positions,
    ``btr.engine.clusters3d.run_clusters3d`` (same arguments)."""
    if positions.shape[1] == 2:
        return run_clusters2d(container, positions, radii, n_fixed, body_start, insert, seed,
                              max_events, progress)
    try:
        from .clusters3d import run_clusters3d
    except ImportError:
        raise ConfigurationError("3D clusters need btr.engine.clusters3d") from None
    return run_clusters3d(container, positions, radii, n_fixed, body_start, insert, seed,
                          max_events, progress)


def body_extents(offsets, radii, body_start):
    """The horizontal extent of each body about its centre of mass: ``(lo,
    hi)``, each ``(B, d - 1)`` (``lo <= 0 <= hi`` for a body whose centre
    of mass lies within it)."""
    dim = offsets.shape[1]
    starts = body_start[:-1] - body_start[0]
    lo = np.minimum.reduceat(offsets[:, :dim - 1] - radii[:, None], starts, axis=0)
    hi = np.maximum.reduceat(offsets[:, :dim - 1] + radii[:, None], starts, axis=0)
    return lo, hi


def insertion_points(source, container, batch, rng, dim):
    """Where the centre of mass of each body of ``batch`` enters, in the
    user's frame: ``(B,)`` in 2D, ``(B, 2)`` in 3D.

    Every particle of a body stays inside the walls: uniform rain spreads
    each body's horizontal extent over the box (as it spreads a particle's
    diameter); a point source or explicit points give the centre of mass,
    moved only as far as needed to keep the body off the walls. Periodic
    axes are folded.
    """
    from ..sources import UniformRain

    starts = np.concatenate([[0], np.flatnonzero(np.diff(batch.body)) + 1,
                             [batch.n_particles]]).astype(np.int64)
    lo, hi = body_extents(batch.offsets, batch.radii, starts)
    half = 0.5 * (hi - lo)
    middle = 0.5 * (hi + lo)
    n = batch.n_bodies
    if isinstance(source, UniformRain):
        width = np.max(half, axis=1)
        points = np.array(source.sample(width, container, rng, dim), dtype=np.float64)
        # the rain places the middle of each extent; move to the centre of mass
        shift = middle[:, 0] if dim == 2 else middle
        columns = points.reshape(n, dim - 1)
        shift = shift.reshape(n, dim - 1)
        for axis, walled in enumerate(container.inset(dim)):
            if walled:
                columns[:, axis] -= shift[:, axis]
    else:
        points = np.array(source.sample(np.zeros(n), container, rng, dim), dtype=np.float64)
    return _keep_inside(container, points, lo, hi, dim)


def _keep_inside(container, points, lo, hi, dim):
    """``points`` (centres of mass) moved so that each body's extent lies
    between the walls; periods folded."""
    from ..containers import fold

    columns = points.reshape(points.shape[0], dim - 1)
    for wall in container.walls(dim):
        if wall.side > 0:
            low = wall.offset - lo[:, wall.axis]
            columns[:, wall.axis] = np.maximum(columns[:, wall.axis], low)
        else:
            high = wall.offset - hi[:, wall.axis]
            columns[:, wall.axis] = np.minimum(columns[:, wall.axis], high)
    for wall in container.walls(dim):
        if wall.side > 0:
            other = [w for w in container.walls(dim) if w.axis == wall.axis and w.side < 0]
            if other and np.any(hi[:, wall.axis] - lo[:, wall.axis]
                                > other[0].offset - wall.offset):
                b = int(np.argmax(hi[:, wall.axis] - lo[:, wall.axis]
                                  - (other[0].offset - wall.offset)))
                raise ConfigurationError(
                    f"body {b} ({hi[b, wall.axis] - lo[b, wall.axis]:g} wide) does not fit "
                    f"between the walls ({other[0].offset - wall.offset:g} apart)")
    for axis, period in enumerate(container.periods(dim)):
        if period > 0:
            columns[:, axis] = fold(columns[:, axis], period)
    return points


def deposit_bodies(simulation, state, batch, source, rng, engine_seed, max_events,
                   progress=False, surface=True, consume=False):
    """Deposit the bodies of ``batch`` onto ``state`` (what
    :meth:`Deposit.apply <btr.engine.operations.Deposit.apply>` does for a
    batch that is not all single particles).

    Args:
        simulation: the :class:`~btr.engine.simulation.Simulation`.
        state: its current :class:`~btr.engine.operations.ParticleState`.
        batch: a :class:`~btr.sizes.BodyBatch` (offsets relative to each
            body's centre of mass, already rotated).
        source: the resolved :class:`~btr.sources.Source` (one insertion
            point per body: its centre of mass).
        rng: the operation's NumPy ``Generator`` (insertion points).
        engine_seed: uint64 seed of the kernel's draws.
        max_events: the most events of one body.
        progress: show a progress bar.
        surface: compute the 2D surface flags (False: the state's
            ``surface`` is None, and the caller sets it with
            :func:`surface_flags_2d` once it has let go of the old state: the
            powder, whose flags' scratch would otherwise come on top of both).
        consume: the caller gives ``batch`` up: onto an empty state, its
            offsets array becomes the positions (overwritten in place with
            the centres) and its radii array the new state's, without
            copies, and its body array is released before the kernel's call
            (the new bodies are made after it, the same values; the batch is
            left with one body per particle): the powder, whose batch is not
            used after the drop and whose copies were held through the call.

    Returns:
        The new :class:`~btr.engine.operations.ParticleState`.
    """
    from ..packing import body_supports_from_supports
    from .operations import ParticleState

    dim = simulation.dim
    container = simulation.container
    if batch.dim != dim:
        raise ConfigurationError(f"the bodies are {batch.dim}D, the simulation {dim}D")
    if dim == 2:
        _planes_only(container, 2)  # before fitting the bodies between walls
    insert = insertion_points(source, container, batch, rng, dim)
    first = state.n
    offsets = batch.offsets
    # onto nothing, a batch given up is used as it is: its offsets are the
    # new rows of the positions, its radii all of the radii
    in_place = consume and first == 0 and offsets.flags.c_contiguous and \
        offsets.flags.writeable and offsets.shape[1] == dim
    radii = batch.radii if in_place else np.concatenate([state.radii, batch.radii])
    total = radii.shape[0]
    container.check_radius(float(radii.max()), dim)
    origin = simulation.frame_origin(source)
    if in_place:
        positions = offsets
    else:
        positions = np.zeros((total, dim))
        positions[:first] = state.positions
        positions[:first, :dim - 1] -= origin
        positions[first:] = offsets
    del offsets
    # in place: the points are the caller's own new array (no second copy)
    insert = np.ascontiguousarray(insert, dtype=np.float64)
    insert -= origin[0] if dim == 2 else origin
    body = batch.body
    starts = np.concatenate([[0], np.flatnonzero(np.diff(body)) + 1, [batch.n_particles]])
    body_start = (starts + first).astype(np.int64)
    del starts
    if in_place:
        # the batch is given up: its body array is not held through the
        # kernel's call (the new bodies are made from body_start after it:
        # the same values)
        batch._body = None
        del body
    body_supports, supports_new, _ = run_clusters(container, positions, radii, first,
                                                  body_start, insert, engine_seed, max_events,
                                                  progress)
    positions[first:, :dim - 1] += origin
    if period_axes := [a for a, p in enumerate(container.periods(dim)) if p > 0]:
        from ..containers import fold

        for axis in period_axes:
            positions[first:, axis] = fold(positions[first:, axis],
                                           container.periods(dim)[axis])
    positions[:first] = state.positions
    if first == 0:
        # onto nothing (the powder's cycles): the new arrays are the state,
        # no concatenated copies (the same values)
        supports = supports_new
        if in_place:
            bodies = np.repeat(np.arange(body_start.shape[0] - 1, dtype=np.int64),
                               np.diff(body_start))
        else:
            bodies = body.astype(np.int64)
        all_body_supports = body_supports.astype(np.int64, copy=False)
    else:
        supports = np.concatenate([state.supports, supports_new])
        old_bodies = state.bodies if state.bodies is not None else \
            np.arange(first, dtype=np.int64)
        old_body_supports = state.body_supports if state.body_supports is not None else \
            body_supports_from_supports(state.supports, old_bodies)
        bodies = np.concatenate([old_bodies, state.n_bodies + body]).astype(np.int64,
                                                                            copy=False)
        all_body_supports = np.concatenate([old_body_supports.reshape(-1, dim, 2),
                                            body_supports]).astype(np.int64, copy=False)
    flags = None
    probe = float(batch.radii.min())
    if dim == 2 and surface:
        flags = surface_flags_2d(container, positions, radii, probe)
    return ParticleState(positions, radii, supports, bodies, all_body_supports, flags,
                         probe)


def surface_flags_2d(container, positions, radii, probe):
    """``(N,)`` bool: the disks of a 2D packing that a disk of radius
    ``probe`` can still touch (what :func:`deposit_bodies` stores as the
    state's surface; :func:`btr.backend.cluster2d.surface_flags`)."""
    from ..backend import cluster2d

    flags = np.zeros(radii.shape[0], dtype=np.bool_)
    cluster2d.surface_flags(positions, radii, probe, _planes_only(container, 2), flags)
    return flags


# -- kinematic stability -------------------------------------------------------------
def _contacts_2d(container, positions, radii, rows, n_before, tol, pairs=None):
    """Contacts of the body ``rows`` with particles ``< n_before`` (or the
    given ``pairs``: (index into rows, other particle)) and the plane
    boundaries: list of (index into rows, other, normal (2,), contact
    point)."""
    period = float(container.kernel_periods(2)[0])
    out = []
    if pairs is None:
        pairs = []
        if n_before:
            fixed = positions[:n_before]
            for a, row in enumerate(rows):
                dx = positions[row, 0] - fixed[:, 0]
                if period > 0:
                    dx = dx - period * np.round(dx / period)
                d = np.hypot(dx, positions[row, 1] - fixed[:, 1])
                s = radii[row] + radii[:n_before]
                pairs.extend((a, int(j)) for j in np.flatnonzero(d <= s * (1.0 + tol)))
    for a, j in pairs:
        row = rows[a]
        dx = positions[row, 0] - positions[j, 0]
        if period > 0:
            dx = dx - period * np.round(dx / period)
        dy = positions[row, 1] - positions[j, 1]
        normal = np.array([dx, dy]) / math.hypot(dx, dy)
        out.append((a, int(j), normal, positions[row] - radii[row] * normal))
    table = container.kernel_table(2)
    for a, row in enumerate(rows):
        for entry in table:
            if int(entry[TYPE]) != PLANE:
                continue
            axis = int(entry[AXIS])
            side = entry[SIDE]
            coordinate = entry[OFFSET] + side * radii[row]
            if (positions[row, axis] - coordinate) * side <= tol * radii[row]:
                normal = np.zeros(2)
                normal[axis] = side
                out.append((a, int(entry[MARKER]), normal,
                            positions[row] - radii[row] * normal))
    return out


def cluster_is_stable(container, positions, radii, rows, n_before, tol=TOL_CONTACT):
    """Whether the body made of ``rows`` is stable by the kinematic rule of
    the cluster kernels with respect to particles ``0 .. n_before - 1`` and
    the container: it touches the floor, or no fall and no pivot (3D: also
    no hinge) that presses into no contact lowers its centre of mass.

    Args:
        container: the container.
        positions: ``(N, d)`` centres (user frame).
        radii: ``(N,)``.
        rows: int array, the rows of the body.
        n_before: the particles fixed before it.
        tol: relative gap below which two surfaces touch.

    Returns:
        bool. 3D delegates to ``btr.engine.clusters3d.cluster_is_stable3d``
        (ConfigurationError when it is not available).
    """
    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    rows = np.asarray(rows, dtype=np.int64)
    if positions.shape[1] == 3:
        try:
            from .clusters3d import cluster_is_stable3d
        except ImportError:
            raise ConfigurationError("3D cluster stability needs btr.engine.clusters3d") \
                from None
        return bool(cluster_is_stable3d(container, positions, radii, rows, n_before))
    return stable_2d(container, positions, radii, rows,
                     _contacts_2d(container, positions, radii, rows, n_before, tol))


def stable_2d(container, positions, radii, rows, contacts):
    """:func:`cluster_is_stable` in 2D from the body's contacts with what
    was fixed before it: ``contacts`` a list of ``(index into rows, other
    particle or boundary marker, unit normal (2,) towards the body's
    particle, contact point)``."""
    if any(other == codes.FLOOR for _, other, _, _ in contacts):
        return True
    if not any(normal[1] > TOL_DIRECTION for _, _, normal, _ in contacts):
        return False  # it can fall
    weights = radii[rows] ** 2
    body = positions[rows].copy()
    period = float(container.kernel_periods(2)[0])
    if period > 0:  # unfold the body about its first particle
        dx = body[:, 0] - body[0, 0]
        body[:, 0] = body[0, 0] + dx - period * np.round(dx / period)
    g = weights @ body / weights.sum()
    for _, other, normal, _ in contacts:
        if other < 0 or normal[1] <= TOL_DIRECTION:
            continue
        p = positions[other].copy()
        if period > 0:
            p[0] = g[0] + (p[0] - g[0]) - period * np.round((p[0] - g[0]) / period)
        u = g - p
        speed = abs(u[0]) / math.hypot(*u)
        if speed <= TOL_LEVEL:
            senses = [] if u[1] < 0 else [1.0, -1.0]
        else:
            senses = [-1.0 if u[0] > 0 else 1.0]
        for sense in senses:
            feasible = True
            for b, other_b, normal_b, _ in contacts:
                if other_b == other:
                    continue
                v = body[b] - p
                rate = sense * (-v[1] * normal_b[0] + v[0] * normal_b[1])
                if rate < -TOL_DIRECTION * math.hypot(*v):
                    feasible = False
                    break
            if feasible:
                return False
    return True
