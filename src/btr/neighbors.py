"""Contact pairs from geometry alone (SciPy k-d tree), shared by the
validator and the analyses."""
import math

import numpy as np

from .backend.jit import jit, jit_inline


def _tree(points, radii, container):
    """k-d tree over the centres ``points`` (N, d), periodic along every
    horizontal axis the container repeats (:meth:`~btr.containers.Container.periods`).

    Returns:
        ``(tree, periods)``: the tree and the horizontal periods, shape
        (d - 1,), 0 for an axis that is not periodic; None when none is.
    """
    # SciPy is imported on the first contact search, not with btr
    from scipy.spatial import cKDTree

    dim = points.shape[1]
    periods = container.for_dim(dim).periods(dim)
    if not np.any(periods > 0):
        return cKDTree(points), None
    periodic = np.append(periods > 0, False)    # the vertical axis never is
    shifted = np.array(points)
    shifted[:, periodic] = np.mod(shifted[:, periodic], periods[periodic[:-1]])
    shifted[:, ~periodic] -= shifted[:, ~periodic].min(axis=0)
    box = np.empty(dim)
    box[periodic] = periods[periodic[:-1]]
    # other axes: a "period" long enough that no pair wraps around
    box[~periodic] = shifted[:, ~periodic].max(axis=0) + 4.0 * radii.max() + 1.0
    shifted = np.minimum(shifted, np.nextafter(box, 0))
    return cKDTree(shifted, boxsize=box), periods


def contact_pairs(positions, radii, container, tol):
    """Pairs of particles whose gap is at most ``tol`` times their radius sum.

    Args:
        positions: ``(N, d)`` centres.
        radii: ``(N,)``.
        container: the packing's container (the minimum image along every
            periodic horizontal axis, :meth:`~btr.containers.Container.periods`).
        tol: relative gap tolerance.

    Returns:
        ``(i, j, distance, radius_sum, normal)`` with ``i < j``, the centre
        distance, ``r_i + r_j`` and the unit vectors from i to j, ``(M, d)``.
    """
    positions = np.asarray(positions, dtype=float)
    radii = np.asarray(radii, dtype=float)
    dim = positions.shape[1]
    empty = (np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0), np.zeros((0, dim)))
    if positions.shape[0] < 2:
        return empty
    tree, periods = _tree(positions, radii, container)
    pairs = tree.query_pairs(2.0 * radii.max() * (1.0 + tol), output_type="ndarray")
    if pairs.size == 0:
        return empty
    i, j = pairs[:, 0], pairs[:, 1]
    delta = positions[j] - positions[i]
    if periods is not None:
        for axis in np.flatnonzero(periods > 0):
            delta[:, axis] -= periods[axis] * np.round(delta[:, axis] / periods[axis])
    dist = np.linalg.norm(delta, axis=1)
    rsum = radii[i] + radii[j]
    keep = dist <= rsum * (1.0 + tol)
    i, j, delta, dist, rsum = i[keep], j[keep], delta[keep], dist[keep], rsum[keep]
    return i, j, dist, rsum, delta / np.maximum(dist, 1e-300)[:, None]


# --- blockwise search over a cell grid (packings larger than memory allows
# for a k-d tree and all pairs at once) --------------------------------------

#: at most this many grid cells per particle (larger cells where the extent
#: would need more): the grid costs at most 8 bytes a particle
MAX_CELLS_PER_PARTICLE = 1.0


