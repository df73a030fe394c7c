"""The surface set of a 3D packing: the spheres a further sphere can touch.

The 2D engine keeps its surface set while it deposits; the 3D engine does
not need one (its grid holds every sphere), so the flags are computed once
the packing is asked for, by the exact coverage test of
:mod:`btr.backend.coverage3d`.
"""
import numpy as np

from .._checks import positive_finite
from ..backend.coverage3d import exposed_spheres
from ..containers import fold
from ..errors import ConfigurationError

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

    Raises:
        ConfigurationError: for a probe that is not a positive number or
            positions that are not (N, 3).

    Example:
        >>> import numpy as np
        >>> from btr.containers import OpenFloor
        >>> stack = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 3.0]])
        >>> touchable(stack, np.ones(2), OpenFloor(), probe=1.0).tolist()
        [True, True]
    """
    probe = positive_finite(probe, "probe")
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    n = radii.shape[0]
    if positions.shape != (n, 3):
        raise ConfigurationError(f"positions must have shape ({n}, 3), got {positions.shape}")
    flags = np.zeros(n, dtype=bool)
    points = np.full((n if witness else 0, 3), np.nan)
    if n == 0:
        return (flags, points) if witness else flags
    side = 2.0 * (float(radii.max()) + probe)
    table = container.kernel_table(3)
    periods = container.kernel_periods(3)
    if container.periodic:
        positions = np.array(positions)
        for axis, period in enumerate(periods[:2]):
            if period > 0:
                positions[:, axis] = fold(positions[:, axis], period)
    lo = positions.min(axis=0)
    extent = positions.max(axis=0) - lo
    for axis, period in enumerate(periods[:2]):
        if period > 0:
            lo[axis] = 0.0
            extent[axis] = period
    # wider cells (still correct) when the particles are spread thinly
    while True:
        shape = np.maximum(1, np.floor(extent / side).astype(np.int64))
        if np.prod(shape.astype(float)) <= max(8.0 * n, 2.0 ** 20):
            break
        side *= 2.0
    size = extent / shape
    size[size < side] = side
    cell = np.zeros(n, dtype=np.int64)
    for axis in range(3):
        index = np.floor((positions[:, axis] - lo[axis]) / size[axis]).astype(np.int64)
        cell = cell * shape[axis] + np.clip(index, 0, shape[axis] - 1)
    order = np.argsort(cell, kind="stable")
    cell_start = np.zeros(int(np.prod(shape)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell, minlength=cell_start.size - 1), out=cell_start[1:])
    capacity = _INITIAL_CAPS
    while True:
        caps = np.empty((capacity, 4))
        arcs = np.empty((capacity, 2))
        status = exposed_spheres(positions, radii, probe, order, cell_start, shape, lo, size,
                                 table, float(periods[0]), float(periods[1]), CAP_TOLERANCE,
                                 flags, points, caps, arcs)
        if status == 0:
            break
        capacity *= 2
    if witness:
        points[~flags] = np.nan
        return flags, points
    return flags
