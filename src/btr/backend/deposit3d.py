"""The 3D Bottom-To-Top Reconstruction kernel (spheres on a floor).

One sphere at a time falls, rolls over fixed spheres and is fixed where it is
stable. Every motion is a circle or a vertical line, solved in closed form
(the geometry and the decision are in :mod:`btr.backend.motion3d`):

* fall: the first contact of a vertical line with the contact spheres
  (radius ``R + r_i``) of the candidates, or a boundary;
* roll on one sphere ``a``: the centre moves on the great circle of radius
  ``R + r_a`` in the vertical plane through both centres, downhill, until a
  new contact, a boundary, or the equator of ``a``;
* roll on two supports ``a, b`` (spheres, or a sphere and a wall): the centre
  moves downhill on the circle where the two contact spheres (or the contact
  sphere and the wall's plane) intersect, until a new contact, the lowest
  point of the circle, or the point where one support stops carrying the
  sphere (its Lagrange multiplier reaches zero; the sphere then rolls on the
  other alone).

After every motion the *complete* contact set at the new position is
collected (:mod:`btr.backend.contacts`: the candidates within a relative gap
tolerance and the container's boundaries, sorted by id so that every choice
is canonical), and :func:`~btr.backend.motion3d.decide` chooses the next
motion.

The kernel is split by concern:

* :func:`particle_path` computes one sphere's path from its insertion point
  to its rest, reading the packing only (it writes scratch space, recorded
  paths and counters): the searches (:func:`_fall_event`, :func:`_arc_event`
  with :func:`_arc_boundaries`), the contact set, the decision, and the next
  circle (:func:`_roll_circle`, :func:`_groove_circle`);
* :func:`fix_sphere` fixes it: supports, position, the cell grid;
* :func:`deposit` alternates the two over a range of spheres.

The state travels in a few named bundles: :class:`Spheres` (the packing),
:class:`~btr.backend.spatial3d.Grid` (the cell grid), :class:`Bounds` (the
container: boundary table and periods), :class:`Scratch` and
:class:`~btr.backend.paths.PathBuffer`. A motion's circle is a
:class:`Circle`.

Every search has two passes: the cells' chains are walked with a
branch-free test (within a reach of the motion's bounding box?) that only
buffers ids, and the exact tests run on the few buffered spheres. Ties are
decided by id, never by the order of the chains, so the result does not
depend on how the grid is walked.

The drum wall (a CYLINDER row: a cylinder along y) is the constraint of a
fixed sphere of negative radius: the contact set gives it the contact
distance ``-(R - r)`` (see :func:`~btr.backend.motion3d.feasible`). A
sphere enters at the top of the drum (its upper wall at the entry's x) and
falls onto the lower wall in closed form; a roll on the wall alone is a
circle about the axis in the plane y = const, to the lowest line, where the
wall is a floor; circles meet the wall at the roots of a quartic; the
groove of the wall and a sphere, not a circle, is parametrised by the angle
about the axis, its events solved by the bracketed root searches of
:mod:`btr.backend.groove3d`.

Start heights (the drum's redeposition, :func:`trace`): a sphere may start
at a given height instead of from above; a start inside fixed spheres rises
on its vertical to the first clear height (:func:`_clear_height`), one that
touches its supports stops at once (the first fall's ``slack``).

Coordinates: floor at z = 0; the boundaries and periods are those of the
table (:mod:`btr.backend.boundaries`); periodic axes store x, y in [0,
period).
"""
import math
from collections import namedtuple

import numpy as np

from . import codes
from .table import AXIS, CYLINDER, HEIGHT, MARKER, OFFSET, PLANE, SIDE, SIZE, TYPE
from .codes import FALL, ROLL1, ROLL2, STABLE  # noqa: F401  (re-exported for tests)
from .contacts import (collect_boundaries, collect_particles, count_still, in_contact_set,
                       sort_contacts)
from .groove3d import (circle_cylinder_hit, groove_end, groove_point, groove_q_coefficients,
                       groove_release, groove_sphere_hit)
from .jit import jit, jit_inline
from .motion3d import (arc_hit, arc_range, choose_supports, decide, first_root,
                       plane_root, progress)
from .motion3d import decide as _decide  # noqa: F401  (the tests' name)
from .paths import record_path
from .scalar import box_gap, larger, smaller
from .spatial2d import wrap_x
from .spatial3d import box_candidates, cell_span, column_key, fold, grid_insert, min_image
from .tolerances import MAX_CONTACTS, START_PROGRESS, TOL_CONTACT

#: the fixed spheres: centres (N, 3), radii (N,), supports (N, 3) int64, and
#: ``xyzr`` (N, 4), centre and radius side by side (one cache line per
#: candidate instead of two), filled by the kernel for the spheres it fixes
Spheres = namedtuple("Spheres", "positions radii supports xyzr")
#: the container: boundary ``table`` (K, ROW_LENGTH) and the periods of x and
#: y (0: not periodic)
Bounds = namedtuple("Bounds", "table period_x period_y")
#: scratch space from :func:`scratch_arrays`: the candidate buffer ``buf``
#: (K, 4) with ``buf_ids`` (K,), the contact set ``c_ids, c_n, c_s, c_slot``
#: of :mod:`btr.backend.contacts`, and ``chosen`` (3,) supports
Scratch = namedtuple("Scratch", "buf buf_ids c_ids c_n c_s c_slot chosen")
#: a circular motion ``o + rc (cos t u1 + sin t u2)`` from t = 0 to the end
#: point ``(c_end, s_end)`` of progress ``key_end``, on supports ``id_a``
#: (and ``id_b`` in a groove, else NONE)
Circle = namedtuple("Circle", "ox oy oz rc u1x u1y u1z u2x u2y u2z c_end s_end key_end "
                              "id_a id_b")

# what ends a circular motion
END_ARC = 0      # the end of the arc (equator, lowest point, release)
END_HIT = 1      # a candidate sphere
END_BOUNDARY = 2  # a boundary of the table


def scratch_arrays(capacity):
    """:class:`Scratch` for a candidate buffer of ``capacity`` entries."""
    return Scratch(np.empty((capacity, 4)), np.empty(capacity, dtype=np.int64),
                   np.empty(MAX_CONTACTS, dtype=np.int64), np.empty((MAX_CONTACTS, 3)),
                   np.empty(MAX_CONTACTS), np.empty(MAX_CONTACTS, dtype=np.int64),
                   np.empty(3, dtype=np.int64))


