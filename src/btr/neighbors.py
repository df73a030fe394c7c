"""Contact pairs from geometry alone (SciPy k-d tree), shared by the
validator and the analyses."""
import numpy as np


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
