"""Contact pairs from geometry alone (SciPy k-d tree), shared by the
validator and the analyses."""
import numpy as np
from scipy.spatial import cKDTree

from .containers import PeriodicBox


def _tree(points, radii, container):
    """k-d tree over the centres; periodic along x for a periodic box."""
    if isinstance(container, PeriodicBox):
        shifted = np.array(points)
        shifted[:, 0] = np.mod(shifted[:, 0], container.width)
        shifted[:, -1] -= shifted[:, -1].min()
        box = np.empty(points.shape[1])
        box[0] = container.width
        box[1:] = shifted[:, 1:].max(axis=0) + 4.0 * radii.max() + 1.0
        shifted = np.minimum(shifted, np.nextafter(box, 0))
        return cKDTree(shifted, boxsize=box), True
    return cKDTree(points), False


def contact_pairs(positions, radii, container, tol):
    """Pairs of particles whose gap is at most ``tol`` times their radius sum.

    Args:
        positions: ``(N, d)`` centres.
        radii: ``(N,)``.
        container: the packing's container (periodic boxes use the minimum image).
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
    tree, periodic = _tree(positions, radii, container)
    pairs = tree.query_pairs(2.0 * radii.max() * (1.0 + tol), output_type="ndarray")
    if pairs.size == 0:
        return empty
    i, j = pairs[:, 0], pairs[:, 1]
    delta = positions[j] - positions[i]
    if periodic:
        delta[:, 0] -= container.width * np.round(delta[:, 0] / container.width)
    dist = np.linalg.norm(delta, axis=1)
    rsum = radii[i] + radii[j]
    keep = dist <= rsum * (1.0 + tol)
    i, j, delta, dist, rsum = i[keep], j[keep], delta[keep], dist[keep], rsum[keep]
    return i, j, dist, rsum, delta / np.maximum(dist, 1e-300)[:, None]