@jit_inline
def _fall_event(x, y, z, radius, floor_z, entry, slack, reach_max, xyzr, head, links, top, cell,
                ncx, ncy, period_x, period_y, buf, buf_ids, c_ids, nc):
    """A vertical fall from (x, y, z): the first contact sphere of a
    candidate below, or the floor (z = ``floor_z``: the radius, or where the
    line meets the drum wall). ``entry``: the fall starts where the sphere
    enters the drum, on its upper wall; a candidate whose contact sphere
    holds that start blocks the entry (status OVERLAP, its buffer slot as
    the hit). ``slack`` (relative): a contact sphere whose top lies at most
    ``slack * (R + r_i)`` above the start stops the fall at once, at the
    start (a start height on the spheres the sphere rests on, where the
    rounding of the rotation put it a little below their tops); 0 for every
    fall but the first from a start height.

    The candidates within a reach of the line are buffered (for the contact
    set at the end point). Returns ``(status, z, m, hit)``: the end height,
    the number of buffered candidates and the buffer slot of the one the
    fall ends on (-1: the floor); status BUFFER_FULL when the buffer is too
    small.
    """
    cx = cell[0]
    cy = cell[1]
    cz = cell[2]
    mask = head.shape[0] - 1
    top_mask = top.shape[0] - 1
    capacity = buf_ids.shape[0]
    status = codes.OK
    m = 0
    hit = -1
    best = floor_z  # the floor
    ix_lo, ix_hi = cell_span(x, x, reach_max, cx, ncx)
    iy_lo, iy_hi = cell_span(y, y, reach_max, cy, ncy)
    iz_hi = -1
    for ix in range(ix_lo, ix_hi + 1):
        for iy in range(iy_lo, iy_hi + 1):
            level = top[column_key(fold(ix, ncx), fold(iy, ncy)) & top_mask]
            iz_hi = larger(iz_hi, int(level))
    if z < np.inf:
        iz_hi = smaller(iz_hi, int(math.floor((z + reach_max) / cz)))
    # down the levels, until nothing lower can be hit or touched (loops
    # without break, helpers with one exit: see btr.backend.contacts)
    iz = iz_hi
    while iz >= 0 and status == codes.OK and (iz + 1) * cz + reach_max >= best:
        # this level's spheres within a reach of the line (branch-free, as
        # in the rolls), then the exact tests on them
        level_start = m
        for ix in range(ix_lo, ix_hi + 1):
            gap_x = box_gap(ix * cx, (ix + 1) * cx, x, x)
            for iy in range(iy_lo, iy_hi + 1):
                gap_y = box_gap(iy * cy, (iy + 1) * cy, y, y)
                if gap_x * gap_x + gap_y * gap_y > reach_max * reach_max:
                    continue  # a corner column out of reach of the line
                base = column_key(fold(ix, ncx), fold(iy, ncy))
                if iz > top[base & top_mask]:
                    continue  # above the column's highest sphere
                k = head[(base + iz) & mask]
                while k >= 0 and status == codes.OK:
                    if m == capacity:
                        status = codes.BUFFER_FULL
                    else:
                        pz = xyzr[k, 2]
                        reach = (radius + xyzr[k, 3]) * (1.0 + TOL_CONTACT)
                        dx = min_image(xyzr[k, 0] - x, period_x)
                        dy = min_image(xyzr[k, 1] - y, period_y)
                        buf_ids[m] = k
                        m += ((pz <= z + reach) & (pz + reach >= best)
                              & (dx * dx + dy * dy <= reach * reach))
                        k = links[k, 0]
        for i in range(level_start, m if status == codes.OK else level_start):
            k = buf_ids[i]
            pz = xyzr[k, 2]
            dx = min_image(xyzr[k, 0] - x, period_x)
            dy = min_image(xyzr[k, 1] - y, period_y)
            buf[i, 0] = x + dx
            buf[i, 1] = y + dy
            buf[i, 2] = pz
            buf[i, 3] = xyzr[k, 3]
            s = radius + xyzr[k, 3]
            d2 = dx * dx + dy * dy
            # grazing lines pass beside (see the rolls)
            if d2 < (s * (1.0 - TOL_CONTACT)) ** 2 and not in_contact_set(c_ids, nc, k):
                top_z = pz + math.sqrt(s * s - d2)
                if top_z <= z + slack * s:
                    # never above the start (a no-op without slack)
                    top_z = smaller(top_z, z)
                    if top_z > best or (top_z == best and hit >= 0 and k < buf_ids[hit]):
                        best = top_z
                        hit = i
                elif entry and status == codes.OK and top_z > z \
                        and pz - math.sqrt(s * s - d2) < z - TOL_CONTACT * s:
                    status = codes.OVERLAP
                    hit = i
        iz -= 1
    return status, best, m, hit


@jit_inline
def _clear_height(x, y, z, radius, reach_max, xyzr, head, links, top, cell, ncx, ncy, period_x,
                  period_y):
    """The height to which a start at (x, y, z) must rise on its vertical
    to leave the spheres it overlaps: the largest ``z_j + sqrt((R + r_j)^2
    - d_j^2)`` (``d_j`` the horizontal distance) over the fixed spheres j
    whose centres lie closer than ``(R + r_j) (1 - TOL_CONTACT)`` to it, or
    ``z`` if none does (a sphere it touches within the tolerance, such as
    its supports when it starts where it rested, does not count). Reads the
    cell grid of all fixed spheres (the levels within a reach of z); once
    per particle with a start height, again after each rise."""
    cx = cell[0]
    cy = cell[1]
    cz = cell[2]
    mask = head.shape[0] - 1
    top_mask = top.shape[0] - 1
    raised = z
    ix_lo, ix_hi = cell_span(x, x, reach_max, cx, ncx)
    iy_lo, iy_hi = cell_span(y, y, reach_max, cy, ncy)
    iz_lo = larger(int(math.floor((z - reach_max) / cz)), 0)
    iz_hi = int(math.floor((z + reach_max) / cz))
    for ix in range(ix_lo, ix_hi + 1):
        gap_x = box_gap(ix * cx, (ix + 1) * cx, x, x)
        for iy in range(iy_lo, iy_hi + 1):
            gap_y = box_gap(iy * cy, (iy + 1) * cy, y, y)
            if gap_x * gap_x + gap_y * gap_y > reach_max * reach_max:
                continue  # a corner column out of reach of the line
            base = column_key(fold(ix, ncx), fold(iy, ncy))
            for iz in range(iz_lo, smaller(iz_hi, int(top[base & top_mask])) + 1):
                k = head[(base + iz) & mask]
                while k >= 0:
                    s = radius + xyzr[k, 3]
                    dx = min_image(xyzr[k, 0] - x, period_x)
                    dy = min_image(xyzr[k, 1] - y, period_y)
                    dz = xyzr[k, 2] - z
                    d2 = dx * dx + dy * dy
                    if d2 + dz * dz < (s * (1.0 - TOL_CONTACT)) ** 2:
                        raised = larger(raised, xyzr[k, 2] + math.sqrt(s * s - d2))
                    k = links[k, 0]
    return raised


