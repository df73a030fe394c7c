"""The driver of the 3D rigid-cluster kernel (:mod:`btr.backend.cluster3d`).

:func:`run_clusters3d` deposits a sequence of rigid bodies of spheres (each
given as offsets from its centre of mass) one after the other onto a fixed
packing; :func:`cluster_is_stable3d` tells whether a deposited body is held.
Both follow the contract shared with the 2D driver (``btr.engine.clusters``).

Example:
    >>> import numpy as np, btr
    >>> from btr.engine.clusters3d import run_clusters3d
    >>> dimer = np.array([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]])  # one body
    >>> positions = dimer.copy(); radii = np.full(2, 0.5)
    >>> body_sup, sup, events = run_clusters3d(
    ...     btr.PeriodicBox(10.0), positions, radii, 0, np.array([0, 2]),
    ...     np.array([[5.0, 5.0]]), 1, 1000)
    >>> positions[:, 2].tolist()  # a dimer falls flat onto the floor
    [0.5, 0.5]
"""
import numpy as np

from ..backend import cluster3d, codes, deposit3d
from ..backend.spatial3d import grid_build, grid_insert
from ..backend.tolerances import JAM_GAP
from ..containers import Drum
from ..errors import ConfigurationError, DepositionError
from .clusters import (_INT32_ROWS, SingleEngine, _single_body_supports, body_runs,
                       check_body_arguments, singles_absent)

_INITIAL_BUFFER = 1024


def _table_size(count):
    """A power of two at least twice ``count`` (and at least 1024)."""
    return 1 << max(int(2 * count - 1).bit_length(), 10)


