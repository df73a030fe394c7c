"""Whether a particle or a body is supported by what was fixed before it.

One test for everything that needs it: :func:`btr.validate`, and the
operations that move particles and must decide whether a body can stay.
The input is the set of contact normals between a particle (or a body) and
what is fixed before it -- particles of earlier bodies, the floor, the
walls -- each a unit vector from the support towards the supported
particle:

* 2D: supported when it touches the floor, or when it has a contact on each
  side of its centre whose normals have the upward vertical in their cone
  (the steepest left and right slopes ``n_y / |n_x|`` sum to at least
  ``-SLOPE_TOLERANCE``); a contact exactly underneath (``|n_x| <=
  VERTICAL_TOLERANCE``) balances it alone;
* 3D: supported when it touches the floor, or when the distance from the
  upward unit vector to the cone of its normals is at most
  :data:`CONE_TOLERANCE`, decided exactly from single normals, pairs and
  triples.

The test uses the directions of the contact forces only: for a rigid body of
several particles it says whether the weight can be balanced by forces
along its contact normals, not whether their torques balance.

Example:
    >>> import numpy as np
    >>> from btr.stability import is_supported
    >>> s = np.sqrt(0.5)
    >>> is_supported(np.array([[s, s], [-s, s]]))       # resting in a groove
    True
    >>> is_supported(np.array([[s, s]]))                # on one side only
    False
    >>> is_supported(np.zeros((0, 3)), on_floor=True)
    True
"""
from itertools import combinations

import numpy as np

#: 2D: a normal with ``|n_x|`` at most this (and ``n_y > 0``) is vertical: a
#: particle exactly on top of another is balanced
VERTICAL_TOLERANCE = 1e-9
#: 2D: the steepest left and right slopes may sum to this much below zero
SLOPE_TOLERANCE = 1e-9


def supported(normals, rows, n, on_floor=None):
    """Which of ``n`` particles (or bodies) are supported.

    Args:
        normals: ``(M, d)`` unit contact normals, from the support towards the
            supported particle (d = 2 or 3); only contacts with what is fixed
            before the particle (earlier bodies, walls) belong here.
        rows: ``(M,)`` int, the particle (or body), ``0..n-1``, of each
            contact.
        n: number of particles (or bodies).
        on_floor: optional ``(n,)`` bool, those touching the floor (supported
            whatever their other contacts).

    Returns:
        ``(n,)`` bool.
    """
    normals = np.asarray(normals, dtype=float)
    rows = np.asarray(rows, dtype=np.int64)
    if normals.ndim != 2 or normals.shape[1] not in (2, 3) or rows.shape != normals.shape[:1]:
        raise ValueError("normals must have shape (M, 2) or (M, 3) and rows (M,)")
    floor = np.zeros(n, dtype=bool) if on_floor is None else np.asarray(on_floor, dtype=bool)
    if normals.shape[1] == 2:
        return floor | _supported_2d(n, rows, normals)
    return floor | _supported_cone(n, rows, normals, skip=floor)


def is_supported(normals, on_floor=False):
    """:func:`supported` for one particle or body: ``normals`` ``(M, d)``,
    its contact normals with what is fixed before it. Returns a bool."""
    normals = np.asarray(normals, dtype=float)
    rows = np.zeros(normals.shape[0], dtype=np.int64)
    return bool(supported(normals, rows, 1, np.array([bool(on_floor)]))[0])