@jit_inline
def _arc_event(circle, radius, xyzr, period_x, period_y, buf, buf_ids, c_ids, nc, m):
    """The first of the ``m`` candidates in ``buf_ids`` (those within their
    reach of the arc's box) that the circular motion meets before its end.

    The candidates that can touch the circle stay in the buffer (moved to
    the front, their centres and radii in ``buf``); the others cannot be in
    contact at the end of the motion. Returns ``(kept, best_t, hit_a, hit_b,
    hit)``: the buffered count, the progress of the first hit (the arc's end
    if none), its point in the circle's plane and its buffer slot (-1:
    none).
    """
    ox = circle.ox
    oy = circle.oy
    oz = circle.oz
    rc = circle.rc
    e3x = circle.u1y * circle.u2z - circle.u1z * circle.u2y
    e3y = circle.u1z * circle.u2x - circle.u1x * circle.u2z
    e3z = circle.u1x * circle.u2y - circle.u1y * circle.u2x
    best_t = circle.key_end
    hit = -1
    hit_a = hit_b = 0.0
    kept = 0
    for i in range(m):
        k = buf_ids[i]
        qx = min_image(xyzr[k, 0] - ox, period_x)
        qy = min_image(xyzr[k, 1] - oy, period_y)
        qz = xyzr[k, 2] - oz
        s = radius + xyzr[k, 3]
        support = k == circle.id_a or k == circle.id_b  # in contact all along
        qa = qb = qe = ring = 0.0
        if not support:
            qa = qx * circle.u1x + qy * circle.u1y + qz * circle.u1z
            qb = qx * circle.u2x + qy * circle.u2y + qz * circle.u2z
            qe = qx * e3x + qy * e3y + qz * e3z
            ring = math.sqrt(qa * qa + qb * qb) - rc
            if ring * ring + qe * qe > (s * (1.0 + TOL_CONTACT)) ** 2:
                continue  # cannot touch any point of the circle
        buf[kept, 0] = ox + qx
        buf[kept, 1] = oy + qy
        buf[kept, 2] = oz + qz
        buf[kept, 3] = xyzr[k, 3]
        buf_ids[kept] = k
        kept += 1
        # a contact sphere the whole circle only grazes (within the
        # tolerance) does not stop the motion: the hit of a tangent circle
        # is ill-conditioned (sqrt of round-off)
        if support or ring * ring + qe * qe >= (s * (1.0 - TOL_CONTACT)) ** 2:
            continue
        reached, point_a, point_b = _sphere_hit(qa, qb, qe, s, rc, in_contact_set(c_ids, nc, k))
        # exact ties go to the lowest id: the result must not depend on the
        # order of the hash chains
        if reached < best_t or (reached == best_t and hit >= 0 and k < buf_ids[hit]):
            best_t = reached
            hit_a = point_a
            hit_b = point_b
            hit = kept - 1
    return kept, best_t, hit_a, hit_b, hit


@jit_inline
def _sphere_hit(qa, qb, qe, s, rc, leaving):
    """Where the circle of radius ``rc`` (its plane's coordinates) first
    meets the contact sphere of radius ``s`` whose centre lies at ``(qa, qb)``
    in the plane and ``qe`` off it: ``(progress, point_a, point_b)``, progress
    inf if never. ``leaving``: the sphere is a contact at the start."""
    span = math.sqrt(s * s - qe * qe)
    inside = span > rc and qa * qa + qb * qb <= (span - rc) ** 2
    reached, point_a, point_b = np.inf, rc, 0.0
    if not inside:
        reached, point_a, point_b = arc_hit(qa, qb, span, rc, leaving, np.inf, 0.0, 0.0)
    else:
        # the circle lies inside the contact circle in floating point:
        # internally tangent, at the start, within rounding, so the circles
        # do not cross
        if not leaving:
            # no contact: the motion meets it at once
            reached = 0.0
        elif qb < 0.0:
            # leaving it at first order, the circle comes back to it as far
            # past its point farthest from it (-q) as the start lies before it
            norm = math.sqrt(qa * qa + qb * qb)
            far_a = -qa / norm
            far_b = -qb / norm
            point_a = rc * (far_a * far_a - far_b * far_b)
            point_b = rc * 2.0 * far_a * far_b
            reached = progress(point_a, point_b, rc)
    return reached, point_a, point_b


@jit_inline
def _along(axis, x, y, z):
    """The coordinate ``axis`` (0, 1, 2) of (x, y, z)."""
    return x if axis == 0 else (y if axis == 1 else z)


@jit_inline
def _arc_boundaries(table, circle, radius, box_lo, box_hi, best_t, c_ids, nc):
    """The first boundary the circular motion reaches before progress
    ``best_t``: ``(best_t, cos, sin, row, axis, coordinate)``, row -1 if
    none, with the axis of its plane and where the centre touches it.

    ``box_lo, box_hi`` (tuples of 3) bound the arc; a plane out of their
    reach (with a margin for the rounding of the arc's extremes) is not
    solved for. A boundary the sphere is leaving is not met at its start;
    the one it rolls along (support b of a groove) is not met at all. The
    table is read in place (a helper taking it, called in a branch, would
    cost a reference-count pair).
    """
    best_c = 0.0
    best_s = 0.0
    found = -1
    found_axis = 0
    found_coordinate = 0.0
    for row in range(table.shape[0]):
        marker = int(table[row, MARKER])
        row_type = int(table[row, TYPE])
        if row_type == CYLINDER:
            if marker != circle.id_a and marker != circle.id_b:
                lo = 0.0
                if in_contact_set(c_ids, nc, marker):
                    lo = START_PROGRESS  # leaving it: not its start point
                t, c, s = _cylinder_root(table[row, OFFSET], table[row, HEIGHT],
                                         table[row, SIZE] - radius, circle, box_lo, box_hi, lo,
                                         best_t)
                if t < best_t:
                    best_t = t
                    best_c = c
                    best_s = s
                    found = row
                    found_axis = -1  # the drum wall
            continue
        if row_type != PLANE or marker == circle.id_b:
            continue
        axis = int(table[row, AXIS])
        side = table[row, SIDE]
        coordinate = table[row, OFFSET] + side * radius
        origin = _along(axis, circle.ox, circle.oy, circle.oz)
        if side > 0.0:
            gap = _along(axis, box_lo[0], box_lo[1], box_lo[2]) - coordinate
        else:
            gap = coordinate - _along(axis, box_hi[0], box_hi[1], box_hi[2])
        if gap > 1e-9 * (radius + math.fabs(origin) + circle.rc):
            continue  # the arc stays clear of this plane
        lo = 0.0
        if in_contact_set(c_ids, nc, marker):
            lo = START_PROGRESS  # leaving it: not its start point
        t, c, s = plane_root(circle.rc * _along(axis, circle.u1x, circle.u1y, circle.u1z),
                             circle.rc * _along(axis, circle.u2x, circle.u2y, circle.u2z),
                             coordinate - origin, side, lo, best_t)
        if t < best_t:
            best_t = t
            best_c = c
            best_s = s
            found = row
            found_axis = axis
            found_coordinate = coordinate
    return best_t, best_c, best_s, found, found_axis, found_coordinate


