"""Kernels of the dynamic BTR drum (:mod:`btr.applications.drum`): the order
in which a step redeposits the particles, where they start (the turned
centres, one coordinate at a time: a step of 10^6 disks is bound by its
memory), and the check that the lift put every particle above those
redeposited before it on its vertical.

Plain functions over arrays; the deposition itself is the ordinary kernel.
"""
import numpy as np

from .jit import jit, jit_inline


@jit
def _push_rank(heap, size, item):
    """Push ``item`` onto the min-heap ``heap[:size]``; the new size."""
    heap[size] = item
    child = size
    while child > 0:
        parent = (child - 1) // 2
        if heap[child] < heap[parent]:
            heap[child], heap[parent] = heap[parent], heap[child]
            child = parent
        else:
            child = 0
    return size + 1


@jit
def _pop_rank(heap, size):
    """The smallest item of the min-heap ``heap[:size]`` and the new size."""
    top = heap[0]
    size -= 1
    heap[0] = heap[size]
    parent = 0
    while True:
        left = 2 * parent + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and heap[left + 1] < heap[left]:
            child = left + 1
        if heap[child] < heap[parent]:
            heap[child], heap[parent] = heap[parent], heap[child]
            parent = child
        else:
            break
    return top, size


@jit
def support_order(heights, supports):
    """The order of a redeposition that never places a particle before the
    particles that held it: a topological order of the graph in which
    particle ``i`` waits for the particles among ``supports[i]``, the lowest
    free particle first (ties by index).

    Args:
        heights: ``(N,)`` float64, the height of each particle where the step
            starts it.
        supports: ``(N, w)`` int64, the particles each one waits for (for the
            drum: its supports after the previous step); entries ``< 0``
            (markers: walls, the floor, none) impose nothing.

    Returns:
        ``(N,)`` int32, the particles in redeposition order. A cycle
        (impossible when every particle waits only for lower indices) is
        broken by height order, so every particle appears once.

    The work arrays take about 40 bytes a particle (with w = 2) besides the
    result: the drum's step is memory-bound at 10^6 particles, so counts are
    int8 and the order, the ranks, the heap and the carried lists int32
    (N < 2^31).
    """
    n, width = supports.shape
    waiting = np.zeros(n, dtype=np.int8)
    # the particles that wait for each one, as compressed rows: row s is
    # carried[start[s + 1]:start[s + 2]] once filled (start[s + 1] counts
    # up to the end of row s, and each fill steps it down, from the last
    # particle to the first: a row lists its particles by increasing index,
    # and no second copy of start is needed)
    start = np.zeros(n + 2, dtype=np.int64)
    for i in range(n):
        for k in range(width):
            s = supports[i, k]
            if s >= 0:
                waiting[i] += 1
                start[s + 1] += 1
    for s in range(n + 1):
        start[s + 1] += start[s]
    carried = np.empty(start[n + 1], dtype=np.int32)
    for i in range(n - 1, -1, -1):
        for k in range(width - 1, -1, -1):
            s = supports[i, k]
            if s >= 0:
                start[s + 1] -= 1
                carried[start[s + 1]] = i
    # the rank of each particle in (height, index) order: the lowest free
    # particle is the lowest rank, so the heap compares integers it holds,
    # not heights read at random
    by_rank = np.argsort(heights, kind="mergesort")  # stable: ties by index
    rank = np.empty(n, dtype=np.int32)
    for r in range(n):
        rank[by_rank[r]] = r
    # Most particles are free when their rank comes up (their supports are
    # lower): a sweep over the ranks finds those, and only the particles it
    # passed while they still waited go to the heap when they become free.
    # The next particle is the lower of the heap's top and the sweep's.
    heap = np.empty(n, dtype=np.int32)
    size = 0
    sweep = 0
    order = np.empty(n, dtype=np.int32)
    placed = np.zeros(n, dtype=np.bool_)
    count = 0
    while count < n:
        while sweep < n and (placed[by_rank[sweep]] or waiting[by_rank[sweep]] > 0):
            sweep += 1
        if size == 0 and sweep == n:
            # a cycle: release the lowest particle not yet placed
            lowest = 0
            while placed[by_rank[lowest]]:
                lowest += 1
            waiting[by_rank[lowest]] = 0
            size = _push_rank(heap, size, lowest)
        if size > 0 and (sweep == n or heap[0] < sweep):
            r, size = _pop_rank(heap, size)
        else:
            r = sweep
        item = by_rank[r]
        placed[item] = True
        order[count] = item
        count += 1
        for k in range(start[item + 1], start[item + 2]):
            child = carried[k]
            waiting[child] -= 1
            if waiting[child] == 0 and not placed[child] and rank[child] < sweep:
                size = _push_rank(heap, size, rank[child])
    return order


