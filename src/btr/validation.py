"""Independent validation of a packing from its positions and radii alone.

Nothing here uses the engine's data structures or the recorded supports; the
neighbour search is SciPy's k-d tree. Checks:

* no two particles overlap by more than ``tol`` (relative to the radius sum);
* no particle reaches below the floor, through a wall (x walls; in 3D also
  the y walls of a box), or outside the periodic cell (x; in 3D also y);
* every rigid cluster (a body of several particles) is connected by
  contacts and stable by the kinematic rule of the cluster kernels
  (:func:`btr.engine.clusters.cluster_is_stable`: no feasible fall or
  pivot, in 3D also hinge, lowers its centre of mass), in 3D only when
  ``btr.engine.clusters3d`` is available (else the report says so);
* every single particle is supported: it touches the
  floor, or the upward vertical lies in the cone of the contact normals from
  the walls and the particles of the bodies fixed *before* it (a lower body
  index, :attr:`btr.packing.Packing.bodies`; for packings of single
  particles the earlier rows). The test is :func:`btr.stability.supported`:
  in 2D a contact on each side of its centre, exactly on top of another
  particle counting as balanced; in 3D the distance from the upward unit
  vector to that cone is at most :data:`CONE_TOLERANCE`, decided exactly
  from single normals, pairs and triples.

Walls and periods come from the container's geometry
(:meth:`~btr.containers.Container.walls`,
:meth:`~btr.containers.Container.periods`).
"""
import json

import numpy as np

from .neighbors import contact_pairs
# CONE_TOLERANCE and _supported_cone lived here before btr.stability existed
from .stability import CONE_TOLERANCE, _supported_cone, fixed_contacts, supported  # noqa: F401

#: default relative tolerance of the checks
DEFAULT_TOLERANCE = 1e-7


class ValidationReport:
    """Result of :func:`validate`.

    Attributes:
        ok: True when no problem was found.
        n: number of particles checked.
        counts: problems per kind (``overlap``, ``below_floor``, ``through_wall``,
            ``outside_cell``, ``unsupported``; for packings with rigid
            clusters also ``disconnected``; an unstable cluster is
            ``unsupported``).
        problems: up to ``max_reports`` problems per kind, as dicts.
        max_overlap: largest relative overlap found (0 if none).
        notes: what was not checked (e.g. the stability of 3D clusters
            without their kernel), one line each.
    """

    def __init__(self, n, counts, problems, max_overlap, notes=()):
        self.n = n
        self.notes = list(notes)
        self.counts = counts
        self.problems = problems
        self.max_overlap = max_overlap
        self.ok = not any(counts.values())

    def to_dict(self):
        """JSON-ready form (what ``btr check --json`` prints)."""
        out = {"ok": self.ok, "n": self.n, "counts": dict(self.counts),
               "max_overlap": self.max_overlap, "problems": list(self.problems)}
        if self.notes:
            out["notes"] = list(self.notes)
        return out

    def to_json(self):
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict(), indent=2)

    def lines(self):
        """Human-readable summary lines."""
        notes = [f"note: {note}" for note in self.notes]
        if self.ok:
            return [f"valid: {self.n} particles, no overlap, all supported "
                    f"(largest overlap {self.max_overlap:.2e})"] + notes
        out = [f"INVALID: {self.n} particles; "
               + ", ".join(f"{k}: {v}" for k, v in self.counts.items() if v)]
        for problem in self.problems:
            out.append("  " + _describe(problem))
        return out + notes


def _describe(problem):
    kind = problem["kind"]
    if kind == "overlap":
        i, j = problem["particles"]
        return f"overlap of particles {i} and {j} by {problem['amount']:.3e} of their radius sum"
    if kind == "disconnected":
        first, last = problem["particles"]
        return f"cluster {problem['body']} (particles {first}..{last}) is not connected " \
               f"by contacts"
    if kind == "unsupported":
        if "body" in problem:
            first, last = problem["particles"]
            return f"body {problem['body']} (particles {first}..{last}) is not supported " \
                   f"(a feasible fall or pivot lowers its centre of mass)"
        return f"particle {problem['particle']} is not supported"
    return f"particle {problem['particle']}: {kind.replace('_', ' ')} by {problem['amount']:.3e}"