@jit_inline
def _cylinder_root(ax, az, rho, circle, box_lo, box_hi, lo, best_t):
    """Where the circular motion first goes beyond the drum wall (axis at x
    = ``ax``, height ``az``; the centre within ``rho`` of it) at a progress
    in [lo, best_t]: ``(progress, cos, sin)``, progress inf if it does not
    (a quartic in the progress, :func:`btr.backend.groove3d.
    circle_cylinder_hit`). An arc whose box stays inside the cylinder is not
    solved for."""
    far_x = larger(math.fabs(box_lo[0] - ax), math.fabs(box_hi[0] - ax))
    far_z = larger(math.fabs(box_lo[2] - az), math.fabs(box_hi[2] - az))
    t = np.inf
    c = 1.0
    s = 0.0
    if far_x * far_x + far_z * far_z >= rho * rho * (1.0 - 1e-9):
        t = circle_cylinder_hit(circle.ox - ax, circle.oz - az, circle.u1x, circle.u1z,
                                circle.u2x, circle.u2z, circle.rc, rho, lo, best_t)
        if t <= 1.0:
            c = (1.0 - t * t) / (1.0 + t * t)
            s = 2.0 * t / (1.0 + t * t)
        elif t < np.inf:
            w = 1.0 / t
            c = (w * w - 1.0) / (w * w + 1.0)
            s = 2.0 * w / (w * w + 1.0)
    return t, c, s


@jit_inline
def _wall_circle(x, y, z, ax, az, marker, tx, ty, tz):
    """The circle of a roll on the drum wall alone (axis at x = ``ax``,
    height ``az``): in the plane y = const about the axis, through the
    start, in the decided direction t, ending at the lowest line."""
    u1x = x - ax
    u1z = z - az
    rc = math.sqrt(u1x * u1x + u1z * u1z)
    u1x /= rc
    u1z /= rc
    dot = tx * u1x + tz * u1z
    u2x = tx - dot * u1x
    u2z = tz - dot * u1z
    norm = math.sqrt(u2x * u2x + u2z * u2z)
    u2x /= norm
    u2z /= norm
    height = math.sqrt(u1z * u1z + u2z * u2z)
    c_end = -u1z / height
    s_end = -u2z / height
    return Circle(ax, y, az, rc, u1x, 0.0, u1z, u2x, 0.0, u2z, c_end, s_end,
                  progress(c_end, s_end, 1.0), marker, codes.NONE)


@jit_inline
def _drum_groove_setup(x, y, z, px, py, pz, ax, az, ty):
    """The groove of the drum wall (axis at x = ``ax``, height ``az``) and
    the sphere at (px, py, pz), from (x, y, z) in a decided direction whose
    y component is ``ty``: ``(rho, s, sigma, t0, t_end)``. ``rho`` and ``s``
    are the start's distances from the axis and from p (the curve passes
    through the start, keeping its gaps), ``sigma`` the branch (the sign of
    ``y - y_p``), ``t0`` and ``t_end`` the start and the end of the motion
    in ``t = tan(phi / 2)``: the lowest line, the end of the branch, or
    where a support stops pushing."""
    dxw = x - ax
    dzw = z - az
    rho = math.sqrt(dxw * dxw + dzw * dzw)
    ex = x - px
    ey = y - py
    ez = z - pz
    s = math.sqrt(ex * ex + ey * ey + ez * ez)
    t0 = dxw / (rho - dzw)
    sigma = 1.0 if ey >= 0.0 else -1.0
    if math.fabs(ey) <= 1e-6 * s:
        # near the branch's end: the branch the decided direction takes (y
        # moves as sigma dq/dt times the sign of the motion in t)
        _, k1, k2 = groove_q_coefficients(ax, az, rho, px, pz, s)
        slope = k1 + 2.0 * k2 * t0
        toward = -1.0 if t0 > 0.0 else 1.0
        if ty * slope * toward < 0.0:
            sigma = -1.0
        elif ty * slope * toward > 0.0:
            sigma = 1.0
    t_end = groove_end(t0, ax, az, rho, px, pz, s)
    released = groove_release(t0, t_end, ax, az, rho, px, pz, s)
    if not math.isnan(released):
        t_end = released
    return rho, s, sigma, t0, t_end


@jit_inline
def _drum_groove_box(ax, az, rho, px, py, pz, s, sigma, t0, t_end):
    """The bounding box of the drum groove's motion from ``t0`` to
    ``t_end``: ``(x_lo, x_hi, y_lo, y_hi, z_lo, z_hi)``."""
    x0, _, z0, _ = groove_point(t0, ax, az, rho, px, py, pz, s, sigma)
    x1, _, z1, _ = groove_point(t_end, ax, az, rho, px, py, pz, s, sigma)
    x_lo = smaller(x0, x1)
    x_hi = larger(x0, x1)
    lo = smaller(t0, t_end)
    hi = larger(t0, t_end)
    if lo <= 1.0 <= hi:
        x_hi = ax + rho  # sin phi = 1 on the way
    if lo <= -1.0 <= hi:
        x_lo = ax - rho
    x_lo = larger(x_lo, px - s)
    x_hi = smaller(x_hi, px + s)
    z_lo = larger(smaller(z0, z1), pz - s)
    z_hi = smaller(larger(z0, z1), pz + s)
    y_lo = py if sigma > 0.0 else py - s
    y_hi = py + s if sigma > 0.0 else py
    return x_lo, x_hi, y_lo, y_hi, z_lo, z_hi


