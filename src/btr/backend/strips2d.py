"""Parallel 2D deposition into a box by strips: commits in parallel, the
sequential result bit for bit.

The box's x range is split into ``T`` strips of whole surface columns, one
per thread. Thread ``t`` owns the particles whose insertion abscissa lies
in strip ``t`` and handles them in index order, each in two steps:

1. **classify**: trace the path with :func:`btr.backend.deposit2d.trace`
   and ``fix=False`` against the packing as it is, recording it;
2. **commit**: fix it (position, supports,
   :func:`btr.backend.deposit2d.register_fixed`) -- right away if the path
   is *interior*, at a *barrier* if it is not.

**Interior.** A path is interior when everything its trace reads and
everything its commit writes lies in its own strip:

* the trace reads the surface columns within ``R + rmax`` of a fall's
  abscissa and, for a roll on a partner ``p`` from a point ``x``, between
  ``x`` and ``p ± (R + r_p) ± (R + rmax)``; since ``|x - p| <= R + r_p``,
  every read lies within ``3 (R + rmax)`` of a recorded point of the path
  (the rolls move monotonically in x between their recorded ends);
* the commit writes the rest's column, and the masks, surface flags and
  columns of the fixed disks within ``R + r_k + 2 probe <= 2 (rmax +
  probe)`` of the rest (``register_fixed``), so the rest must keep
  :func:`write_margin` ``= 2 M`` from the strip's edges, where ``M =
  1.01 * 2 (rmax + probe)`` (:func:`table_margin`).

A strip with a wall for an edge (the first and last of a walled box) has
no neighbour there: only edges shared with another strip count. Two
interior particles of different strips read and write disjoint columns,
masks and flags, so neither can change the other's path or commit. Beyond
the per-particle arrays (positions, supports) the only other shared
structure is the hash grid of all fixed disks, whose slots are shared by
distant cells: each thread therefore fixes into a hash grid of its own
(``heads[t]``, ``nexts[t]``) that holds every fixed disk whose centre lies
within ``M`` of strip ``t`` (:func:`in_table`). It is complete for the
neighbours of an interior rest (they lie in the strip), and for those of a
boundary rest in strip ``t`` (within ``M`` of the strip; another strip's
interior disks keep ``2 M`` from their edges, so none of them lie there).
The engine's own grid gets the new disks in index order afterwards
(:func:`append_to_grid`), as the sequential kernel would have left it.

**Order.** Each thread publishes two indices (``sync``, one cache line
per thread):

* ``CUR``: its next particle not yet committed;
* ``FRONT``: its next particle not yet *known interior*: ``CUR`` while it
  classifies ``CUR``, the particle after ``CUR`` once ``CUR`` is interior.

A thread commits its interior particle ``n`` when every other thread's
``FRONT`` is ``> n``: every particle below ``n`` is then committed or
known interior (no boundary particle below ``n`` is pending). A boundary
particle ``b`` waits until every other thread's ``CUR`` is ``> b`` (all
particles below ``b`` are committed; none above it can be, since this
thread's ``FRONT`` is ``b``), then stops the world: it raises ``REQ``, and
every other thread parks at its next safe point (between traces and
commits: it is never inside one) and acknowledges (``PARK``). Alone, it
traces ``b`` again, commits it, resets every other thread's ``FRONT`` to
its ``CUR`` (their classifications may have read the columns ``b``
changed) and releases them (``RELEASED``); they trace their current
particle again.

**Why the result is the sequential one.** The sequential path of particle
``n`` is a function of the surface columns it reads (and of the container
and the draws ``uniform(seed, n, k)`` of :mod:`btr.backend.rng`, which
depend on nothing else). Take ``n`` of strip ``t``, interior when
committed. The columns of strip ``t`` are written only by strip ``t``'s
own commits (in index order, each before the next is traced) and by
barrier commits (alone). When ``n`` commits, every boundary particle
below ``n`` is committed (``FRONT``), and one committed after ``n`` was
last traced would have parked ``t`` and made it trace again; no boundary
particle above ``n`` is committed (its barrier waits for ``CUR[t] > n``);
no other strip writes strip ``t``'s columns. So the columns ``n`` read
held the sequential state before ``n``: the same path, the same rest. Its
commit changes the columns, masks and flags of strip ``t`` as the
sequential one would, since they hold the same disks. A boundary particle
is traced and committed alone with exactly the particles below it fixed.
By induction over the indices, every particle gets the sequential rest
and supports, and the columns end as the sequential ones (each column
sees the same inserts and removals in the same order).

The first particle ``b`` that finds its column full (or any error of a
path) is handled like a boundary particle: at its barrier every particle
below it is fixed and none above, so the kernel stops there with the
sequential kernel's status (the engine grows the columns and calls again).

**Synchronisation.** Numba has no atomics on CPU (numba issue #2988); a
plain spin loop ``while flag[u] < n`` may be hoisted out of the loop by
LLVM. The shared indices are read and written with sequentially
consistent atomic loads and stores emitted by a Numba ``intrinsic``
(:func:`atomic_load`, :func:`atomic_store`): the compiler neither hoists
nor reorders them, and they order the plain stores of a commit before the
index that publishes it (on x86 a ``mov`` and an ``xchg``). Every wait
calls the operating system's ``sched_yield`` (through a symbol registered
with LLVM, :data:`YIELD_SYMBOL`), so a waiting thread gives its core away
on a loaded machine. The threads are Python threads, each running
:func:`strip_worker` with the GIL released: unlike a ``prange``, the
strips do not depend on the size of Numba's thread pool, and a run on more
strips than cores only waits more. Reallocations (column growth) happen
only outside the workers. A wait that sees no thread make progress for
``patience`` cycles of the CPU's counter (or 2**32 polls where the counter
is missing) stops every thread with :data:`STALLED` instead of hanging.

**Cost per particle.** A worker calls :func:`~btr.backend.deposit2d.trace`
and :func:`~btr.backend.deposit2d.register_fixed` once per particle, where
the sequential kernel loops inside one call; and its waits re-bind the
shared arrays in inlined helpers. With Numba's reference counting each
call paid an atomic increment and decrement per array (25 for ``trace``)
and each re-binding another pair: one strip alone took 1.37 times the
sequential kernel's CPU time (2·10^5 disks). The worker, ``trace``,
``register_fixed`` and :func:`~btr.backend.paths.record_path` are
therefore compiled without it (:func:`~btr.backend.jit.jit_borrowed`,
:func:`~btr.backend.jit.jit_nogil`): nothing is read or written
differently, the protocol above is unchanged.
"""
import ctypes
import math