@jit_inline
def _turn(x, z, axis_x, axis_z, cos, sin):
    """The point ``(x, z)`` turned about ``(axis_x, axis_z)`` by the angle of
    ``cos``, ``sin``: the operations of :func:`btr.applications.drum.rotate`,
    in its order (so the same bits)."""
    dx = x - axis_x
    dz = z - axis_z
    return axis_x + cos * dx - sin * dz, axis_z + sin * dx + cos * dz


@jit
def turned_heights(positions, axis_x, axis_z, cos, sin):
    """The heights of the centres ``positions`` (N, d) turned about the
    horizontal axis through ``(axis_x, axis_z)`` by the angle of ``cos``,
    ``sin``: ``(N,)`` float64, the last column of
    :func:`btr.applications.drum.rotate` without its (N, d) copy."""
    n, dim = positions.shape
    heights = np.empty(n)
    for i in range(n):
        heights[i] = _turn(positions[i, 0], positions[i, dim - 1], axis_x, axis_z, cos, sin)[1]
    return heights


@jit
def turned_start_heights(positions, sequence, axis_x, axis_z, cos, sin, lift):
    """Where each particle of a drum step starts, in height: particle
    ``sequence[k]`` of ``positions`` (N, d) turned as in
    :func:`turned_heights` and lifted by ``lift``; ``(len(sequence),)``
    float64, in redeposition order."""
    dim = positions.shape[1]
    heights = np.empty(sequence.shape[0])
    for k in range(sequence.shape[0]):
        i = sequence[k]
        heights[k] = _turn(positions[i, 0], positions[i, dim - 1], axis_x, axis_z, cos,
                           sin)[1] + lift
    return heights


@jit
def turned_horizontal(positions, sequence, axis_x, axis_z, cos, sin):
    """Where each particle of a drum step starts, across: particle
    ``sequence[k]`` of ``positions`` (N, d) turned as in
    :func:`turned_heights`; ``(len(sequence), d - 1)`` float64 (the turned x,
    in 3D also the unchanged y), in redeposition order."""
    dim = positions.shape[1]
    horizontal = np.empty((sequence.shape[0], dim - 1))
    for k in range(sequence.shape[0]):
        i = sequence[k]
        horizontal[k, 0] = _turn(positions[i, 0], positions[i, dim - 1], axis_x, axis_z, cos,
                                 sin)[0]
        if dim == 3:
            horizontal[k, 1] = positions[i, 1]
    return horizontal