@jit_inline
def _drum_groove_event(radius, xyzr, period_x, period_y, buf, buf_ids, c_ids, nc, m, id_p, ax,
                       az, rho, px, py, pz, s, sigma, t0, t_end, x_lo, x_hi, y_lo, y_hi, z_lo,
                       z_hi):
    """The drum groove's motion, given the ``m`` candidates buffered within
    their reach of its box: its first contact with a candidate (a root
    search, :func:`btr.backend.groove3d.groove_sphere_hit`), or its end.
    Returns ``(x, y, z, m, hit)`` as :func:`_roll_event`."""
    best = t_end
    hit = -1
    for i in range(m):
        k = buf_ids[i]
        qx = px + min_image(xyzr[k, 0] - px, period_x)
        qy = py + min_image(xyzr[k, 1] - py, period_y)
        qz = xyzr[k, 2]
        buf[i, 0] = qx
        buf[i, 1] = qy
        buf[i, 2] = qz
        buf[i, 3] = xyzr[k, 3]
        if k == id_p:
            continue
        sq = radius + xyzr[k, 3]
        gx = box_gap(x_lo, x_hi, qx, qx)
        gy = box_gap(y_lo, y_hi, qy, qy)
        gz = box_gap(z_lo, z_hi, qz, qz)
        if gx * gx + gy * gy + gz * gz > (sq * (1.0 + TOL_CONTACT)) ** 2:
            continue  # cannot touch the motion's box
        reached = groove_sphere_hit(t0, best, in_contact_set(c_ids, nc, k), ax, az, rho, px, py,
                                    pz, s, sigma, qx, qy, qz, sq)
        if not math.isnan(reached):
            if reached != best or hit < 0 or k < buf_ids[hit]:
                best = reached
                hit = i
    x, y, z, _ = groove_point(best, ax, az, rho, px, py, pz, s, sigma)
    return x, y, z, m, hit


@jit_inline
def _arc_box(circle):
    """The bounding box of the arc of ``circle``: ``(x_lo, x_hi, y_lo, y_hi,
    z_lo, z_hi)``."""
    x_lo, x_hi = arc_range(circle.ox, circle.u1x, circle.u2x, circle.rc, circle.c_end,
                           circle.s_end)
    y_lo, y_hi = arc_range(circle.oy, circle.u1y, circle.u2y, circle.rc, circle.c_end,
                           circle.s_end)
    z_lo, z_hi = arc_range(circle.oz, circle.u1z, circle.u2z, circle.rc, circle.c_end,
                           circle.s_end)
    return x_lo, x_hi, y_lo, y_hi, z_lo, z_hi


@jit_inline
def _roll_event(x, y, z, circle, radius, xyzr, table, period_x, period_y, buf, buf_ids, c_ids,
                nc, m, x_lo, x_hi, y_lo, y_hi, z_lo, z_hi):
    """One circular motion, given the ``m`` candidates buffered within their
    reach of its box: its first candidate, boundary, or its end. Returns
    ``(x, y, z, kept, hit)`` as :func:`_fall_event`."""
    m, best_t, hit_a, hit_b, hit = _arc_event(circle, radius, xyzr, period_x, period_y, buf,
                                              buf_ids, c_ids, nc, m)
    end = END_HIT if hit >= 0 else END_ARC
    t, c, s, row, axis, coordinate = _arc_boundaries(table, circle, radius, (x_lo, y_lo, z_lo),
                                                     (x_hi, y_hi, z_hi), best_t, c_ids, nc)
    best_c = circle.c_end
    best_s = circle.s_end
    if row >= 0:
        best_c = c
        best_s = s
        end = END_BOUNDARY
        hit = -1
    if end == END_HIT:
        x = circle.ox + hit_a * circle.u1x + hit_b * circle.u2x
        y = circle.oy + hit_a * circle.u1y + hit_b * circle.u2y
        z = circle.oz + hit_a * circle.u1z + hit_b * circle.u2z
    else:
        ca = circle.rc * best_c
        sb = circle.rc * best_s
        x = circle.ox + ca * circle.u1x + sb * circle.u2x
        y = circle.oy + ca * circle.u1y + sb * circle.u2y
        z = circle.oz + ca * circle.u1z + sb * circle.u2z
        if end == END_BOUNDARY:
            # exactly on the plane, or at the drum wall's distance
            if axis == 0:
                x = coordinate
            elif axis == 1:
                y = coordinate
            elif axis == 2:
                z = coordinate
            else:
                ax = table[row, OFFSET]
                az = table[row, HEIGHT]
                dx = x - ax
                dz = z - az
                scale = (table[row, SIZE] - radius) / math.sqrt(dx * dx + dz * dz)
                x = ax + dx * scale
                z = az + dz * scale
    return x, y, z, m, hit


@jit_inline
def _roll_circle(x, y, z, ax, ay, az, rho_a, id_a, tx, ty, tz):
    """The circle of a roll on one sphere (centre (ax, ay, az), contact
    distance ``rho_a``) from (x, y, z) in the decided direction t, ending at
    the sphere's equator."""
    u1x = x - ax
    u1y = y - ay
    u1z = z - az
    norm = math.sqrt(u1x * u1x + u1y * u1y + u1z * u1z)
    u1x /= norm
    u1y /= norm
    u1z /= norm
    # the decided direction, made exactly perpendicular to u1
    dot = tx * u1x + ty * u1y + tz * u1z
    u2x = tx - dot * u1x
    u2y = ty - dot * u1y
    u2z = tz - dot * u1z
    norm = math.sqrt(u2x * u2x + u2y * u2y + u2z * u2z)
    u2x /= norm
    u2y /= norm
    u2z /= norm
    # the equator of the support: u1z cos t + u2z sin t = 0
    height = math.sqrt(u1z * u1z + u2z * u2z)
    c_end = 1.0
    s_end = 0.0
    if u1z > 0.0 and height > 0.0:
        c_end = -u2z / height
        s_end = u1z / height
    return Circle(ax, ay, az, rho_a, u1x, u1y, u1z, u2x, u2y, u2z, c_end, s_end,
                  progress(c_end, s_end, 1.0), id_a, codes.NONE)


@jit_inline
def _groove_axis(ax, ay, az, rho_a, id_b, bx, by, bz, rho_b, wall_level):
    """The axis of a groove on sphere a (centre, contact distance ``rho_a``)
    and support b: ``(ex, ey, ez, along, cosine)``, the unit axis, the
    distance of the circle's centre from a along it, and the cosine of the
    angle between the two contact normals at a common point.

    Support b is a sphere (``id_b >= 0``: centre (bx, by, bz), contact
    distance ``rho_b``) or a wall (its normal (bx, by, 0) and ``wall_level``,
    the coordinate where the centre touches it times the normal's sign)."""
    if id_b >= 0:
        ex = bx - ax
        ey = by - ay
        ez = bz - az
        d = math.sqrt(ex * ex + ey * ey + ez * ez)
        ex /= d
        ey /= d
        ez /= d
        along = 0.5 * ((rho_a - rho_b) * (rho_a + rho_b) + d * d) / d
        cosine = 0.5 * ((rho_a * rho_a + rho_b * rho_b) - d * d) / (rho_a * rho_b)
    else:
        # the plane of the centres touching wall b
        ex = bx
        ey = by
        ez = 0.0
        along = wall_level - (ax * ex + ay * ey)
        cosine = along / rho_a
    return ex, ey, ez, along, cosine