import numpy as np
from llvmlite import binding as _llvm
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from . import codes
from .deposit2d import register_fixed, trace
from .jit import jit, jit_inline, jit_nogil
from .scalar import larger, smaller
from .spatial2d import column_of, hash_insert, wrap_dx, wrap_x

__all__ = ["ABORT", "ABORT_EXTRA", "ABORT_PARTICLE", "ABORT_STATUS", "NO_PARTICLE",
           "STALLED", "STAT_BOUNDARY", "STAT_PARKED", "STAT_TRACES", "STAT_WAITS",
           "YIELD_SYMBOL", "append_to_grid", "atomic_load", "atomic_store", "fill_tables",
           "in_table", "path_inside", "run_workers", "set_thread", "strip_worker", "sync_size",
           "table_margin", "write_margin"]

#: an index larger than any particle: a thread with nothing left
NO_PARTICLE = 1 << 50
#: the kernel status of a wait that saw no progress (an internal error)
STALLED = 100

# the global slots of ``sync`` (int64); thread t uses the cache line 8 (t + 1)
REQ = 0  # the serial number of the last stop-the-world requested
RELEASED = 1  # the serial number of the last one finished
ABORT = 2  # 1: every thread stops (an error, a full column)
ABORT_STATUS = 3
ABORT_PARTICLE = 4
ABORT_EXTRA = 5
_CUR = 0
_FRONT = 1
_PARK = 2
_LINE = 8

#: slots of ``stats`` (T, 4) int64
STAT_TRACES = 0  # classifying traces
STAT_BOUNDARY = 1  # particles committed at a barrier
STAT_PARKED = 2  # traces repeated after a barrier
STAT_WAITS = 3  # polls that found the thread waiting

_MAX_POLLS = 1 << 32


