"""The surface set of a 3D packing: the spheres a further sphere can touch.

The 2D engine keeps its surface set while it deposits; the 3D engine does
not need one (its grid holds every sphere), so the flags are computed once
the packing is asked for, by the exact coverage test of
:mod:`btr.backend.coverage3d`.
"""
import numpy as np

from ..backend import codes
from ..backend.coverage3d import exposed_spheres
from ..containers import Box, PeriodicBox

#: relative shrink of the caps: a probe that just fits counts as touching
CAP_TOLERANCE = 1e-9
_INITIAL_CAPS = 128


def touchable(positions, radii, container, probe, witness=False):
    """Which spheres a sphere of radius ``probe`` can still touch.

    Args:
        positions: (N, 3) centres.
        radii: (N,) radii.
        container: the packing's container (walls of a box and the periods
            of a periodic box are taken into account).
        probe: radius of the probe sphere (> 0), usually the smallest
            radius still to come.
        witness: also return, for every touchable sphere, a probe centre
            that touches it and overlaps nothing (rows of buried spheres are
            NaN).

    Returns:
        ``(N,)`` bool, or ``(flags, points)`` with ``points`` (N, 3) when
        ``witness`` is set.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    n = radii.shape[0]
    flags = np.zeros(n, dtype=bool)
    points = np.full((n if witness else 0, 3), np.nan)
    if n == 0:
        return (flags, points) if witness else flags
    probe = float(probe)
    side = 2.0 * (float(radii.max()) + probe)
    kind = codes.OPEN
    width = depth = 0.0
    if isinstance(container, Box):
        kind = codes.BOX
        width, depth = float(container.width), float(container.depth)
    elif isinstance(container, PeriodicBox):
        kind = codes.PERIODIC
        width, depth = float(container.width), float(container.depth)
        positions = np.array(positions)
        positions[:, 0] = np.mod(positions[:, 0], width)
        positions[:, 1] = np.mod(positions[:, 1], depth)
    lo = positions.min(axis=0)
    extent = positions.max(axis=0) - lo
    if kind == codes.PERIODIC:
        lo[:2] = 0.0
        extent[:2] = (width, depth)
    # wider cells (still correct) when the particles are spread thinly
    while True:
        shape = np.maximum(1, np.floor(extent / side).astype(np.int64))
        if np.prod(shape.astype(float)) <= max(8.0 * n, 2.0 ** 20):
            break
        side *= 2.0
    size = extent / shape
    size[size < side] = side
    index = np.empty((n, 3), dtype=np.int64)
    for axis in range(3):
        index[:, axis] = np.clip(np.floor((positions[:, axis] - lo[axis]) / size[axis]),
                                 0, shape[axis] - 1)
    cell = (index[:, 0] * shape[1] + index[:, 1]) * shape[2] + index[:, 2]
    order = np.argsort(cell, kind="stable")
    cell_start = np.zeros(int(np.prod(shape)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell, minlength=cell_start.size - 1), out=cell_start[1:])
    capacity = _INITIAL_CAPS
    while True:
        caps = np.empty((capacity, 4))
        arcs = np.empty((capacity, 2))
        status = exposed_spheres(positions, radii, probe, order, cell_start, shape, lo, size,
                                 kind, width, depth, CAP_TOLERANCE, flags, points, caps, arcs)
        if status == 0:
            break
        capacity *= 2
    if witness:
        points[~flags] = np.nan
        return flags, points
    return flags