def fixed_contacts(positions, radii, bodies, container, i, j, normal, tol):
    """The contacts of each body with what is fixed before it.

    Args:
        positions: ``(N, d)`` centres.
        radii: ``(N,)``.
        bodies: ``(N,)`` int, the body of each particle; a lower body index
            was fixed earlier.
        container: the :class:`~btr.containers.Container` (its boundaries).
        i, j, normal: the particle contacts, ``(P,)``, ``(P,)``, ``(P, d)``
            (unit vectors from i to j), as from
            :func:`btr.neighbors.contact_pairs`.
        tol: relative distance within which a particle touches a boundary.

    Returns:
        ``(normals, rows, on_floor)``: ``(M, d)`` normals from the support to
        the body, ``(M,)`` the body of each, and ``(B,)`` bool, the bodies
        with a particle on the floor; the input of :func:`supported`.
        Contacts inside a body are left out.
    """
    positions = np.asarray(positions, dtype=float)
    bodies = np.asarray(bodies, dtype=np.int64)
    dim = positions.shape[1]
    n_bodies = int(bodies[-1]) + 1 if bodies.size else 0
    body_i, body_j = bodies[i], bodies[j]
    between = body_i != body_j
    # the later body of each pair rests on the earlier one
    upper = np.maximum(body_i, body_j)[between]
    sign = np.where(body_j > body_i, 1.0, -1.0)[between]
    rows = [upper]
    cols = [normal[between] * sign[:, None]]
    on_floor = np.zeros(n_bodies, dtype=bool)
    for boundary in container.for_dim(dim).boundaries(dim):
        touching = np.abs(boundary.distance(positions) - radii) <= tol * radii
        idx = np.flatnonzero(touching)
        if boundary.is_floor:
            on_floor[bodies[idx]] = True
            continue
        rows.append(bodies[idx])
        cols.append(boundary.normal_at(positions[idx]))
    return np.concatenate(cols), np.concatenate(rows), on_floor