@jit
def lift_shortfall(start_horizontal, start_heights, positions, radii, vertical, cell,
                   period, tol):
    """The particles whose start lay below a particle redeposited before them
    on their vertical: for those the paper's fall from the lifted start and
    btr's fall from above the drum differ.

    Particle ``k`` (in redeposition order) starts at ``start[k]`` and falls
    straight down; it would pass through particle ``j < k`` (at its final
    place) if their horizontal distance is below ``r_j + r_k`` and the
    height where they would touch, ``z_j + sqrt((r_j + r_k)^2 - dx^2)``, is
    above the start.

    Args:
        start_horizontal: ``(N, d - 1)`` float64 and ``start_heights``
            ``(N,)`` float64: where each particle starts (x, in 3D y; its
            height), in redeposition order (:func:`turned_horizontal`,
            :func:`turned_start_heights`).
        positions: ``(N, d)`` float64, where each came to rest, same order.
        radii: ``(N,)`` float64, same order.
        vertical: index of the vertical coordinate (``d - 1``).
        cell: edge of the cubic cells (>= the largest diameter).
        period: the period of y in 3D (0: not periodic); with a period the
            cells along y wrap and distances take the minimum image.
        tol: relative contact tolerance (a touching particle is not above).

    Returns:
        ``(N,)`` bool, True for the particles whose lift was too small.
    """
    n, dim = positions.shape
    out = np.zeros(n, dtype=np.bool_)
    if n == 0:
        return out
    lo = np.empty(dim)
    hi = np.empty(dim)
    for a in range(dim):
        column = start_heights if a == vertical else start_horizontal[:, a]
        lo[a] = min(positions[:, a].min(), column.min())
        hi[a] = max(positions[:, a].max(), column.max())
    ncx = int((hi[0] - lo[0]) / cell) + 1
    ncz = int((hi[vertical] - lo[vertical]) / cell) + 1
    ncy = 1
    ycell = cell
    if dim == 3:
        if period > 0.0:
            lo[1] = 0.0
            ncy = max(int(period / cell), 1)
            ycell = period / ncy
        else:
            ncy = int((hi[1] - lo[1]) / cell) + 1
    # per column: the tallest top of the particles placed so far (a bound
    # that clears almost every particle at once) and its highest cell
    tallest = np.full(ncx * ncy, -np.inf)
    top_cell = np.full(ncx * ncy, -1, dtype=np.int64)
    head = np.full(ncx * ncy * ncz, -1, dtype=np.int64)
    members = np.full(n, -1, dtype=np.int32)  # int32: 4 bytes a particle less
    rmax = radii.max()
    for k in range(n):
        cy = min(int((start_horizontal[k, 1] - lo[1]) / ycell), ncy - 1) if dim == 3 else 0
        # the columns that a particle within r_k + rmax of the vertical may
        # lie in (the margin covers rounding)
        reach_x = (radii[k] + rmax) * (1.0 + tol)
        ix_lo = max(int((start_horizontal[k, 0] - reach_x - lo[0]) / cell), 0)
        ix_hi = min(int((start_horizontal[k, 0] + reach_x - lo[0]) / cell), ncx - 1)
        reach_y = min(int((radii[k] + rmax) / ycell) + 1, ncy // 2) if dim == 3 else 0
        # a particle j that the fall meets has z_j > start - r_j - r_k
        lowest = max(int((start_heights[k] - radii[k] - rmax - lo[vertical]) / cell), 0)
        for ix in range(ix_lo, ix_hi + 1):
            for jy in range(cy - reach_y, cy + reach_y + 1):
                iy = jy
                if period > 0.0:
                    iy = jy % ncy
                elif jy < 0 or jy >= ncy:
                    continue
                column = ix * ncy + iy
                if tallest[column] + radii[k] <= start_heights[k] or out[k]:
                    continue
                for iz in range(lowest, top_cell[column] + 1):
                    j = head[column * ncz + iz]
                    while j >= 0 and not out[k]:
                        s = radii[j] + radii[k]
                        d2 = (positions[j, 0] - start_horizontal[k, 0]) ** 2
                        if dim == 3:
                            dy = positions[j, 1] - start_horizontal[k, 1]
                            if period > 0.0:
                                dy -= period * np.round(dy / period)
                            d2 += dy * dy
                        # a particle it touches at the start (its supports,
                        # when it starts where it was) does not count
                        if d2 < s * s and positions[j, vertical] + np.sqrt(s * s - d2) \
                                > start_heights[k] + tol * s:
                            out[k] = True
                        j = members[j]
        px = int((positions[k, 0] - lo[0]) / cell)
        py = min(int((positions[k, 1] - lo[1]) / ycell), ncy - 1) if dim == 3 else 0
        pz = int((positions[k, vertical] - lo[vertical]) / cell)
        column = px * ncy + py
        key = column * ncz + pz
        members[k] = head[key]
        head[key] = k
        tallest[column] = max(tallest[column], positions[k, vertical] + radii[k])
        top_cell[column] = max(top_cell[column], pz)
    return out