def sync_size(threads):
    """The length of the ``sync`` array for ``threads`` strips."""
    return _LINE * (threads + 1)


def set_thread(sync, t, first):
    """Set up thread ``t``'s indices in ``sync``: CUR = FRONT = ``first``,
    its first particle (:data:`NO_PARTICLE` for none)."""
    sync[_LINE * (t + 1) + _CUR] = first
    sync[_LINE * (t + 1) + _FRONT] = first


def run_workers(args, sync, threads):
    """Run :func:`strip_worker` for strips ``0 .. threads-1`` at once, each
    on a Python thread of its own (strip 0 on the calling one), with the
    remaining arguments ``args``; returns when all have stopped. An
    exception in a worker (a compilation error) stops the others and is
    raised here."""
    import threading

    failures = []

    def work(t):
        try:
            strip_worker(t, *args)
        except BaseException as error:  # noqa: BLE001 - re-raised below  # pragma: no cover
            failures.append(error)
            sync[ABORT_STATUS] = STALLED
            sync[ABORT] = 1

    workers = [threading.Thread(target=work, args=(t,), daemon=True)
               for t in range(1, threads)]
    for worker in workers:
        worker.start()
    work(0)
    for worker in workers:
        worker.join()
    if failures:  # pragma: no cover - see above
        raise failures[0]


# -- atomics and the yield, as LLVM instructions -------------------------------------
def _yield_address():
    """The address of the OS call that gives the core away: ``sched_yield``
    (POSIX) or ``SwitchToThread`` (Windows)."""
    try:
        return ctypes.cast(ctypes.CDLL(None).sched_yield, ctypes.c_void_p).value
    except (OSError, AttributeError, TypeError):
        kernel32 = ctypes.WinDLL("kernel32")  # pragma: no cover - Windows only
        return ctypes.cast(kernel32.SwitchToThread, ctypes.c_void_p).value


#: the name under which the yield call is known to LLVM (registered at import,
#: before any cached kernel that calls it is loaded)
YIELD_SYMBOL = "btr_strips_yield"
_llvm.add_symbol(YIELD_SYMBOL, _yield_address())


def _element_pointer(context, builder, signature, args):
    array_type = signature.args[0]
    array = context.make_array(array_type)(context, builder, args[0])
    index = context.cast(builder, args[1], signature.args[1], types.intp)
    return cgutils.get_item_pointer(context, builder, array_type, array, [index],
                                    wraparound=False)


def _is_int64_vector(array):
    return isinstance(array, types.Array) and array.ndim == 1 and array.dtype == types.int64


@intrinsic
def atomic_load(typingctx, array, index):
    """``array[index]`` (int64, 1D) read with a sequentially consistent
    atomic load: never hoisted out of a loop, never reordered."""
    if not _is_int64_vector(array) or not isinstance(index, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        pointer = _element_pointer(context, builder, signature, args)
        return builder.load_atomic(pointer, "seq_cst", 8)

    return types.int64(array, index), codegen


@intrinsic
def atomic_store(typingctx, array, index, value):
    """``array[index] = value`` (int64, 1D) with a sequentially consistent
    atomic store: every store before it is visible before it."""
    if not _is_int64_vector(array) or not isinstance(index, types.Integer) \
            or not isinstance(value, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        pointer = _element_pointer(context, builder, signature, args)
        stored = context.cast(builder, args[2], signature.args[2], types.int64)
        builder.store_atomic(stored, pointer, "seq_cst", 8)
        return context.get_dummy_value()

    return types.void(array, index, value), codegen


@intrinsic
def _yield_cpu(typingctx):
    """Give the core to another thread (an opaque call: also a compiler barrier)."""

    def codegen(context, builder, signature, args):
        function = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(32), []), YIELD_SYMBOL)
        builder.call(function, [])
        return context.get_dummy_value()

    return types.void(), codegen


@intrinsic
def _cycles(typingctx):
    """The CPU's cycle counter (``llvm.readcyclecounter``; 0 where there is none)."""

    def codegen(context, builder, signature, args):
        function = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter")
        return builder.call(function, [])

    return types.int64(), codegen