def _grid(container, positions, radii, rows_in_grid, rmax):
    """The hashed grid of :mod:`btr.backend.spatial3d` with the fixed rows
    ``rows_in_grid`` (int array) in it: (head, links, top, cell, ncx, ncy)."""
    periods = container.kernel_periods(3)
    side = 2.0 * rmax
    cell = np.full(3, side)
    cells_per_period = [0, 0]
    for axis, period in enumerate(periods):
        if period > 0:
            cells_per_period[axis] = max(1, int(period // side))
            cell[axis] = period / cells_per_period[axis]
    total = radii.shape[0]
    head = np.full(_table_size(total), -1, dtype=np.int32)
    links = np.full((total, 2), -1, dtype=np.int32)
    top = np.full(_table_size(total), -1, dtype=np.int32)
    grid_build(positions, 0, head, links, top, cell, cells_per_period[0],
               cells_per_period[1])  # resets the tables
    for row in rows_in_grid:
        grid_insert(int(row), positions, head, links, top, cell, cells_per_period[0],
                    cells_per_period[1])
    return head, links, top, cell, cells_per_period[0], cells_per_period[1]


def _largest_reach(offsets, radii, n_fixed):
    """The largest ``|offset| + r`` of the rows from ``n_fixed`` (in chunks:
    no temporaries of all rows; the maximum does not depend on them)."""
    extent = -np.inf
    chunk = 1 << 16
    for start in range(n_fixed, radii.shape[0], chunk):
        part = slice(start, start + chunk)
        reach = np.sqrt((offsets[part] ** 2).sum(axis=1)) + radii[part]
        extent = max(extent, float(reach.max()))
    return extent


def accessible_rows(offsets, radii, body_start, probe):
    """(M,) bool: the spheres of each body that a probe sphere of radius
    ``probe`` can touch (offsets (M, 3), radii (M,), body_start (B + 1,)
    relative to these arrays)."""
    out = np.zeros(radii.shape[0], dtype=np.bool_)
    cluster3d.accessible_spheres(np.ascontiguousarray(offsets, dtype=np.float64),
                                 np.ascontiguousarray(radii, dtype=np.float64),
                                 np.ascontiguousarray(body_start, dtype=np.int64),
                                 float(probe), out)
    return out


def _check_container(container):
    if isinstance(container, Drum):
        raise ConfigurationError("rigid clusters in a drum are not supported in 3D")


def run_clusters3d(container, positions, radii, n_fixed, body_start, insert, seed,
                   max_events, progress=False):
    """Deposit rigid bodies of spheres one after the other.

    Bodies of one sphere go to the single-sphere engine
    (:class:`btr.engine.clusters.SingleEngine`): they make exactly its
    packing, bit for bit; the runs of larger bodies between them go to the
    cluster kernel :func:`btr.backend.cluster3d.deposit_clusters`.

    Args:
        container: a btr container (box, periodic box or open floor).
        positions: (N, 3) float64. Rows ``< n_fixed`` are the fixed packing;
            rows ``>= n_fixed`` hold on entry each new sphere's offset from
            its body's centre of mass (already rotated) and on return its
            centre (x and y folded into the periods). Written in place.
        radii: (N,) radii.
        n_fixed: number of fixed spheres.
        body_start: (B + 1,) int64, the first row of each new body
            (``body_start[0] = n_fixed``, ``body_start[B] = N``).
        insert: (B, 2) horizontal position where each body's centre of mass
            enters (already inside the walls / folded by the caller).
        seed: engine seed (uint64) for the drawn directions of balanced bodies.
        max_events: the most events (falls and rotations) per body.
        progress: accepted for the shared signature; this driver prints nothing.

    Returns:
        ``(body_supports, supports, events)``: (B, 3, 2) int64 pairs (row of
        the body's sphere, what it rests on: a row of an earlier body or a
        marker of :mod:`btr.backend.codes`), NONE-padded; (N - n_fixed, 3)
        int64 per sphere, its contacts with earlier bodies or boundaries
        (NONE-padded); the total number of events.

    Raises:
        DepositionError: a body did not come to rest within ``max_events``
            (the message names the body and its first row), or the kernel
            found no progress.
        ConfigurationError: a drum, or a period too small for the bodies.
    """
    body_supports, supports, events = _run_clusters3d(
        container, positions, radii, n_fixed, body_start, insert, seed, max_events)
    # int64 once the kernels' grids, the engine and its arrays are gone
    return (body_supports.astype(np.int64, copy=False), supports.astype(np.int64, copy=False),
            events)


def _run_clusters3d(container, positions, radii, n_fixed, body_start, insert, seed,
                    max_events):
    """:func:`run_clusters3d` with the supports and body supports as the
    kernels write them: int32 where the rows fit (they are held with the
    grids through the call; a 3D powder cycle's peak memory).

    Memory (a powder cycle, all rows new): the new rows of ``positions``
    are the bodies' offsets (read by the kernel only before it writes the
    body's centres, so no copy of them is made), the grid's ``xyzr`` is
    shared with the single-sphere engine (both write ``(x, y, z, r)`` of a
    fixed row, the same values), and when only single spheres are left
    the cluster kernel's grid is released before the engine's is made.
    """
    _check_container(container)
    positions = np.asarray(positions)
    if positions.dtype != np.float64 or not positions.flags.c_contiguous:
        raise ConfigurationError("positions must be a C-contiguous float64 (N, 3) array")
    check_body_arguments(positions, radii, n_fixed, body_start, insert, 3)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    body_start = np.ascontiguousarray(body_start, dtype=np.int64)
    insert = np.ascontiguousarray(insert, dtype=np.float64).reshape(-1, 2)
    total = radii.shape[0]
    n_bodies = body_start.shape[0] - 1
    # the supports in int32 where the rows fit (the engine's grid is int32
    # too): the same values, half the memory
    index = np.int32 if total < _INT32_ROWS else np.int64
    if n_bodies <= 0:
        return (np.full((0, 3, 2), codes.NONE, dtype=index),
                np.full((total - n_fixed, 3), codes.NONE, dtype=index), 0)
    # the kernel reads a body's offsets (its rows of ``positions``) when the
    # body enters and writes its centres there when it is fixed: the
    # positions are the offsets (rows below n_fixed are never read as such)
    offsets = positions
    rmax = float(radii.max())
    probe = float(radii.min())
    access = np.zeros(total, dtype=np.bool_)
    access[n_fixed:] = accessible_rows(offsets[n_fixed:], radii[n_fixed:],
                                       body_start - n_fixed, probe)
    periods = container.kernel_periods(3)
    extent = _largest_reach(offsets, radii, n_fixed)
    for period in periods:
        if 0.0 < period < 4.0 * extent + 8.0 * rmax:
            raise ConfigurationError(
                f"a period of {period:g} is too small for bodies reaching {extent:g} "
                f"from their centre of mass (at least {4.0 * extent + 8.0 * rmax:g})")
    table = container.kernel_table(3)
    head, links, top, cell, ncx, ncy = _grid(container, positions, radii,
                                             np.arange(n_fixed), rmax)
    xyzr = np.zeros((total, 4))
    xyzr[:n_fixed, :3] = positions[:n_fixed]
    xyzr[:n_fixed, 3] = radii[:n_fixed]
    counters = np.zeros(3, dtype=np.int64)
    counters[1] = int(np.floor(positions[:n_fixed, 2].max() / cell[2])) if n_fixed else -1
    body_supports = np.full((n_bodies, 3, 2), codes.NONE, dtype=index)
    sizes = np.diff(body_start)
    if np.any(sizes == 1):
        supports_all = np.full((total, 3), codes.NONE, dtype=index)
        supports = supports_all[n_fixed:]  # the same rows: the kernel's view, and the engine's
    else:
        supports = np.full((total - n_fixed, 3), codes.NONE, dtype=index)
    stamp = np.zeros(total, dtype=np.int64)
    runs = body_runs(body_start)
    state = {"buffer": np.empty(_INITIAL_BUFFER, dtype=np.int32)}

    def clusters(begin, end, first):
        """The cluster kernel over bodies ``first .. end - 1``."""
        while True:
            status, body, extra = cluster3d.deposit_clusters(
                positions, radii, offsets, access, body_start, insert, first, xyzr, head,
                links, top, cell, ncx, ncy, float(periods[0]), float(periods[1]), table,
                np.uint64(seed), int(max_events), state["buffer"], body_supports, supports,
                counters, stamp, end)
            if status == codes.OK:
                return
            if status != codes.BUFFER_FULL:
                _raise_for_cluster(status, body, int(body_start[body]), extra, max_events)
            state["buffer"] = np.empty(2 * state["buffer"].shape[0], dtype=np.int32)
            first = body

    def make_singles(begin):
        # the engine's xyzr is this grid's: a row's (x, y, z, r) are written
        # by whichever fixes or registers it first, the same values
        return SingleEngine(container, positions, radii, supports_all,
                            int(body_start[begin]), radii[body_start[:-1][sizes == 1]].min(),
                            rmax, seed, xyzr=xyzr)

    if singles_absent(runs):
        for begin, end, _ in runs:
            clusters(begin, end, begin)
        return body_supports, supports, int(counters[0])
    r = 0
    if not runs[0][2]:
        clusters(runs[0][0], runs[0][1], runs[0][0])
        r = 1
    if r == len(runs) - 1:
        # only single spheres are left (e.g. the last sphere of chains of 3):
        # the cluster kernel's grid is not read again, so it goes before the
        # engine's is made; the engine's own driver deposits them
        del head, links, top, stamp, access
        first, last, _ = runs[r]
        singles = make_singles(first)
        # where each single sphere enters (its rows are not written yet)
        single_xy = insert[first:last] + positions[body_start[first:last], :2]
        singles.deposit(int(body_start[first]), int(body_start[last]), single_xy, max_events)
        rows = slice(int(body_start[first]), int(body_start[last]))
        _single_body_supports(body_supports[first:last], supports_all[rows], rows.start)
        return body_supports, supports, int(counters[0]) + singles.engine.events
    # the runs in one compiled loop (:func:`btr.backend.cluster3d.run_mixed`);
    # where each body's first sphere enters (used for single spheres, whose
    # rows are not written yet), made after the first run of clusters
    single_xy = insert + positions[body_start[:-1], :2]
    table_of_runs = np.array(runs, dtype=np.int64).reshape(-1, 3)
    singles = make_singles(runs[r][0])
    engine = singles.engine
    grid = engine.grid
    fixed = np.zeros(1, dtype=np.int64)
    level = np.zeros(2, dtype=np.int64)
    resume = -1
    while r < len(runs):
        fixed[0] = engine.n_fixed
        scratch = deposit3d.scratch_arrays(engine.buffer_capacity)
        status, r, who, extra = cluster3d.run_mixed(
            table_of_runs, r, resume, positions, radii, offsets, access, body_start, insert,
            single_xy, xyzr, head, links, top, cell, ncx, ncy, float(periods[0]),
            float(periods[1]), table, np.uint64(seed), int(max_events), state["buffer"],
            body_supports, supports, counters, stamp, fixed, rmax, supports_all,
            engine.spheres.xyzr, grid.head, grid.links, grid.top, grid.cell, grid.ncx,
            grid.ncy, *scratch, engine.path_xyz, engine.path_info, engine.path_count,
            engine.counters, level)
        engine.n_fixed = int(fixed[0])
        resume = -1
        if status == codes.OK:
            break
        first, last, single = runs[r]
        if not single:
            if status != codes.BUFFER_FULL:
                _raise_for_cluster(status, who, int(body_start[who]), extra, max_events)
            state["buffer"] = np.empty(2 * state["buffer"].shape[0], dtype=np.int32)
            resume = who
            continue
        # the engine stopped in this run (a larger buffer, or an error to
        # raise): the engine's own driver finishes the run
        singles.deposit(int(body_start[first]), int(body_start[last]), single_xy[first:last],
                        max_events)
        cluster3d.finish_singles(first, last, body_start, positions, radii, supports_all,
                                 body_supports, xyzr, head, links, top, cell, ncx, ncy, counters)
        r += 1
    return body_supports, supports, int(counters[0]) + engine.events


def _raise_for_cluster(status, body, row, extra, max_events):
    if status == codes.MAX_EVENTS:
        raise DepositionError(f"cluster {body} (first particle {row}) did not come "
                              f"to rest within {max_events} events")
    if status == codes.STUCK:
        raise DepositionError(f"cluster {body} (first particle {row}) stopped making "
                              f"progress after {extra} events (please report this "
                              f"configuration)")
    if status == codes.TOO_MANY_CONTACTS:
        raise DepositionError(f"cluster {body} (first particle {row}): more than "
                              f"{extra} simultaneous contacts")
    raise DepositionError(f"internal error: unknown kernel status {status}")


#: candidates of :func:`cluster_is_stable3d` must hold every sphere within
#: this relative gap of the body (the kernel's widest contact test,
#: ``JAM_GAP``, with room for the round-off of another distance formula)
CANDIDATE_GAP = 4.0 * JAM_GAP


def cluster_is_stable3d(container, positions, radii, rows, n_before, candidates=None):
    """Whether the body made of ``rows`` is held: no feasible fall, pivot or
    hinge lowers its centre of mass, with respect to the spheres
    ``0 .. n_before - 1`` and the container (the kernel's own decision, with
    every sphere of the body tested).

    Args:
        container: the container.
        positions: (N, 3) centres (periodic axes folded or not).
        radii: (N,) radii.
        rows: int array, the body's rows.
        n_before: the spheres fixed before the body.
        candidates: None to test every earlier sphere (brute force, N per
            sphere of the body), or the earlier spheres (indices below
            ``n_before``) that include every one whose gap to a sphere of
            the body is at most :data:`CANDIDATE_GAP` times their radius
            sum: the same decision, at the cost of the candidates.

    Returns:
        bool.
    """
    _check_container(container)
    periods = container.kernel_periods(3)
    motion = np.empty(9)
    if candidates is None:
        candidates = np.arange(int(n_before), dtype=np.int64)
    else:
        candidates = np.unique(np.asarray(candidates, dtype=np.int64))  # ascending
        if candidates.size and (candidates[0] < 0 or candidates[-1] >= n_before):
            raise ConfigurationError("candidates must be spheres fixed before the body")
    kind = cluster3d.stable_check(np.ascontiguousarray(positions, dtype=np.float64),
                                  np.ascontiguousarray(radii, dtype=np.float64),
                                  np.ascontiguousarray(rows, dtype=np.int64), candidates,
                                  container.kernel_table(3), float(periods[0]),
                                  float(periods[1]), np.uint64(0), motion)
    return bool(kind == codes.STABLE)