@jit_inline
def _groove_circle(x, y, z, ax, ay, az, rho_a, id_a, id_b, bx, by, bz, rho_b, wall_level, tx,
                   ty, tz):
    """The circle of a roll in the groove of sphere a and support b (see
    :func:`_groove_axis`), from (x, y, z) in the decided direction t, ending
    at its lowest point or where a support stops pushing."""
    ex, ey, ez, along, cosine = _groove_axis(ax, ay, az, rho_a, id_b, bx, by, bz, rho_b,
                                             wall_level)
    ox = ax + along * ex
    oy = ay + along * ey
    oz = az + along * ez
    rc = math.sqrt(larger((rho_a - along) * (rho_a + along), 0.0))
    u1x = x - ox
    u1y = y - oy
    u1z = z - oz
    radial = u1x * ex + u1y * ey + u1z * ez
    u1x -= radial * ex
    u1y -= radial * ey
    u1z -= radial * ez
    norm = math.sqrt(u1x * u1x + u1y * u1y + u1z * u1z)
    u1x /= norm
    u1y /= norm
    u1z /= norm
    if math.fabs(norm - rc) > TOL_CONTACT * rho_a:
        # a groove whose supports nearly touch it at one point (a plane or
        # sphere almost tangent to a's contact sphere): its exact circle is
        # tiny and may lie 1e-6 from the start, which touches both only
        # within the tolerance. The circle through the start keeps those
        # gaps and does not jump
        rc = norm
    u2x = ey * u1z - ez * u1y
    u2y = ez * u1x - ex * u1z
    u2z = ex * u1y - ey * u1x
    if u2x * tx + u2y * ty + u2z * tz < 0.0:
        u2x = -u2x
        u2y = -u2y
        u2z = -u2z
    # the lowest point of the circle (at most half a turn ahead)
    height = math.sqrt(u1z * u1z + u2z * u2z)
    c_end = -1.0
    s_end = 0.0
    if height > 0.0 and u2z < 0.0:
        c_end = -u1z / height
        s_end = -u2z / height
    key_end = progress(c_end, s_end, 1.0)
    # where a support stops pushing: n_k.z - cos(angle) n_j.z = 0, with n.z
    # linear in the circle's height (constant for a wall)
    alpha_a = (oz - az) / rho_a
    beta_a = rc / rho_a
    alpha_b = 0.0
    beta_b = 0.0
    if id_b >= 0:
        alpha_b = (oz - bz) / rho_b
        beta_b = rc / rho_b
    for release in range(2):
        if release == 0:
            den = beta_a - cosine * beta_b
            num = cosine * alpha_b - alpha_a
        else:
            den = beta_b - cosine * beta_a
            num = cosine * alpha_a - alpha_b
        if math.fabs(den) > 1e-15 and rc > 0.0:
            released, c_release, s_release = first_root(u1z, u2z, num / den, START_PROGRESS,
                                                        key_end)
            if released < key_end:
                key_end = released
                c_end = c_release
                s_end = s_release
    return Circle(ox, oy, oz, rc, u1x, u1y, u1z, u2x, u2y, u2z, c_end, s_end, key_end, id_a,
                  id_b)


@jit_inline
def _can_move_towards_axis(x, axis_x, radius):
    """Whether an entry at ``x`` may still move a quarter radius towards the
    drum's axis at ``axis_x``."""
    return math.fabs(x - axis_x) > 0.25 * radius