def _supported_2d(n, rows, normals):
    """2D: up lies in the cone of two normals, one from each side (or one
    vertical): the steepest support on the left and the steepest on the
    right have slopes (``n_y / |n_x|``) summing to at least
    :data:`SLOPE_TOLERANCE` below zero."""
    nx, ny = normals[:, 0], normals[:, 1]
    vertical = (np.abs(nx) <= VERTICAL_TOLERANCE) & (ny > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(np.abs(nx) > 1e-12, ny / np.abs(nx), np.inf)
    best_left = np.full(n, -np.inf)   # supports left of the centre (normal points right)
    best_right = np.full(n, -np.inf)
    left = nx >= 0
    np.maximum.at(best_left, rows[left], slope[left])
    np.maximum.at(best_right, rows[~left], slope[~left])
    balanced = np.zeros(n, dtype=bool)
    balanced[rows[vertical]] = True
    both_sides = (best_left > -np.inf) & (best_right > -np.inf)
    with np.errstate(invalid="ignore"):
        in_cone = best_left + best_right >= -SLOPE_TOLERANCE
    return balanced | (both_sides & in_cone)


#: largest distance from the upward unit vector to the cone of the contact
#: normals that still counts as supported (3D)
CONE_TOLERANCE = 1e-7
#: triples of normals with a smaller determinant are treated as coplanar
#: (their cone is the union of the cones of their pairs up to about this)
_FLAT_TRIPLE = 1e-8
#: pairs with a smaller squared cross product are treated as parallel
_PARALLEL_PAIR = 1e-16
#: how many (particle, subset) combinations one vectorised step handles
_CHUNK = 1 << 19


def _supported_cone(n, rows, normals, skip=None, tol=CONE_TOLERANCE):
    """3D: is the upward vertical ``up`` within ``tol`` of the cone spanned
    by each particle's contact normals (frictionless equilibrium under
    gravity)?

    Exact, without an optimiser: by Caratheodory's theorem the point of the
    cone nearest to ``up`` lies in the cone of one normal, of two, or of
    three linearly independent normals, so the distance from ``up`` to the
    cone is the smallest of

    * one normal ``m`` with ``m_z > 0``: its horizontal length;
    * a pair whose plane's projection of ``up`` has non-negative
      coefficients: the distance of ``up`` to the plane;
    * a triple with ``up`` = non-negative combination: 0.

    Slightly negative coefficients ``c`` are accepted when the distance
    bound ``(plane distance) + sum(max(-c, 0))`` stays within ``tol``, so a
    particle passes exactly when the distance from ``up`` to its cone is at
    most ``tol`` (the residual of a non-negative least-squares fit), up to
    round-off in nearly degenerate subsets. Particles are grouped by their
    number of contacts and every subset is tested in vectorised steps.

    Args:
        n: number of particles.
        rows: ``(M,)`` particle of each contact.
        normals: ``(M, 3)`` unit normals from the support to the particle.
        skip: optional ``(n,)`` bool, particles known to be supported.
    """
    out = np.zeros(n, dtype=bool) if skip is None else np.array(skip, dtype=bool)
    if rows.size == 0:
        return out
    horizontal = np.hypot(normals[:, 0], normals[:, 1])
    single = (normals[:, 2] > 0) & (horizontal <= tol)
    out[rows[single]] = True
    keep = ~out[rows]
    rows, normals = rows[keep], normals[keep]
    order = np.argsort(rows, kind="stable")
    rows, normals = rows[order], normals[order]
    counts = np.bincount(rows, minlength=n)
    starts = np.concatenate([[0], np.cumsum(counts)])
    for k in np.unique(counts[counts >= 2]):
        particles = np.flatnonzero(counts == k)
        pairs = np.array(list(combinations(range(k), 2)))
        triples = np.array(list(combinations(range(k), 3))) if k >= 3 \
            else np.zeros((0, 3), dtype=int)
        step = max(1, _CHUNK // (len(pairs) + len(triples)))
        for first in range(0, particles.size, step):
            chunk = particles[first:first + step]
            block = normals[starts[chunk][:, None] + np.arange(k)]  # (m, k, 3)
            found = np.zeros(chunk.size, dtype=bool)
            if len(triples):
                found = _triple_in_cone(block, triples, tol)
            rest = ~found
            if rest.any():
                found[rest] = _pair_in_cone(block[rest], pairs, tol)
            out[chunk[found]] = True
    return out


def _negative_part(*coefficients):
    return sum(np.maximum(-c, 0.0) for c in coefficients)


def _triple_in_cone(block, triples, tol):
    """(m,) bool: some triple of the ``(m, k, 3)`` normals has ``up`` in
    its cone (Cramer's rule; coefficient k is (a x b)_z / det)."""
    a, b, c = (block[:, triples[:, s]] for s in range(3))  # (m, T, 3)
    bc = np.cross(b, c)
    det = np.einsum("mtk,mtk->mt", a, bc)
    flat = np.abs(det) <= _FLAT_TRIPLE
    det = np.where(flat, 1.0, det)
    ca = bc[..., 2] / det
    cb = (c[..., 0] * a[..., 1] - c[..., 1] * a[..., 0]) / det
    cc = (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]) / det
    good = ~flat & (_negative_part(ca, cb, cc) <= tol)
    return good.any(axis=1)


def _pair_in_cone(block, pairs, tol):
    """(m,) bool: some pair of the ``(m, k, 3)`` normals has ``up`` within
    ``tol`` of its (two-dimensional) cone."""
    a, b = block[:, pairs[:, 0]], block[:, pairs[:, 1]]  # (m, P, 3)
    m = np.cross(a, b)
    m2 = np.einsum("mpk,mpk->mp", m, m)
    parallel = m2 <= _PARALLEL_PAIR
    m2 = np.where(parallel, 1.0, m2)
    # projection of up on the plane = ca a + cb b
    ca = (b[..., 0] * m[..., 1] - b[..., 1] * m[..., 0]) / m2
    cb = (a[..., 1] * m[..., 0] - a[..., 0] * m[..., 1]) / m2
    plane = np.abs(m[..., 2]) / np.sqrt(m2)
    good = ~parallel & (plane + _negative_part(ca, cb) <= tol)
    return good.any(axis=1)