# -- geometry of the strips ----------------------------------------------------------
def table_margin(rmax, probe):
    """``M``: how far beyond its strip a thread's hash grid holds the fixed
    disks, 1 % above the reach ``2 (rmax + probe)`` of a fix (length units)."""
    return 1.01 * 2.0 * (rmax + probe)


def write_margin(rmax, probe):
    """How far an interior rest keeps from its strip's shared edges: ``2 M``
    (length units); more than the reach of its commit, and more than ``M``,
    so that no other strip's grid holds it."""
    return 2.0 * table_margin(rmax, probe)


@jit_inline
def _span_inside(a, b, lo, hi, period):
    """Whether the span [a, b] (unwrapped, a <= b) lies in the strip
    [lo, hi) (an infinite edge is a wall or the whole box)."""
    inside = False
    if period > 0.0 and lo > -np.inf:
        offset = a - lo
        offset -= period * math.floor(offset / period)
        inside = offset + (b - a) < hi - lo
    else:
        inside = a >= lo and b < hi
    return inside


@jit_inline
def in_table(x, lo, hi, margin, period):
    """Whether the hash grid of the strip [lo, hi) holds a disk at ``x``:
    within ``margin`` of the strip (:func:`table_margin`)."""
    held = False
    if period > 0.0 and lo > -np.inf:
        width = hi - lo + 2.0 * margin
        offset = wrap_x(x - (lo - margin), period)
        held = width >= period or offset < width
    else:
        held = x >= lo - margin and x < hi + margin
    return held


@jit_inline
def path_inside(path_xy, count, radius, rmax, col_w, lo, hi, margin, period):
    """Whether the recorded path (``path_xy[:count]``, a start, its events
    and a rest) is interior to the strip [lo, hi): every column its trace
    read (within ``3 (R + rmax)`` of a recorded point) and everything its
    commit writes (within ``margin`` of the rest) lies in the strip."""
    xu = path_xy[0, 0]
    x_min = xu
    x_max = xu
    for e in range(1, count):
        xu = xu + wrap_dx(path_xy[e, 0] - path_xy[e - 1, 0], period)
        x_min = smaller(x_min, xu)
        x_max = larger(x_max, xu)
    read = 1.01 * 3.0 * (radius + rmax) + 0.01 * col_w
    a = smaller(x_min - read, xu - margin)
    b = larger(x_max + read, xu + margin)
    return count >= 2 and _span_inside(a, b, lo, hi, period)


@jit_inline
def _strip_of(x, lo, hi, period):
    """The strip whose [lo, hi) holds the rest ``x``."""
    found = 0
    for s in range(lo.shape[0]):
        if _span_inside(x, x, lo[s], hi[s], period):
            found = s
    return found


# -- waiting ---------------------------------------------------------------------------
@jit_inline
def _progress(sync, threads):
    """A number that changes whenever any thread publishes anything."""
    total = atomic_load(sync, REQ) + 3 * atomic_load(sync, RELEASED)
    for u in range(threads):
        base = _LINE * (u + 1)
        total += atomic_load(sync, base + _CUR) + 5 * atomic_load(sync, base + _FRONT)
    return total


@jit_inline
def _stalled(sync, threads, particle, patience, last, since, polls):
    """One poll of a wait: returns (stalled, last, since, polls). Gives the
    core away; after ``patience`` cycles (or 2**32 polls) without progress
    it stops every thread with :data:`STALLED` about ``particle``."""
    _yield_cpu()
    now = _cycles()
    seen = _progress(sync, threads)
    stalled = False
    if seen != last:
        last = seen
        since = now
        polls = 0
    else:
        polls += 1
        if (now != 0 and now - since > patience) or polls > _MAX_POLLS:
            stalled = True
            if atomic_load(sync, ABORT) == 0:
                sync[ABORT_STATUS] = STALLED
                sync[ABORT_PARTICLE] = particle
                sync[ABORT_EXTRA] = 0
                atomic_store(sync, ABORT, 1)
    return stalled, last, since, polls


@jit_inline
def _requested(sync):
    return atomic_load(sync, REQ) > atomic_load(sync, RELEASED)