@jit
def trace(start, stop, fix, insert_xy, insert_z, first_new, rmax, positions, radii, supports,
          xyzr, head, links, top, cell, ncx, ncy, table, period_x, period_y, seed, max_events,
          buf, buf_ids, c_ids, c_n, c_s, c_slot, chosen, path_xyz, path_info, path_count,
          counters, rests):
    """The paths of spheres ``start .. stop-1`` from their insertion points
    ``insert_xy[n - first_new]`` to rest, each computed against the fixed
    spheres ``xyzr`` (N, 4), reading the packing only.

    ``insert_z`` (K,) gives start heights (empty: from above, or from the
    top of a drum): sphere n then starts at ``(insert_xy[n - first_new],
    insert_z[n - first_new])`` and moves from there, as the drum's
    redeposition from where the rotation put it. A start below the floor or
    the drum's lower wall is put on it; a start that overlaps fixed spheres
    is raised on its vertical to the first clear height
    (:func:`_clear_height`, repeated until nothing overlaps); a start that
    would lie above the top of the drum (its upper wall) enters there, as
    from above. A sphere that starts touching its supports (within the
    contact tolerance) is stable at once and does not move.

    With ``fix``, each is
    then fixed (supports, position, cell) before the next starts; without,
    the rests go to ``rests`` (K, 6: x, y, z, three supports) and nothing is
    fixed (a batch against the same packing: a parallel deposit's
    speculation). The arrays are those of :func:`deposit`'s bundles; the
    loop over spheres is here, not around a call per sphere, as a compiled
    call costs a reference-count pair per array argument. ``counters`` (3,)
    accumulates (events, most events of one sphere, candidates buffered).

    Returns ``(status, particle, extra)`` as :func:`deposit`.
    """
    recording = path_xyz.shape[0] > 0
    # the drum wall, if any (one CYLINDER row): its axis, radius and marker
    drum_row = -1
    drum_ax = drum_az = drum_size = 0.0
    drum_marker = codes.NONE
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) == CYLINDER:
            drum_row = row
            drum_ax = table[row, OFFSET]
            drum_az = table[row, HEIGHT]
            drum_size = table[row, SIZE]
            drum_marker = int(table[row, MARKER])
    with_heights = insert_z.shape[0] > 0
    for n in range(start, stop):
        radius = radii[n]
        drum_rho = drum_size - radius
        x = insert_xy[n - first_new, 0]
        y = insert_xy[n - first_new, 1]
        reach_max = (radius + rmax) * (1.0 + TOL_CONTACT)
        z = np.inf
        # the first fall starts from a given height (and stops at once on
        # spheres the start touches within the tolerance: its supports)
        from_height = False
        if with_heights:
            x_w = wrap_x(x, period_x)
            y_w = wrap_x(y, period_y)
            z_top = np.inf
            z = larger(insert_z[n - first_new], radius)  # not below the floor
            if drum_row >= 0:
                # inside the drum wall's cross-section at x (the lower wall
                # lifts a start below it, the upper wall is the top)
                half_chord = math.sqrt(larger(
                    (drum_rho - (x_w - drum_ax)) * (drum_rho + (x_w - drum_ax)), 0.0))
                z = larger(insert_z[n - first_new], drum_az - half_chord)
                z_top = drum_az + half_chord
            # raised out of the fixed spheres it overlaps; each rise leaves
            # the sphere it rose through for good (a vertical line exits a
            # ball once), so this ends
            raised = _clear_height(x_w, y_w, z, radius, reach_max, xyzr, head, links, top, cell,
                                   ncx, ncy, period_x, period_y)
            while raised > z and z < z_top:
                z = raised
                raised = _clear_height(x_w, y_w, z, radius, reach_max, xyzr, head, links, top,
                                       cell, ncx, ncy, period_x, period_y)
            from_height = z < z_top
            if not from_height:
                z = np.inf  # at or above the top of the drum: it enters there
        if drum_row >= 0 and not from_height:
            # where the packing reaches the drum wall above (x, y) (near the
            # wall, where a turned bed stands against it), the sphere enters
            # at the nearest x towards the axis where it fits, in steps of a
            # quarter radius, as in 2D; every step brings x closer to the axis
            blocked = True
            while blocked and _can_move_towards_axis(x, drum_ax, radius):
                x_w = wrap_x(x, period_x)
                half_chord = math.sqrt(larger(
                    (drum_rho - (x_w - drum_ax)) * (drum_rho + (x_w - drum_ax)), 0.0))
                probe_status, _, _, _ = _fall_event(
                    x_w, wrap_x(y, period_y), drum_az + half_chord, radius,
                    drum_az - half_chord, True, 0.0, reach_max, xyzr, head, links, top, cell, ncx,
                    ncy, period_x, period_y, buf, buf_ids, c_ids, 0)
                blocked = probe_status == codes.OVERLAP
                if blocked:
                    x = x - 0.25 * radius if x > drum_ax else x + 0.25 * radius
        path_count[2] = path_count[0]
        if recording:
            record_path(path_xyz, path_info, path_count, n, codes.PATH_START, codes.NONE,
                        codes.NONE, wrap_x(x, period_x), wrap_x(y, period_y), z)
        nc = 0
        mode = FALL
        events = 0
        draw = 0
        still = 0
        status = codes.OK
        extra = 0
        stable = False
        circle = Circle(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
                        codes.NONE, codes.NONE)
        # a groove of the drum wall and sphere g_id (centre g_x, g_y, g_z at
        # distance g_s; the start at g_rho from the axis; branch g_sigma; from
        # g_t0 to g_end in tan(phi / 2)): not a circle
        in_drum_groove = False
        g_id = codes.NONE
        g_x = g_y = g_z = g_s = g_rho = g_sigma = g_t0 = g_end = 0.0
        # one exit (see btr.backend.contacts): the loop ends on rest or failure
        while events < max_events and status == codes.OK and not stable:
            events += 1
            x = wrap_x(x, period_x)
            y = wrap_x(y, period_y)
            x_before = x
            y_before = y
            z_before = z
            if mode == FALL:
                floor_z = radius
                entry = False
                slack = 0.0
                if drum_row >= 0:
                    # where the vertical line meets the lower half of the wall;
                    # a sphere enters at the top of the drum (the upper half)
                    half_chord = math.sqrt(larger(
                        (drum_rho - (x - drum_ax)) * (drum_rho + (x - drum_ax)), 0.0))
                    floor_z = drum_az - half_chord
                    if z == np.inf:
                        z = drum_az + half_chord
                        entry = True
                if from_height:
                    # the start's own fall: never up to a wall rounded above
                    # it, stopped at once by what it already touches
                    floor_z = smaller(floor_z, z)
                    slack = TOL_CONTACT
                    from_height = False
                status, z, m, hit = _fall_event(x, y, z, radius, floor_z, entry, slack,
                                                reach_max, xyzr, head, links, top, cell, ncx, ncy,
                                                period_x, period_y, buf, buf_ids, c_ids, nc)
                if status == codes.OVERLAP:
                    # the entry is blocked: the detail names the sphere that
                    # blocks it as -2 - id (an overlap found later is >= 0)
                    m = -2 - buf_ids[hit]
            elif in_drum_groove:
                x_lo, x_hi, y_lo, y_hi, z_lo, z_hi = _drum_groove_box(
                    drum_ax, drum_az, g_rho, g_x, g_y, g_z, g_s, g_sigma, g_t0, g_end)
                m = box_candidates(head, links, top, xyzr, buf_ids, radius, reach_max,
                                   1.0 + TOL_CONTACT, x_lo, x_hi, y_lo, y_hi, z_lo, z_hi,
                                   g_x, g_y, g_z, cell, ncx, ncy, period_x, period_y)
                status = codes.OK if m >= 0 else codes.BUFFER_FULL
                hit = -1
                if status != codes.OK:
                    m = buf_ids.shape[0]
                else:
                    x, y, z, m, hit = _drum_groove_event(
                        radius, xyzr, period_x, period_y, buf, buf_ids, c_ids, nc, m, g_id,
                        drum_ax, drum_az, g_rho, g_x, g_y, g_z, g_s, g_sigma, g_t0, g_end, x_lo,
                        x_hi, y_lo, y_hi, z_lo, z_hi)
            else:
                x_lo, x_hi, y_lo, y_hi, z_lo, z_hi = _arc_box(circle)
                # the ids of the spheres within their reach of the arc's box (called
                # here, not in a helper: an inlined helper that passes its arrays on
                # to a compiled call costs a reference-count pair per array)
                m = box_candidates(head, links, top, xyzr, buf_ids, radius, reach_max,
                                   1.0 + TOL_CONTACT, x_lo, x_hi, y_lo, y_hi, z_lo, z_hi,
                                   circle.ox, circle.oy, circle.oz, cell, ncx, ncy, period_x,
                                   period_y)
                status = codes.OK if m >= 0 else codes.BUFFER_FULL
                hit = -1
                if status != codes.OK:
                    m = buf_ids.shape[0]  # the detail of a full buffer: its capacity
                else:
                    x, y, z, m, hit = _roll_event(x, y, z, circle, radius, xyzr, table, period_x,
                                                  period_y, buf, buf_ids, c_ids, nc, m, x_lo, x_hi,
                                                  y_lo, y_hi, z_lo, z_hi)
            extra = m
            if status == codes.OK:
                counters[2] += m
                status, nc, extra = collect_particles(x, y, z, radius, buf, buf_ids, m, hit, c_ids,
                                                      c_n, c_s, c_slot)
            if status == codes.OK:
                status, nc = collect_boundaries(table, x, y, z, radius, c_ids, c_n, c_s, c_slot,
                                                nc)
                extra = nc
                if drum_row >= 0:
                    # the drum wall as a sphere of negative radius: its
                    # contact distance is minus the centre's distance from
                    # the axis (see motion3d.feasible)
                    for k in range(nc):
                        if c_slot[k] < 0 and c_ids[k] == drum_marker:
                            c_s[k] = -drum_rho
            if status == codes.OK:
                sort_contacts(c_ids, c_n, c_s, c_slot, nc)
                kind_done = codes.PATH_FALL
                if mode == ROLL1:
                    kind_done = codes.PATH_ROLL
                elif mode == ROLL2:
                    kind_done = codes.PATH_GROOVE
                if recording:
                    record_path(path_xyz, path_info, path_count, n, kind_done,
                                codes.NONE if mode == FALL else circle.id_a,
                                codes.NONE if mode == FALL else circle.id_b, wrap_x(x, period_x),
                                wrap_x(y, period_y), z)
                mode, slot_a, slot_b, tx, ty, tz, used = decide(c_ids, c_n, c_s, nc, seed, n, draw)
                draw += used
                moved = not (x == x_before and y == y_before and z == z_before)
                still, stuck = count_still(still, moved, mode == STABLE)
                if stuck:
                    status = codes.STUCK
                    extra = events
                elif mode == STABLE:
                    stable = True
                    x = wrap_x(x, period_x)
                    y = wrap_x(y, period_y)
                    if recording:
                        record_path(path_xyz, path_info, path_count, n, codes.PATH_REST,
                                    codes.NONE, codes.NONE, x, y, z)
                elif mode != FALL:
                    # the circle of the roll, from the supports' data in the buffer
                    # (read here: see _arc_boundaries); a wall is never support a,
                    # but the drum wall carries a roll alone, and its groove with a
                    # sphere is not a circle
                    in_drum_groove = False
                    if mode == ROLL1 and c_s[slot_a] < 0.0:
                        circle = _wall_circle(x, y, z, drum_ax, drum_az, c_ids[slot_a], tx, ty,
                                              tz)
                    elif mode == ROLL2 and (c_s[slot_a] < 0.0 or c_s[slot_b] < 0.0):
                        if c_s[slot_a] < 0.0:
                            slot_a, slot_b = slot_b, slot_a
                        i = c_slot[slot_a]
                        g_id = c_ids[slot_a]
                        g_x = buf[i, 0]
                        g_y = buf[i, 1]
                        g_z = buf[i, 2]
                        g_rho, g_s, g_sigma, g_t0, g_end = _drum_groove_setup(
                            x, y, z, g_x, g_y, g_z, drum_ax, drum_az, ty)
                        in_drum_groove = True
                        # its supports, for the recorded path
                        circle = Circle(g_x, g_y, g_z, g_s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
                                        0.0, g_id, c_ids[slot_b])
                    else:
                        if c_ids[slot_a] < 0:
                            slot_a, slot_b = slot_b, slot_a
                        i = c_slot[slot_a]
                        rho_a = radius + buf[i, 3]
                        if mode == ROLL1:
                            circle = _roll_circle(x, y, z, buf[i, 0], buf[i, 1], buf[i, 2], rho_a,
                                                  c_ids[slot_a], tx, ty, tz)
                        else:
                            id_b = c_ids[slot_b]
                            j = c_slot[slot_b]
                            wall_level = 0.0
                            if id_b >= 0:
                                bx, by, bz = buf[j, 0], buf[j, 1], buf[j, 2]
                                rho_b = radius + buf[j, 3]
                            else:
                                bx, by, bz, rho_b = c_n[slot_b, 0], c_n[slot_b, 1], 0.0, 0.0
                                for row in range(table.shape[0]):
                                    if int(table[row, MARKER]) == id_b:
                                        side = table[row, SIDE]
                                        wall_level = (table[row, OFFSET] + side * radius) * side
                            circle = _groove_circle(x, y, z, buf[i, 0], buf[i, 1], buf[i, 2],
                                                    rho_a, c_ids[slot_a], id_b, bx, by, bz, rho_b,
                                                    wall_level, tx, ty, tz)
        if status == codes.OK and not stable:
            status = codes.MAX_EVENTS
            extra = events
        if status != codes.OK:
            return status, n, extra
        choose_supports(c_ids, c_n, nc, chosen)
        if fix:
            positions[n, 0] = x
            positions[n, 1] = y
            positions[n, 2] = z
            supports[n, 0] = chosen[0]
            supports[n, 1] = chosen[1]
            supports[n, 2] = chosen[2]
            xyzr[n, 0] = x
            xyzr[n, 1] = y
            xyzr[n, 2] = z
            xyzr[n, 3] = radius
            grid_insert(n, positions, head, links, top, cell, ncx, ncy)
        else:
            rests[n - start, 0] = x
            rests[n - start, 1] = y
            rests[n - start, 2] = z
            rests[n - start, 3] = chosen[0]
            rests[n - start, 4] = chosen[1]
            rests[n - start, 5] = chosen[2]
        counters[0] += events
        if events > counters[1]:
            counters[1] = events
    return codes.OK, stop, 0


