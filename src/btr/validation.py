"""Independent validation of a packing from its positions and radii alone.

Nothing here uses the engine's data structures or the recorded supports; the
neighbour search is SciPy's k-d tree. Checks:

* no two particles overlap by more than ``tol`` (relative to the radius sum);
* no particle reaches below the floor, through a wall, or outside the
  periodic cell;
* every particle is supported: it touches the floor, or the upward vertical
  lies in the cone of the contact normals from the walls and the particles
  deposited *before* it (in 2D: a contact on each side of its centre; exactly
  on top of another particle counts as balanced).
"""
import json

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
    if isinstance(container, Box):
        for side in (positions[:, 0], container.width - positions[:, 0]):
            depth = (radii - side) / radii
            bad = np.flatnonzero(depth > tol)
            report("through_wall", bad, depth[bad])
    if isinstance(container, PeriodicBox):
        x = positions[:, 0]
        bad = np.flatnonzero((x < 0.0) | (x >= container.width))
        report("outside_cell", bad, np.where(x[bad] < 0, -x[bad], x[bad] - container.width))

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
        x = positions[:, 0]
        for touching, nx in ((np.abs(x - radii) <= tol * radii, 1.0),
                             (np.abs(container.width - x - radii) <= tol * radii, -1.0)):
            idx = np.flatnonzero(touching)
            wall = np.zeros((idx.size, dim))
            wall[:, 0] = nx
            rows.append(idx)
            cols.append(wall)
    rows = np.concatenate(rows)
    normals = np.concatenate(cols)
    if dim == 2:
        return on_floor | _supported_2d(n, rows, normals)
    return on_floor | _supported_cone(n, rows, normals)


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


def _supported_cone(n, rows, normals):
    """General dimension: non-negative least squares of up on the normals."""
    from scipy.optimize import nnls

    dim = normals.shape[1]
    up = np.zeros(dim)
    up[-1] = 1.0
    order = np.argsort(rows, kind="stable")
    rows = rows[order]
    normals = normals[order]
    starts = np.searchsorted(rows, np.arange(n + 1))
    out = np.zeros(n, dtype=bool)
    for particle in range(n):
        block = normals[starts[particle]:starts[particle + 1]]
        if block.shape[0] == 0:
            continue
        _, residual = nnls(block.T, up)
        out[particle] = residual <= 1e-7
    return out