@jit_inline
def _park(sync, t, threads, particle, patience):
    """Acknowledge the stop-the-world requested and wait for its release.
    Returns False when the threads are to stop."""
    serial = atomic_load(sync, REQ)
    atomic_store(sync, _LINE * (t + 1) + _PARK, serial)
    last = -1
    since = 0
    polls = 0
    go = True
    while atomic_load(sync, RELEASED) < serial:
        if atomic_load(sync, ABORT) != 0:
            break
        stalled, last, since, polls = _stalled(sync, threads, particle, patience, last, since,
                                               polls)
        if stalled:
            break
    if atomic_load(sync, ABORT) != 0:
        go = False
    return go


@jit_inline
def _wait_front(sync, t, threads, particle, patience, stats):
    """Wait until every other thread's FRONT is above ``particle``.
    Returns 0 (commit), 1 (a barrier came: trace again) or 2 (stop)."""
    result = 0
    last = -1
    since = 0
    polls = 0
    while True:
        if atomic_load(sync, ABORT) != 0:
            result = 2
            break
        if _requested(sync):
            result = 1 if _park(sync, t, threads, particle, patience) else 2
            break
        ready = True
        for u in range(threads):
            if u != t and atomic_load(sync, _LINE * (u + 1) + _FRONT) <= particle:
                ready = False
                break
        if ready:
            break
        stats[STAT_WAITS] += 1
        stalled, last, since, polls = _stalled(sync, threads, particle, patience, last, since,
                                               polls)
        if stalled:
            result = 2
            break
    return result


@jit_inline
def _wait_turn(sync, t, threads, particle, patience, stats):
    """Wait until every other thread's CUR is above ``particle`` (all the
    particles below it are fixed), parking for the barriers of others.
    Returns False when the threads are to stop."""
    go = True
    last = -1
    since = 0
    polls = 0
    while True:
        if atomic_load(sync, ABORT) != 0:
            go = False
            break
        if _requested(sync):
            if not _park(sync, t, threads, particle, patience):
                go = False
                break
            continue
        ready = True
        for u in range(threads):
            if u != t and atomic_load(sync, _LINE * (u + 1) + _CUR) <= particle:
                ready = False
                break
        if ready:
            break
        stats[STAT_WAITS] += 1
        stalled, last, since, polls = _stalled(sync, threads, particle, patience, last, since,
                                               polls)
        if stalled:
            go = False
            break
    return go


@jit_inline
def _wait_parked(sync, t, threads, serial, particle, patience, stats):
    """Wait until every other thread has acknowledged the stop-the-world
    ``serial`` (or has finished). Returns False when the threads are to stop."""
    go = True
    last = -1
    since = 0
    polls = 0
    while True:
        if atomic_load(sync, ABORT) != 0:
            go = False
            break
        ready = True
        for u in range(threads):
            base = _LINE * (u + 1)
            if u != t and atomic_load(sync, base + _PARK) != serial \
                    and atomic_load(sync, base + _CUR) != NO_PARTICLE:
                ready = False
                break
        if ready:
            break
        stats[STAT_WAITS] += 1
        stalled, last, since, polls = _stalled(sync, threads, particle, patience, last, since,
                                               polls)
        if stalled:
            go = False
            break
    return go


@jit_inline
def _abort(sync, status, particle, extra):
    if atomic_load(sync, ABORT) == 0:
        sync[ABORT_STATUS] = status
        sync[ABORT_PARTICLE] = particle
        sync[ABORT_EXTRA] = extra
        atomic_store(sync, ABORT, 1)