class CellGrid:
    """Particles sorted into a grid of cells at least ``reach`` wide, for
    :meth:`earlier_contacts`: the contacts of a block of rows with the rows
    before them, found in the 3**d cells around each particle.

    Costs 4 bytes a particle (the order, int32) and at most 8 a particle
    (the cell starts) beyond the positions and radii, which it does not copy.

    Args:
        positions: ``(N, d)`` centres (may be memory-mapped).
        radii: ``(N,)``.
        container: the packing's container: the minimum image along every
            periodic horizontal axis, as :func:`contact_pairs`.
        tol: relative gap tolerance of the contacts.
    """

    def __init__(self, positions, radii, container, tol):
        self.positions = positions
        self.radii = radii
        self.tol = float(tol)
        n, dim = positions.shape
        self.dim = dim
        periods = np.zeros(dim)
        periods[:dim - 1] = container.for_dim(dim).periods(dim)
        self.periods = periods
        rmax = float(radii.max()) if n else 1.0
        reach = 2.0 * rmax * (1.0 + self.tol)
        lo = np.zeros(dim)
        hi = np.zeros(dim)
        for axis in range(dim):
            if periods[axis] > 0:
                hi[axis] = periods[axis]
            else:
                column = positions[:, axis]
                lo[axis], hi[axis] = float(column.min()), float(column.max())
        side = reach
        while True:
            shape = self._shape(lo, hi, side)
            if np.prod(shape.astype(float)) <= max(MAX_CELLS_PER_PARTICLE * n, 64.0):
                break
            side *= 1.25
        self.lo = lo
        self.shape = shape
        self.side = np.where(periods > 0, periods / shape, side)
        n_cells = int(np.prod(shape))
        self.starts = np.zeros(n_cells + 1, dtype=np.int64)
        self.order = np.empty(n, dtype=np.int32 if n < 2 ** 31 else np.int64)
        _fill_grid(positions, self.lo, self.side, self.shape, self.periods, self.starts,
                   self.order)

    def _shape(self, lo, hi, side):
        shape = np.empty(self.dim, dtype=np.int64)
        for axis in range(self.dim):
            if self.periods[axis] > 0:
                shape[axis] = max(1, int(self.periods[axis] // side))
            else:
                shape[axis] = int((hi[axis] - lo[axis]) // side) + 1
        return shape

    def earlier_contacts(self, start, stop):
        """The contacts of rows ``start..stop-1`` with earlier rows.

        Returns:
            ``(i, j, distance, radius_sum, normal)`` as :func:`contact_pairs`,
            ``i < j``, ``start <= j < stop``, computed as it does (the same
            pairs and values for the pairs it finds), ordered by ``j`` then
            ``i``.
        """
        dim = self.dim
        counts = np.zeros(stop - start, dtype=np.int64)
        _candidates(self.positions, self.radii, self.lo, self.side, self.shape, self.periods,
                    self.starts, self.order, self.tol, start, stop, counts,
                    np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64), False)
        total = int(counts.sum())
        i = np.empty(total, dtype=np.int64)
        j = np.empty(total, dtype=np.int64)
        _candidates(self.positions, self.radii, self.lo, self.side, self.shape, self.periods,
                    self.starts, self.order, self.tol, start, stop, counts, i, j, True)
        # the same arithmetic as contact_pairs, on the candidates
        delta = np.asarray(self.positions[j], dtype=float) - np.asarray(self.positions[i],
                                                                         dtype=float)
        periods = self.periods[:dim - 1]
        for axis in np.flatnonzero(periods > 0):
            delta[:, axis] -= periods[axis] * np.round(delta[:, axis] / periods[axis])
        dist = np.linalg.norm(delta, axis=1)
        radii_i = np.asarray(self.radii[i], dtype=float)
        radii_j = np.asarray(self.radii[j], dtype=float)
        rsum = radii_i + radii_j
        keep = dist <= rsum * (1.0 + self.tol)
        i, j, delta, dist, rsum = i[keep], j[keep], delta[keep], dist[keep], rsum[keep]
        order = np.lexsort((i, j))
        i, j, delta, dist, rsum = i[order], j[order], delta[order], dist[order], rsum[order]
        return i, j, dist, rsum, delta / np.maximum(dist, 1e-300)[:, None]


@jit_inline
def _cell_coordinate(x, lo, side, extent, period):
    if period > 0.0:
        x = x - period * math.floor(x / period)
        c = int(x // side)
    else:
        c = int((x - lo) // side)
    return min(max(c, 0), extent - 1)


@jit
def _fill_grid(positions, lo, side, shape, periods, starts, order):
    # a counting sort; the cells are computed twice rather than stored (8
    # bytes a particle less)
    n = positions.shape[0]
    for p in range(n):
        starts[_cell_of(positions, p, lo, side, shape, periods) + 1] += 1
    for c in range(starts.shape[0] - 1):
        starts[c + 1] += starts[c]
    for p in range(n):
        cell = _cell_of(positions, p, lo, side, shape, periods)
        order[starts[cell]] = p
        starts[cell] += 1
    # each start has moved to the next cell's start: shift back
    for c in range(starts.shape[0] - 1, 0, -1):
        starts[c] = starts[c - 1]
    starts[0] = 0


@jit_inline
def _cell_of(positions, p, lo, side, shape, periods):
    cell = 0
    for axis in range(positions.shape[1]):
        c = _cell_coordinate(positions[p, axis], lo[axis], side[axis], shape[axis],
                             periods[axis])
        cell = cell * shape[axis] + c
    return cell


@jit
def _candidates(positions, radii, lo, side, shape, periods, starts, order, tol, start, stop,
                counts, out_i, out_j, write):
    """Pairs (q, p), q < p, start <= p < stop, in neighbouring cells and
    within the contact distance up to a relative margin (the exact test is
    the caller's). First pass (``write`` False) counts per p, the second
    writes (row p's pairs at the offset of the counts before it)."""
    dim = positions.shape[1]
    offset = 0
    own = np.empty(3, dtype=np.int64)
    low = np.empty(3, dtype=np.int64)
    high = np.empty(3, dtype=np.int64)
    for p in range(start, stop):
        for axis in range(dim):
            own[axis] = _cell_coordinate(positions[p, axis], lo[axis], side[axis], shape[axis],
                                         periods[axis])
            if periods[axis] > 0.0 and shape[axis] < 3:
                low[axis] = 0
                high[axis] = shape[axis] - 1
            elif periods[axis] > 0.0:
                low[axis] = own[axis] - 1
                high[axis] = own[axis] + 1
            else:
                low[axis] = max(own[axis] - 1, 0)
                high[axis] = min(own[axis] + 1, shape[axis] - 1)
        found = 0
        a = low[0]
        while a <= high[0]:
            b = low[1]
            while b <= high[1]:
                c = low[2] if dim == 3 else 0
                c_high = high[2] if dim == 3 else 0
                while c <= c_high:
                    ca = a % shape[0] if periods[0] > 0.0 and shape[0] >= 3 else a
                    cb = b % shape[1] if periods[1] > 0.0 and shape[1] >= 3 else b
                    cell = ca * shape[1] + cb
                    if dim == 3:
                        cc = c % shape[2] if periods[2] > 0.0 and shape[2] >= 3 else c
                        cell = cell * shape[2] + cc
                    for k in range(starts[cell], starts[cell + 1]):
                        q = order[k]
                        if q >= p:
                            continue
                        dist2 = 0.0
                        for axis in range(dim):
                            d = positions[p, axis] - positions[q, axis]
                            if periods[axis] > 0.0:
                                d -= periods[axis] * math.floor(d / periods[axis] + 0.5)
                            dist2 += d * d
                        limit = (radii[p] + radii[q]) * (1.0 + tol)
                        # a relative margin: the caller's exact test decides
                        if dist2 <= limit * limit * (1.0 + 1e-9):
                            if write:
                                out_i[offset + found] = q
                                out_j[offset + found] = p
                            found += 1
                    c += 1
                b += 1
            a += 1
        if write:
            offset += counts[p - start]
        else:
            counts[p - start] = found