@jit
def deposit(spheres, grid, bounds, insert_xy, insert_z, first_new, start, stop, rmax, seed,
            max_events, counters, scratch, paths):
    """Deposit spheres ``start .. stop-1`` (radii already set).

    ``insert_xy[n - first_new]`` is where sphere ``n`` enters (x, y), from
    above or, with ``insert_z`` (K,; empty: none), from the height
    ``insert_z[n - first_new]`` (see :func:`trace`).
    ``counters`` (3,) accumulates (events, largest event count of one
    sphere, candidates buffered). ``grid`` is the cell grid of
    :mod:`btr.backend.spatial3d`, ``bounds`` the container, ``scratch``
    from :func:`scratch_arrays`, ``paths`` a
    :class:`~btr.backend.paths.PathBuffer` (recording when it has rows).

    Returns ``(status, particle, extra)``: :data:`codes.OK` with ``particle ==
    stop``, or a code for the sphere that could not be finished.
    """
    positions, radii, supports, xyzr = spheres
    head, links, top, cell, ncx, ncy = grid
    table, period_x, period_y = bounds
    buf, buf_ids, c_ids, c_n, c_s, c_slot, chosen = scratch
    path_xyz, path_info, path_count = paths
    return trace(start, stop, True, insert_xy, insert_z, first_new, rmax, positions, radii,
                 supports, xyzr, head, links, top, cell, ncx, ncy, table, period_x, period_y,
                 seed, max_events, buf, buf_ids, c_ids, c_n, c_s, c_slot, chosen, path_xyz,
                 path_info, path_count, counters, np.empty((0, 6)))

