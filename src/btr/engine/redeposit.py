"""Sequential deposition of a given list of particles into an empty
container, in a given order: the BTR step of the dynamic drum (and of any
application that moves every particle and lets them settle again).

It drives the ordinary kernels (:class:`~btr.engine.engine2d.Engine2D`,
:class:`~btr.engine.engine3d.Engine3D`); nothing here is specific to a
container.
"""
import numpy as np

from ..backend import codes
from ..errors import ConfigurationError
from .engine2d import Engine2D
from .engine3d import Engine3D


def redeposit(container, radii, insert, seed, max_events, dim=2, heights=None, fitted=False):
    """Deposit the particles ``0 .. N-1`` one after the other, particle ``k``
    entering above the container at ``insert[k]`` (or, with ``heights``,
    starting at the height ``heights[k]`` there) and falling onto the
    particles ``0 .. k-1``.

    Args:
        container: a :class:`~btr.containers.Container` (bounded: the
            positions come back in the container's own frame).
        radii: ``(N,)`` float64, in deposition order.
        insert: ``(N,)`` (2D: x) or ``(N, 2)`` (3D: x, y) float64, where each
            particle enters; fitted into the container here (unless
            ``fitted``).
        seed: uint64 engine seed (tie-breaking draws).
        max_events: bound on the falls and rolls of one particle.
        dim: 2 or 3.
        heights: ``(N,)`` start heights (a start that overlaps a particle
            already placed is raised to the first clear height above it on
            its vertical, and one above the top of a drum enters there), or
            None: from above.
        fitted: ``insert`` is already fitted into the container
            (``container.fit``) and used as it is, without a copy.

    Returns:
        ``(positions (N, d), supports (N, d) int64, surface (N,) bool or None
        (3D: computed on demand), events)``.
    """
    if not container.bounded:
        raise ConfigurationError("a redeposition needs a bounded container")
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    n = radii.shape[0]
    positions = np.zeros((n, dim))
    supports = np.full((n, dim), codes.NONE, dtype=np.int64)
    if n == 0:
        return positions, supports, np.zeros(0, dtype=bool) if dim == 2 else None, 0
    rmax = float(radii.max())
    container.check_radius(rmax, dim)
    points = np.ascontiguousarray(insert if fitted else container.fit(insert, radii, dim),
                                  dtype=np.float64)
    start = None
    if heights is not None:
        start = np.ascontiguousarray(heights, dtype=np.float64)
        if start.shape != (n,):
            raise ConfigurationError(f"{n} particles need {n} start heights, got an array of "
                                     f"shape {start.shape}")
        if not np.isfinite(start).all():
            raise ConfigurationError("the start heights must be finite")
    if dim == 2:
        engine = Engine2D(container, positions, radii, supports, 0, float(radii.min()), rmax,
                          seed)
        engine.run(points, 0, n, max_events, start)
        return positions, supports, engine.in_surface, engine.events
    engine = Engine3D(container, positions, radii, supports, 0, rmax, seed)
    engine.run(points, 0, n, max_events, start)
    return positions, supports, None, engine.events
