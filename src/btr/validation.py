"""Independent validation of a packing from its positions and radii alone.

Nothing here uses the engine's data structures or the recorded supports; the
neighbour search is SciPy's k-d tree. Checks:

* no two particles overlap by more than ``tol`` (relative to the radius sum);
* no particle reaches below the floor, through a wall (x walls; in 3D also
  the y walls of a box), or outside the periodic cell (x; in 3D also y);
* every particle is supported: it touches the floor, or the upward vertical
  lies in the cone of the contact normals from the walls and the particles
  deposited *before* it (in 2D: a contact on each side of its centre; exactly
  on top of another particle counts as balanced; in 3D: the distance from
  the upward unit vector to that cone is at most :data:`CONE_TOLERANCE`,
  decided exactly from single normals, pairs and triples).
"""
import json
from itertools import combinations

import numpy as np

from .containers import Box, PeriodicBox
from .neighbors import contact_pairs

#: default relative tolerance of the checks
DEFAULT_TOLERANCE = 1e-7


class ValidationReport:
    """Result of :func:`validate`.

    Attributes:
        ok: True when no problem was found.
        n: number of particles checked.
        counts: problems per kind (``overlap``, ``below_floor``, ``through_wall``,
            ``outside_cell``, ``unsupported``).
        problems: up to ``max_reports`` problems per kind, as dicts.
        max_overlap: largest relative overlap found (0 if none).
    """

    def __init__(self, n, counts, problems, max_overlap):
        self.n = n
        self.counts = counts
        self.problems = problems
        self.max_overlap = max_overlap
        self.ok = not any(counts.values())

    def to_dict(self):
        """JSON-ready form (what ``btr check --json`` prints)."""
        return {"ok": self.ok, "n": self.n, "counts": dict(self.counts),
                "max_overlap": self.max_overlap, "problems": list(self.problems)}

    def to_json(self):
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict(), indent=2)

    def lines(self):
        """Human-readable summary lines."""
        if self.ok:
            return [f"valid: {self.n} particles, no overlap, all supported "
                    f"(largest overlap {self.max_overlap:.2e})"]
        out = [f"INVALID: {self.n} particles; "
               + ", ".join(f"{k}: {v}" for k, v in self.counts.items() if v)]
        for problem in self.problems:
            out.append("  " + _describe(problem))
        return out


def _describe(problem):
    kind = problem["kind"]
    if kind == "overlap":
        i, j = problem["particles"]
        return f"overlap of particles {i} and {j} by {problem['amount']:.3e} of their radius sum"
    if kind == "unsupported":
        return f"particle {problem['particle']} is not supported"
    return f"particle {problem['particle']}: {kind.replace('_', ' ')} by {problem['amount']:.3e}"


def validate(packing, tol=DEFAULT_TOLERANCE, max_reports=20):
    """Check a packing; returns a :class:`ValidationReport`.

    Args:
        packing: a :class:`~btr.packing.Packing`.
        tol: relative tolerance for overlaps and contacts.
        max_reports: how many problems of each kind to list.
    """
    positions = np.asarray(packing.positions, dtype=float)
    radii = np.asarray(packing.radii, dtype=float)
    container = packing.container
    n, dim = positions.shape
    counts = {"overlap": 0, "below_floor": 0, "through_wall": 0, "outside_cell": 0,
              "unsupported": 0}
    problems = []

    def report(kind, indices, amounts=None):
        counts[kind] += int(len(indices))
        shown = [problem for problem in problems if problem["kind"] == kind]
        for position, index in enumerate(indices[: max(0, max_reports - len(shown))]):
            problem = {"kind": kind, "particle": int(index)}
            if amounts is not None:
                problem["amount"] = float(amounts[position])
            problems.append(problem)

    if n == 0:
        return ValidationReport(0, counts, problems, 0.0)
    height = positions[:, -1]
    depth = (radii - height) / radii
    bad = np.flatnonzero(depth > tol)
    report("below_floor", bad, depth[bad])
    container = container.for_dim(dim)
    if isinstance(container, Box):
        for axis, extent in _lateral_extents(container, dim):
            for side in (positions[:, axis], extent - positions[:, axis]):
                depth = (radii - side) / radii
                bad = np.flatnonzero(depth > tol)
                report("through_wall", bad, depth[bad])
    if isinstance(container, PeriodicBox):
        outside = np.zeros(n, dtype=bool)
        amount = np.zeros(n)
        for axis, extent in _lateral_extents(container, dim):
            x = positions[:, axis]
            out = (x < 0.0) | (x >= extent)
            amount = np.where(out, np.maximum(amount, np.where(x < 0, -x, x - extent)), amount)
            outside |= out
        bad = np.flatnonzero(outside)
        report("outside_cell", bad, amount[bad])

    i, j, dist, rsum, normal = contact_pairs(positions, radii, container, tol)
    overlap = (rsum - dist) / rsum
    max_overlap = float(max(overlap.max(initial=0.0), 0.0))
    bad = np.flatnonzero(overlap > tol)
    order = bad[np.argsort(-overlap[bad])]
    counts["overlap"] = int(bad.size)
    for k in order[:max_reports]:
        problems.append({"kind": "overlap", "particles": [int(i[k]), int(j[k])],
                         "amount": float(overlap[k])})

    supported = _supported(positions, radii, container, i, j, normal, tol)
    report("unsupported", np.flatnonzero(~supported))
    return ValidationReport(n, counts, problems, max_overlap)


def _lateral_extents(container, dim):
    """(axis, extent) of the walled or periodic horizontal axes of a box:
    x (width), and in 3D also y (depth)."""
    yield 0, float(container.width)
    if dim == 3:
        yield 1, float(container.for_dim(3).depth)


def _supported(positions, radii, container, i, j, normal, tol):
    """Boolean array: each particle rests on the floor or on earlier particles/walls."""
    n, dim = positions.shape
    on_floor = np.abs(positions[:, -1] - radii) <= tol * radii
    # the later particle of each pair rests on the earlier one; normal from support to it
    upper = np.maximum(i, j)
    sign = np.where(j > i, 1.0, -1.0)
    normals = normal * sign[:, None]
    rows = [upper]
    cols = [normals]
    if isinstance(container, Box):
        for axis, extent in _lateral_extents(container, dim):
            x = positions[:, axis]
            for touching, nx in ((np.abs(x - radii) <= tol * radii, 1.0),
                                 (np.abs(extent - x - radii) <= tol * radii, -1.0)):
                idx = np.flatnonzero(touching)
                wall = np.zeros((idx.size, dim))
                wall[:, axis] = nx
                rows.append(idx)
                cols.append(wall)
    rows = np.concatenate(rows)
    normals = np.concatenate(cols)
    if dim == 2:
        return on_floor | _supported_2d(n, rows, normals)
    return on_floor | _supported_cone(n, rows, normals, skip=on_floor)


def _supported_2d(n, rows, normals):
    """Up lies in the cone of two normals, one from each side (or one vertical)."""
    nx, ny = normals[:, 0], normals[:, 1]
    vertical = (np.abs(nx) <= 1e-9) & (ny > 0)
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
        in_cone = best_left + best_right >= -1e-9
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