def validate(packing, tol=DEFAULT_TOLERANCE, max_reports=20, blockwise=None):
    """Check a packing; returns a :class:`ValidationReport`.

    Args:
        packing: a :class:`~btr.packing.Packing`.
        tol: relative tolerance for overlaps and contacts.
        max_reports: how many problems of each kind to list.
        blockwise: check a packing of single particles in blocks of rows
            over a cell grid (bounded memory beyond the packing's arrays;
            the default, None, for those packings) or, False, all at once
            over a k-d tree. Packings with rigid clusters are always checked
            all at once. Both give the same report, except for the order of
            overlaps of exactly equal amounts.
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
    if getattr(packing, "all_single", False) and blockwise is not False:
        return _validate_blocks(packing, tol, max_reports, counts, problems, report)
    container = container.for_dim(dim)
    for boundary in container.boundaries(dim):
        depth = (radii - boundary.distance(positions)) / radii
        bad = np.flatnonzero(depth > tol)
        report("below_floor" if boundary.is_floor else "through_wall", bad, depth[bad])
    periods = container.periods(dim)
    if np.any(periods > 0):
        outside = np.zeros(n, dtype=bool)
        amount = np.zeros(n)
        for axis, extent in enumerate(periods):
            if extent <= 0:
                continue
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

    bodies = np.asarray(packing.bodies, dtype=np.int64)
    normals, rows, on_floor = fixed_contacts(positions, radii, bodies, container, i, j,
                                             normal, tol)
    held = supported(normals, rows, on_floor.size, on_floor)
    notes = []
    starts = np.asarray(packing.body_starts)
    sizes = np.diff(starts)
    if np.any(sizes > 1):
        # rigid clusters: connected, and stable by the kinematic rule (which
        # replaces the cone test for them: a hanging cluster is stable)
        clustered = np.flatnonzero(sizes > 1)
        stable = _check_clusters(packing, positions, radii, bodies, starts, clustered, i, j,
                                 tol, counts, problems, max_reports, notes)
        if stable is not None:
            held[clustered] = stable
    _report_unsupported(report, problems, counts, max_reports, bodies, np.flatnonzero(~held))
    return ValidationReport(n, counts, problems, max_overlap, notes)


#: rows per block of the blockwise validation
VALIDATION_BLOCK_ROWS = 1 << 18


def _validate_blocks(packing, tol, max_reports, counts, problems, report,
                     block_rows=None):
    """:func:`validate` for a packing of single particles, in blocks of rows:
    the memory beyond the packing's arrays is a cell grid (at most 12 bytes a
    particle, :class:`btr.neighbors.CellGrid`) and one block's contacts,
    whatever N (a memory-mapped packing larger than the memory can be
    checked). The same checks, values and report as the all-at-once form
    (each contact is found once, from the later particle of the pair)."""
    positions = packing.positions
    radii = packing.radii
    n, dim = positions.shape
    container = packing.container.for_dim(dim)
    ranges = [(start, min(n, start + (block_rows or VALIDATION_BLOCK_ROWS)))
              for start in range(0, n, block_rows or VALIDATION_BLOCK_ROWS)]
    boundaries = container.boundaries(dim)
    for boundary in boundaries:
        kind = "below_floor" if boundary.is_floor else "through_wall"
        for start, stop in ranges:
            block_radii = np.asarray(radii[start:stop], dtype=float)
            depth = (block_radii - boundary.distance(positions[start:stop])) / block_radii
            bad = np.flatnonzero(depth > tol)
            report(kind, bad + start, depth[bad])
    periods = container.periods(dim)
    if np.any(periods > 0):
        for start, stop in ranges:
            block = np.asarray(positions[start:stop], dtype=float)
            outside = np.zeros(stop - start, dtype=bool)
            amount = np.zeros(stop - start)
            for axis, extent in enumerate(periods):
                if extent <= 0:
                    continue
                x = block[:, axis]
                out = (x < 0.0) | (x >= extent)
                amount = np.where(out, np.maximum(amount, np.where(x < 0, -x, x - extent)),
                                  amount)
                outside |= out
            bad = np.flatnonzero(outside)
            report("outside_cell", bad + start, amount[bad])

    from .neighbors import CellGrid

    grid = CellGrid(positions, radii, container, tol)
    max_overlap = 0.0
    worst = []  # (overlap, i, j) of the largest overlaps so far
    for start, stop in ranges:
        i, j, dist, rsum, normal = grid.earlier_contacts(start, stop)
        overlap = (rsum - dist) / rsum
        max_overlap = max(max_overlap, float(overlap.max(initial=0.0)))
        bad = np.flatnonzero(overlap > tol)
        counts["overlap"] += int(bad.size)
        if bad.size:
            top = bad[np.argsort(-overlap[bad], kind="stable")[:max_reports]]
            worst.extend((float(overlap[k]), int(i[k]), int(j[k])) for k in top)
            worst.sort(key=lambda item: -item[0])
            del worst[max_reports:]
        # supports: j rests on i (the earlier particle), with the walls
        block_positions = np.asarray(positions[start:stop], dtype=float)
        block_radii = np.asarray(radii[start:stop], dtype=float)
        rows = [j - start]
        cols = [normal]
        on_floor = np.zeros(stop - start, dtype=bool)
        for boundary in boundaries:
            touching = np.abs(boundary.distance(block_positions) - block_radii) \
                <= tol * block_radii
            idx = np.flatnonzero(touching)
            if boundary.is_floor:
                on_floor[idx] = True
                continue
            rows.append(idx)
            cols.append(boundary.normal_at(block_positions[idx]))
        held = supported(np.concatenate(cols), np.concatenate(rows), stop - start, on_floor)
        report("unsupported", np.flatnonzero(~held) + start)
    for amount, first, second in worst:
        problems.append({"kind": "overlap", "particles": [first, second], "amount": amount})
    # the problems in the order of the all-at-once form: by kind, overlaps
    # after the boundaries and before the unsupported particles
    rank = {"below_floor": 0, "through_wall": 0, "outside_cell": 1, "overlap": 2,
            "unsupported": 3}
    problems.sort(key=lambda problem: rank[problem["kind"]])
    return ValidationReport(n, counts, problems, max(max_overlap, 0.0))


def _check_clusters(packing, positions, radii, bodies, starts, clustered, i, j, tol, counts,
                    problems, max_reports, notes):
    """The checks of multi-particle bodies: ``disconnected`` (its particles
    not connected by contacts within ``tol``) counted here; returns whether
    each of them is stable (no feasible fall or pivot lowers its centre of
    mass, :func:`btr.engine.clusters.cluster_is_stable`), reported as
    ``unsupported`` by the caller, or None if that was not checked (3D
    without ``btr.engine.clusters3d``: the cone test stands, and a note
    says so)."""
    from .clumps import connected_components
    from .engine.clusters import _contacts_2d, stable_2d

    n = radii.shape[0]
    dim = positions.shape[1]
    counts.setdefault("disconnected", 0)
    inside = bodies[i] == bodies[j]
    labels = connected_components(n, np.stack([i[inside], j[inside]], axis=1))
    first = labels[starts[clustered]]
    ends = starts[clustered + 1]
    for body, start, end, label in zip(clustered, starts[clustered], ends, first):
        if np.any(labels[start:end] != label):
            counts["disconnected"] += 1
            if counts["disconnected"] <= max_reports:
                problems.append({"kind": "disconnected", "particle": int(start),
                                 "body": int(body), "particles": [int(start), int(end - 1)]})
    container = packing.container.for_dim(dim)
    if dim == 3:
        try:
            from .engine.clusters3d import CANDIDATE_GAP, cluster_is_stable3d
        except ImportError:
            notes.append("3D cluster stability was not checked (btr.engine.clusters3d "
                         "is not available): the cone test of the contact normals only")
            return None
        # each body is tested against the earlier spheres near it, not all of
        # them: the pairs within CANDIDATE_GAP hold every sphere the kernel's
        # contact tests can accept (the same decision as brute force)
        if tol < CANDIDATE_GAP:
            near_i, near_j = contact_pairs(positions, radii, container, CANDIDATE_GAP)[:2]
        else:
            near_i, near_j = i, j
        across = bodies[near_i] != bodies[near_j]
        near_upper = np.where(bodies[near_i] > bodies[near_j], near_i, near_j)[across]
        near_lower = np.where(bodies[near_i] > bodies[near_j], near_j, near_i)[across]
        near_order = np.argsort(near_upper, kind="stable")
        near_upper, near_lower = near_upper[near_order], near_lower[near_order]
    # contacts of each cluster with the particles of earlier bodies
    between = ~inside
    upper = np.where(bodies[i] > bodies[j], i, j)[between]
    lower = np.where(bodies[i] > bodies[j], j, i)[between]
    order = np.argsort(upper, kind="stable")
    upper, lower = upper[order], lower[order]
    result = np.ones(clustered.size, dtype=bool)
    for index, (start, end) in enumerate(zip(starts[clustered], ends)):
        rows = np.arange(start, end)
        if dim == 3:
            lo, hi = np.searchsorted(near_upper, [start, end])
            stable = cluster_is_stable3d(container, positions, radii, rows, int(start),
                                         candidates=near_lower[lo:hi])
        else:
            lo, hi = np.searchsorted(upper, [start, end])
            pairs = [(int(u - start), int(v)) for u, v in zip(upper[lo:hi], lower[lo:hi])]
            stable = stable_2d(container, positions, radii, rows,
                               _contacts_2d(container, positions, radii, rows, int(start),
                                            tol, pairs))
        result[index] = stable
    return result


def _report_unsupported(report, problems, counts, max_reports, bodies, unsupported):
    """Unsupported bodies: a one-particle body as its particle (as for
    packings without bodies), a larger body as its first particle with
    ``body`` and ``particles`` (first, last row)."""
    starts = np.searchsorted(bodies, unsupported, side="left")
    ends = np.searchsorted(bodies, unsupported, side="right")
    if np.all(ends - starts == 1):
        report("unsupported", starts)
        return
    counts["unsupported"] += int(unsupported.size)
    shown = sum(1 for problem in problems if problem["kind"] == "unsupported")
    for body, start, end in list(zip(unsupported, starts, ends))[:max(0, max_reports - shown)]:
        problem = {"kind": "unsupported", "particle": int(start)}
        if end - start > 1:
            problem["body"] = int(body)
            problem["particles"] = [int(start), int(end - 1)]
        problems.append(problem)