# -- the worker of one strip -------------------------------------------------------------
@jit_nogil
def strip_worker(t, order, offsets, strip_lo, strip_hi, margin, first_new, insert_x, no_y,
                 positions, radii, supports, masks, in_surface, probe, heads, nexts, cell, ncx,
                 col_data, col_ids, col_count, col_x0, col_w, clamp, table, period, rmax, seed,
                 max_events, l_buf, l_buf_ids, l_c_ids, l_c_n, l_c_s, l_c_slot, l_path_xy,
                 l_path_info, l_path_count, l_rest, l_trace_counters, l_counters, no_xy,
                 no_info, no_count, sync, stats, patience):
    """Deposit the particles of strip ``t``: ``order[offsets[t]:offsets[t + 1]]``
    (increasing indices), against the packing that all the strips' threads
    share (the module's docstring gives the protocol).

    ``strip_lo``, ``strip_hi`` (T,) are the strips' edges in x (length
    units; -inf and +inf for a wall or a single strip), ``margin`` is
    :func:`table_margin`. ``heads`` (T, H) int32 and ``nexts`` (T, N) int32
    are the strips' own hash grids (:func:`fill_tables`); ``cell``, ``ncx``
    those of the engine's grid. The packing's arrays and ``insert_x``,
    ``first_new``, ``no_y`` (empty), ``table``, ``period``, ``rmax``,
    ``seed``, ``max_events`` are those of
    :func:`~btr.backend.deposit2d.trace`. ``l_*`` arrays have a leading
    axis of T: each thread's scratch (as
    :data:`~btr.backend.deposit2d.Scratch`), recorded path (P, 2), (P, 3),
    (3,), rest (1, 4), counters of one trace (3,) and the counters of its
    commits (3,): events, largest event count, candidates kept, as the
    kernel's. ``no_xy``, ``no_info``, ``no_count``: an empty path buffer.
    ``sync`` (:func:`sync_size`) int64 holds the shared indices (set up by
    the caller: CUR = FRONT = each strip's first particle or
    :data:`NO_PARTICLE`, the rest 0); ``stats`` (T, 4) int64 the
    ``STAT_*`` counts; ``patience`` the cycles a wait may see no progress.
    """
    threads = strip_lo.shape[0]
    ncol = col_count.shape[0]
    capacity = col_ids.shape[1]
    base = _LINE * (t + 1)
    buf = l_buf[t]
    buf_ids = l_buf_ids[t]
    c_ids = l_c_ids[t]
    c_n = l_c_n[t]
    c_s = l_c_s[t]
    c_slot = l_c_slot[t]
    path_xy = l_path_xy[t]
    path_info = l_path_info[t]
    path_count = l_path_count[t]
    rest = l_rest[t]
    traced = l_trace_counters[t]
    counters = l_counters[t]
    my_stats = stats[t]
    head = heads[t]
    nxt = nexts[t]
    lo = strip_lo[t]
    hi = strip_hi[t]
    inset = 2.0 * margin
    i = offsets[t]
    end = offsets[t + 1]
    while i < end:
        if atomic_load(sync, ABORT) != 0:
            break
        n = order[i]
        after = NO_PARTICLE
        if i + 1 < end:
            after = order[i + 1]
        if _requested(sync):
            if not _park(sync, t, threads, n, patience):
                break
            continue
        # classify: the path against the packing as it is
        path_count[0] = 0
        path_count[1] = 0
        path_count[2] = 0
        traced[0] = 0
        traced[1] = 0
        traced[2] = 0
        my_stats[STAT_TRACES] += 1
        status, _, _ = trace(
            n, n + 1, False, insert_x, no_y, first_new, positions, radii, supports, masks,
            in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count, col_x0,
            col_w, clamp, table, period, rmax, seed, max_events, buf, buf_ids, c_ids, c_n, c_s,
            c_slot, path_xy, path_info, path_count, traced, rest)
        interior = status == codes.OK and path_count[1] == 0 and threads > 1
        if threads == 1:
            interior = status == codes.OK
        if interior:
            interior = path_inside(path_xy, path_count[0], radii[n], rmax, col_w, lo, hi,
                                   inset, period)
        c = 0
        if interior:
            c = column_of(rest[0, 0], col_x0, col_w, ncol, clamp)
            interior = c >= 0 and c < ncol and col_count[c] < capacity
        if interior:
            if _requested(sync):
                my_stats[STAT_PARKED] += 1
                if not _park(sync, t, threads, n, patience):
                    break
                continue
            atomic_store(sync, base + _FRONT, after)
            wait = _wait_front(sync, t, threads, n, patience, my_stats)
            if wait == 1:
                my_stats[STAT_PARKED] += 1
                continue
            if wait == 2:
                break
            # commit: only this thread writes these columns, masks and cells
            if col_count[c] >= capacity:  # pragma: no cover - checked above, nothing else writes it
                _abort(sync, STALLED, n, c)
                break
            positions[n, 0] = rest[0, 0]
            positions[n, 1] = rest[0, 1]
            supports[n, 0] = int(rest[0, 2])
            supports[n, 1] = int(rest[0, 3])
            register_fixed(n, positions, radii, masks, in_surface, probe, head, nxt, cell, ncx,
                           col_data, col_ids, col_count, col_x0, col_w, clamp, table, period)
            counters[0] += traced[0]
            counters[1] = larger(counters[1], traced[1])
            counters[2] += traced[2]
            i += 1
            atomic_store(sync, base + _CUR, after)
            continue
        # a boundary particle: wait for every particle below it, then alone
        if not _wait_turn(sync, t, threads, n, patience, my_stats):
            break
        serial = atomic_load(sync, RELEASED) + 1
        atomic_store(sync, REQ, serial)
        if not _wait_parked(sync, t, threads, serial, n, patience, my_stats):
            break
        traced[0] = 0
        traced[1] = 0
        traced[2] = 0
        status, _, extra = trace(
            n, n + 1, False, insert_x, no_y, first_new, positions, radii, supports, masks,
            in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count, col_x0,
            col_w, clamp, table, period, rmax, seed, max_events, buf, buf_ids, c_ids, c_n, c_s,
            c_slot, no_xy, no_info, no_count, traced, rest)
        x = rest[0, 0]
        y = rest[0, 1]
        if status == codes.OK:
            c = column_of(x, col_x0, col_w, ncol, clamp)
            if c < 0 or c >= ncol:
                status = codes.GROW_RANGE
                extra = c
            elif col_count[c] >= capacity:
                status = codes.GROW_CAPACITY
                extra = c
        if status != codes.OK:
            # every particle below n is fixed, none above: stop at n (its
            # candidates counted, as the sequential kernel counts them)
            counters[2] += traced[2]
            _abort(sync, status, n, extra)
            atomic_store(sync, RELEASED, serial)
            break
        positions[n, 0] = x
        positions[n, 1] = y
        supports[n, 0] = int(rest[0, 2])
        supports[n, 1] = int(rest[0, 3])
        s = _strip_of(x, strip_lo, strip_hi, period)
        register_fixed(n, positions, radii, masks, in_surface, probe, heads[s], nexts[s], cell,
                       ncx, col_data, col_ids, col_count, col_x0, col_w, clamp, table, period)
        for u in range(threads):
            if u != s and in_table(x, strip_lo[u], strip_hi[u], margin, period):
                hash_insert(heads[u], nexts[u], n, x, y, cell, ncx)
        counters[0] += traced[0]
        counters[1] = larger(counters[1], traced[1])
        counters[2] += traced[2]
        my_stats[STAT_BOUNDARY] += 1
        # the others traced against the packing without n: they trace again
        for u in range(threads):
            if u != t:
                other = _LINE * (u + 1)
                atomic_store(sync, other + _FRONT, atomic_load(sync, other + _CUR))
        i += 1
        atomic_store(sync, base + _CUR, after)
        atomic_store(sync, base + _FRONT, after)
        atomic_store(sync, RELEASED, serial)
    if i >= end:
        atomic_store(sync, base + _CUR, NO_PARTICLE)
        atomic_store(sync, base + _FRONT, NO_PARTICLE)


# -- the hash grids ------------------------------------------------------------------------
@jit
def fill_tables(lo, hi, positions, strip_lo, strip_hi, margin, period, heads, nexts, cell, ncx):
    """Insert the fixed particles ``lo .. hi-1`` into the hash grid of every
    strip that holds them (:func:`in_table`)."""
    for n in range(lo, hi):
        x = positions[n, 0]
        y = positions[n, 1]
        for u in range(strip_lo.shape[0]):
            if in_table(x, strip_lo[u], strip_hi[u], margin, period):
                hash_insert(heads[u], nexts[u], n, x, y, cell, ncx)


@jit
def append_to_grid(lo, hi, positions, head, nxt, cell, ncx):
    """Insert particles ``lo .. hi-1`` into the engine's hash grid in index
    order: the grid the sequential kernel leaves."""
    for n in range(lo, hi):
        hash_insert(head, nxt, n, positions[n, 0], positions[n, 1], cell, ncx)
