"""Contact pairs from geometry alone (SciPy k-d tree), shared by the
validator and the analyses."""
import numpy as np
from scipy.spatial import cKDTree

from .containers import PeriodicBox


def periods(container, dim):
    """The periods of the horizontal axes, ``(dim - 1,)`` (None entries for
    non-periodic axes), or None when the container is not periodic.

    A periodic box is periodic in x (period ``width``) and, in 3D, in y
    (period ``depth``; ``width`` when the box has no depth).
    """
    if not isinstance(container, PeriodicBox):
        return None
    container = container.for_dim(dim)
    if dim == 2:
        return np.array([float(container.width)])
    return np.array([float(container.width), float(container.depth)])


def _tree(points, radii, container):
    """k-d tree over the centres; periodic along x (3D: and y) for a
    periodic box. Returns the tree and the horizontal periods (or None)."""
    period = periods(container, points.shape[1])
    if period is None:
        return cKDTree(points), None
    lateral = period.size
    shifted = np.array(points)
    shifted[:, :lateral] = np.mod(shifted[:, :lateral], period)
    shifted[:, -1] -= shifted[:, -1].min()
    box = np.empty(points.shape[1])
    box[:lateral] = period
    # vertical: a "period" long enough that no pair wraps around
    box[lateral:] = shifted[:, lateral:].max(axis=0) + 4.0 * radii.max() + 1.0
    shifted = np.minimum(shifted, np.nextafter(box, 0))
    return cKDTree(shifted, boxsize=box), period


def contact_pairs(positions, radii, container, tol):
    """Pairs of particles whose gap is at most ``tol`` times their radius sum.

    Args:
        positions: ``(N, d)`` centres.
        radii: ``(N,)``.
        container: the packing's container (periodic boxes use the minimum
            image: in x in 2D, in x and y in 3D).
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
    tree, period = _tree(positions, radii, container)
    pairs = tree.query_pairs(2.0 * radii.max() * (1.0 + tol), output_type="ndarray")
    if pairs.size == 0:
        return empty
    i, j = pairs[:, 0], pairs[:, 1]
    delta = positions[j] - positions[i]
    if period is not None:
        lateral = period.size
        delta[:, :lateral] -= period * np.round(delta[:, :lateral] / period)
    dist = np.linalg.norm(delta, axis=1)
    rsum = radii[i] + radii[j]
    keep = dist <= rsum * (1.0 + tol)
    i, j, delta, dist, rsum = i[keep], j[keep], delta[keep], dist[keep], rsum[keep]
    return i, j, dist, rsum, delta / np.maximum(dist, 1e-300)[:, None]
