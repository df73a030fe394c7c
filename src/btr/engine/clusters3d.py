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

from ..backend import cluster3d, codes
from ..backend.spatial3d import grid_build, grid_insert
from ..containers import Drum
from ..errors import ConfigurationError, DepositionError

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
    _check_container(container)
    positions = np.asarray(positions)
    if positions.dtype != np.float64 or not positions.flags.c_contiguous:
        raise ConfigurationError("positions must be a C-contiguous float64 (N, 3) array")
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    body_start = np.ascontiguousarray(body_start, dtype=np.int64)
    insert = np.ascontiguousarray(insert, dtype=np.float64).reshape(-1, 2)
    total = radii.shape[0]
    n_bodies = body_start.shape[0] - 1
    if n_bodies <= 0:
        return (np.full((0, 3, 2), codes.NONE, dtype=np.int64),
                np.full((total - n_fixed, 3), codes.NONE, dtype=np.int64), 0)
    offsets = np.zeros((total, 3))
    offsets[n_fixed:] = positions[n_fixed:]
    rmax = float(radii.max())
    probe = float(radii.min())
    access = np.zeros(total, dtype=np.bool_)
    access[n_fixed:] = accessible_rows(offsets[n_fixed:], radii[n_fixed:],
                                       body_start - n_fixed, probe)
    periods = container.kernel_periods(3)
    reach = np.sqrt((offsets[n_fixed:] ** 2).sum(axis=1)) + radii[n_fixed:]
    extent = float(reach.max())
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
    counters = np.zeros(2, dtype=np.int64)
    counters[1] = int(np.floor(positions[:n_fixed, 2].max() / cell[2])) if n_fixed else -1
    body_supports = np.full((n_bodies, 3, 2), codes.NONE, dtype=np.int64)
    supports = np.full((total - n_fixed, 3), codes.NONE, dtype=np.int64)
    buffer = np.empty(_INITIAL_BUFFER, dtype=np.int32)
    first = 0
    while True:
        status, body, extra = cluster3d.deposit_clusters(
            positions, radii, offsets, access, body_start, insert, first, xyzr, head, links,
            top, cell, ncx, ncy, float(periods[0]), float(periods[1]), table,
            np.uint64(seed), int(max_events), buffer, body_supports, supports, counters)
        if status == codes.OK:
            break
        if status == codes.BUFFER_FULL:
            buffer = np.empty(2 * buffer.shape[0], dtype=np.int32)
            first = body
            continue
        row = int(body_start[body])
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
    return body_supports, supports, int(counters[0])


def cluster_is_stable3d(container, positions, radii, rows, n_before):
    """Whether the body made of ``rows`` is held: no feasible fall, pivot or
    hinge lowers its centre of mass, with respect to the spheres
    ``0 .. n_before - 1`` and the container (the kernel's own decision, with
    every sphere of the body tested and every earlier sphere, brute force).

    Args:
        container: the container.
        positions: (N, 3) centres (periodic axes folded or not).
        radii: (N,) radii.
        rows: int array, the body's rows.
        n_before: the spheres fixed before the body.

    Returns:
        bool.
    """
    _check_container(container)
    periods = container.kernel_periods(3)
    motion = np.empty(9)
    kind = cluster3d.stable_check(np.ascontiguousarray(positions, dtype=np.float64),
                                  np.ascontiguousarray(radii, dtype=np.float64),
                                  np.ascontiguousarray(rows, dtype=np.int64), int(n_before),
                                  container.kernel_table(3), float(periods[0]),
                                  float(periods[1]), np.uint64(0), motion)
    return bool(kind == codes.STABLE)
