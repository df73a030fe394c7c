"""The 3D kernel for rigid clusters of spheres (issue 13).

A cluster is a set of spheres with fixed relative positions; its reference
point is its centre of mass ``g`` (weights r^3). It moves by steepest
descent of ``g`` under one-sided contact constraints, with three motions:

* **fall**: a vertical translation until a sphere of the cluster touches a
  fixed sphere, the floor or a wall;
* **pivot** on one fixed sphere ``p``: a rotation about the horizontal axis
  through p's centre perpendicular to ``d = g - p``, ``omega = e_z x d /
  |e_z x d|``, which moves ``g`` in the vertical plane of ``d`` (so the axis
  is constant during the swing); every contact with ``p`` is kept;
* **hinge** on two fixed spheres ``p, q``: a rotation about the line through
  their centres (or, against a wall, about the line through ``p`` along the
  wall's normal), in the sense that lowers ``g``.

Every event of a rotation by ``t`` is ``A cos t + B sin t = C`` (a contact
with a fixed sphere, the floor, a wall; the release where a kept contact's
sphere comes down to the height of the obstacle's centre; the lowest point
of ``g``; in a hinge the *disconnect* where the pivot on one support alone
starts to open the other, which is linear in ``cos t, sin t`` because the
dot products of vectors that turn together do not change). The first root
in the descending sense is taken; no small steps.

After every motion all contacts within ``TOL_CONTACT`` (``JAM_GAP`` for a
body wedged in a creep, see :data:`CREEP_DROP`) are gathered and the
feasible motion (every other contact opens or is tangent and curves away,
decided by derivatives) that lowers ``g`` fastest (descent of ``g`` per unit
of its displacement) is taken. None: the cluster is stable. A cluster that
touches the floor is fixed. A centre of mass exactly above a pivot (or a
hinge's crest) draws the direction from the counter-based draws of
:mod:`btr.backend.rng`, keyed by the cluster's first row.

Only the *accessible* spheres of a cluster (those a probe of the smallest
radius can touch, computed once per cluster by :func:`accessible_spheres`)
are tested for contacts, and only they enter the grid of fixed spheres: an
inner sphere can never be touched, so the cost grows with the surface.

Fixed spheres live in the hashed cell grid of :mod:`btr.backend.spatial3d`
(``xyzr`` rows ``(x, y, z, r)``, periodic axes folded). A fall walks the
cell levels of the columns under the cluster from the top down and stops
once no lower level can be met first; a rotation reads the cells around the
bounding box of its spheres' circles (:func:`btr.backend.spatial3d.
box_candidates`).
"""
import math

import numpy as np

from . import codes
from .coverage3d import _add_cap, _usable_point
from .deposit3d import trace
from .jit import jit, jit_inline
from .motion3d import choose_supports
from .rng import uniform
from .scalar import larger, smaller
from .spatial3d import box_candidates, cell_span, column_key, fold, grid_insert, min_image
from .table import AXIS, MARKER, OFFSET, PLANE, SIDE, TYPE
from .tolerances import (
    CREEP_DROP,
    CREEP_EVENTS,
    JAM_GAP,
    MAX_STILL_EVENTS,
    TOL_CONTACT,
    TOL_DIRECTION,
    TOL_LEVEL,
    TOL_START,
    TOL_TANGENT,
    TOL_TOP,
)

TWO_PI = 2.0 * math.pi
#: contacts one cluster may have at once
CONTACT_CAPACITY = 512
#: candidate motions examined at one event (fall, pivots, hinges)
MOTION_CAPACITY = 4096
#: a rotation whose root lies beyond this angle does not happen
NO_EVENT = 10.0
#: a body with at least this many accessible spheres searches its first
#: contact in a rotation up to a trial angle first, which moves its farthest
#: sphere by TRIAL_ARC times its smallest radius, doubled until a contact
#: comes before it (see :func:`first_pair_root`; smaller bodies search the
#: whole swing at once)
TRIAL_MIN_SPHERES = 32
TRIAL_ARC = 0.5

# motions
FALL = codes.FALL
PIVOT = codes.ROLL1
HINGE = codes.ROLL2
STABLE = codes.STABLE


@jit_inline
def entering_root(a, b, c):
    """The smallest ``t`` in [0, 2 pi) where ``f(t) = a cos t + b sin t - c``
    falls through zero (outside to inside), ``NO_EVENT`` if it never does.
    ``f(0) < 0`` with ``f'(0) < 0`` (already inside and going deeper) gives 0."""
    out = NO_EVENT
    amplitude = math.hypot(a, b)
    if a - c < 0.0 and b < 0.0:
        out = 0.0
    elif amplitude > 0.0 and c <= amplitude and c >= -amplitude:
        t = math.atan2(b, a) + math.acos(c / amplitude)
        if t < 0.0:
            t += TWO_PI
        if t >= TWO_PI:
            t -= TWO_PI
        out = t
    return out


@jit_inline
def lowest_root(a, b):
    """The ``t`` in (0, 2 pi] where ``a cos t + b sin t`` is smallest."""
    t = math.atan2(b, a) + math.pi
    if t <= 0.0:
        t += TWO_PI
    if t > TWO_PI:
        t -= TWO_PI
    return t


@jit_inline
def arc_range(centre, p, t, bound):
    """The range of ``centre + p cos u + t sin u`` over ``u`` in [0, bound]
    (``bound`` <= 2 pi): ``(low, high)``."""
    start = centre + p
    end = centre + p * math.cos(bound) + t * math.sin(bound)
    low = smaller(start, end)
    high = larger(start, end)
    amplitude = math.hypot(p, t)
    top = math.atan2(t, p)  # where the value is largest
    if top < 0.0:
        top += TWO_PI
    if top <= bound:
        high = centre + amplitude
    bottom = top + math.pi
    if bottom >= TWO_PI:
        bottom -= TWO_PI
    if bottom <= bound:
        low = centre - amplitude
    return low, high


@jit_inline
def descends(dx, dy, dz, wx, wy, wz):
    """Whether the rotation about the unit axis ``w`` lowers the point at
    ``d`` from the axis before its lowest point, computed as the kernel
    computes that point (so the two agree to the last bit): the lowest point
    lies less than half a turn ahead, and the drop to it is beyond rounding."""
    dot = dx * wx + dy * wy + dz * wz
    px = dx - dot * wx
    py = dy - dot * wy
    pz = dz - dot * wz
    turn_z = wx * py - wy * px
    rho = math.sqrt(px * px + py * py + pz * pz)
    return lowest_root(pz, turn_z) < math.pi and rho + pz > 1e-12 * rho


@jit
def _body_cells(offsets, lo, hi, side, order, cell_start, shape):
    """A cell list of the rows ``lo .. hi-1``: ``order`` (hi - lo,) rows sorted
    by cell, ``cell_start`` (cells + 1,), cells of ``side``; ``shape`` (3,)
    receives the cells per axis; returns the lower corner (3,)."""
    corner = np.empty(3)
    for axis in range(3):
        low = 1e300
        high = -1e300
        for i in range(lo, hi):
            low = smaller(low, offsets[i, axis])
            high = larger(high, offsets[i, axis])
        corner[axis] = low
        shape[axis] = int((high - low) / side) + 1
    count = shape[0] * shape[1] * shape[2]
    cell_of = np.empty(hi - lo, dtype=np.int64)
    for c in range(count + 1):
        cell_start[c] = 0
    for i in range(lo, hi):
        ix = int((offsets[i, 0] - corner[0]) / side)
        iy = int((offsets[i, 1] - corner[1]) / side)
        iz = int((offsets[i, 2] - corner[2]) / side)
        c = (ix * shape[1] + iy) * shape[2] + iz
        cell_of[i - lo] = c
        cell_start[c + 1] += 1
    for c in range(count):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:count].copy()
    for i in range(lo, hi):
        c = cell_of[i - lo]
        order[fill[c]] = i
        fill[c] += 1
    return corner


@jit
def accessible_spheres(offsets, radii, body_start, probe, out):
    """Set ``out[i]`` (bool) for the rows of each body that a sphere of radius
    ``probe`` can touch from outside the body (exact cap coverage of the
    probe sphere by the body's own exclusion spheres, caps shrunk by 1e-9 so
    that a probe that just fits counts, as in :mod:`btr.backend.coverage3d`).
    Bodies of more than 32 spheres use a cell list of their own.

    Args:
        offsets: (M, 3) sphere centres relative to the body (any frame).
        radii: (M,) radii.
        body_start: (B + 1,) first row of each body (relative to these arrays).
        probe: the smallest radius of every sphere that can come (> 0).
        out: (M,) bool output.
    """
    largest = 1
    for b in range(body_start.shape[0] - 1):
        largest = max(largest, body_start[b + 1] - body_start[b])
    caps = np.empty((largest, 4))
    arcs = np.empty((largest, 2))
    witness = np.empty((0, 3))
    centre = np.empty(3)
    order = np.empty(largest, dtype=np.int64)
    shape = np.empty(3, dtype=np.int64)
    for b in range(body_start.shape[0] - 1):
        lo = body_start[b]
        hi = body_start[b + 1]
        big = hi - lo > 32
        rmax = 0.0
        for i in range(lo, hi):
            rmax = larger(rmax, radii[i])
        side = 2.0 * (rmax + probe)
        corner = np.zeros(3)
        cell_start = np.zeros(1, dtype=np.int64)
        if big:
            # the cells of the body's box
            count_cells = 1
            for axis in range(3):
                low = 1e300
                high = -1e300
                for i in range(lo, hi):
                    low = smaller(low, offsets[i, axis])
                    high = larger(high, offsets[i, axis])
                count_cells *= int((high - low) / side) + 1
            cell_start = np.empty(count_cells + 1, dtype=np.int64)
            corner = _body_cells(offsets, lo, hi, side, order, cell_start, shape)
        for i in range(lo, hi):
            rho = radii[i] + probe
            count = 0
            if big:
                ix = int((offsets[i, 0] - corner[0]) / side)
                iy = int((offsets[i, 1] - corner[1]) / side)
                iz = int((offsets[i, 2] - corner[2]) / side)
                x_lo = larger(ix - 1, 0)
                x_hi = smaller(ix + 1, shape[0] - 1)
                y_lo = larger(iy - 1, 0)
                y_hi = smaller(iy + 1, shape[1] - 1)
                z_lo = larger(iz - 1, 0)
                z_hi = smaller(iz + 1, shape[2] - 1)
            else:
                x_lo = 0
                x_hi = 0
                y_lo = 0
                y_hi = 0
                z_lo = 0
                z_hi = 0
            for cx in range(x_lo, x_hi + 1):
                for cy in range(y_lo, y_hi + 1):
                    for cz in range(z_lo, z_hi + 1):
                        if big:
                            c = (cx * shape[1] + cy) * shape[2] + cz
                            first = cell_start[c]
                            last = cell_start[c + 1]
                        else:
                            first = lo
                            last = hi
                        for e in range(first, last):
                            j = order[e] if big else e
                            if j == i or count < 0:
                                continue
                            dx = offsets[j, 0] - offsets[i, 0]
                            dy = offsets[j, 1] - offsets[i, 1]
                            dz = offsets[j, 2] - offsets[i, 2]
                            rho_j = radii[j] + probe
                            d2 = dx * dx + dy * dy + dz * dz
                            if d2 >= (rho + rho_j) * (rho + rho_j):
                                continue
                            if d2 <= 0.0:
                                if rho_j >= rho:
                                    count = -1
                                continue
                            d = math.sqrt(d2)
                            count = _add_cap(caps, count, dx / d, dy / d, dz / d,
                                             (rho * rho + d2 - rho_j * rho_j)
                                             / (2.0 * rho * d) + 1e-9)
            for axis in range(3):
                centre[axis] = offsets[i, axis]
            out[i] = count >= 0 and _usable_point(caps, count, arcs, witness, 0, centre, rho)


@jit
def rotation_feasible(bpos, ct_k, ct_obj, ct_row, ct_c, nct, table, ax, ay, az,
                      wx, wy, wz, keep_a, keep_b):
    """Whether the rotation about the axis through ``(ax, ay, az)`` along the
    unit vector ``(wx, wy, wz)`` presses into no contact other than those with
    the obstacles ``keep_a`` and ``keep_b`` (sphere ids, or boundary markers
    for ``keep_b``), which it keeps. A sphere contact is opened when the
    slope of its gap is at least ``TOL_TANGENT``, a tangent one (within
    that) when the motion curves away from it (second derivative >= 0); for
    a wall the band is ``TOL_LEVEL`` (a pivot that presses a wall at a slope
    of 1e-9 crept along it in steps of 1e-6 instead of taking the hinge on
    the sphere and the wall)."""
    ok = True
    for i in range(nct):
        obj = ct_obj[i]
        if obj == keep_a or obj == keep_b:
            continue
        k = ct_k[i]
        mx = bpos[k, 0] - ax
        my = bpos[k, 1] - ay
        mz = bpos[k, 2] - az
        # velocity w x m and acceleration w x (w x m) of the sphere's centre
        vx = wy * mz - wz * my
        vy = wz * mx - wx * mz
        vz = wx * my - wy * mx
        accx = wy * vz - wz * vy
        accy = wz * vx - wx * vz
        accz = wx * vy - wy * vx
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        if speed <= 0.0:
            continue  # on the axis: the sphere does not move
        if obj >= 0:
            nx = bpos[k, 0] - ct_c[i, 0]
            ny = bpos[k, 1] - ct_c[i, 1]
            nz = bpos[k, 2] - ct_c[i, 2]
            dist = math.sqrt(nx * nx + ny * ny + nz * nz)
            slope = (nx * vx + ny * vy + nz * vz) / (dist * speed)
            curvature = speed * speed + nx * accx + ny * accy + nz * accz
        else:
            row = ct_row[i]
            axis = int(table[row, AXIS])
            side = table[row, SIDE]
            if axis == 0:
                slope = side * vx / speed
                curvature = side * accx
            elif axis == 1:
                slope = side * vy / speed
                curvature = side * accy
            else:
                slope = side * vz / speed
                curvature = side * accz
        # a wall is strict (as in the 3D engine): a motion that presses into it
        # by more than rounding is refused; else a sphere contact within
        # TOL_TANGENT of tangent is decided by the curvature
        band = TOL_TANGENT if obj >= 0 else TOL_LEVEL
        if slope < -band:
            ok = False
        elif slope < band and curvature < 0.0:
            ok = False
    return ok


@jit
def decide(bpos, ct_k, ct_obj, ct_row, ct_c, nct, table, gx, gy, gz, seed, key, draws,
           motion_out):
    """The next motion of a cluster with centre of mass ``g`` and the contacts
    ``ct_*[:nct]`` (sorted by obstacle, then cluster row).

    Writes ``motion_out = (kind, ax, ay, az, wx, wy, wz, keep_a, keep_b)``
    (axis point, unit axis, kept obstacles) and returns ``(kind, draws)``
    with the updated draw counter."""
    kind = STABLE
    for i in range(nct):
        if ct_obj[i] == codes.FLOOR:
            motion_out[0] = STABLE
            return STABLE, draws
    # fall: every sphere contact below its sphere (walls are vertical)
    fall_ok = True
    for i in range(nct):
        if ct_obj[i] >= 0:
            k = ct_k[i]
            nx = bpos[k, 0] - ct_c[i, 0]
            ny = bpos[k, 1] - ct_c[i, 1]
            nz = bpos[k, 2] - ct_c[i, 2]
            if nz > TOL_DIRECTION * math.sqrt(nx * nx + ny * ny + nz * nz):
                fall_ok = False
    if fall_ok:
        motion_out[0] = FALL
        return FALL, draws
    best_rate = -1.0
    kind = STABLE
    balanced_found = False
    bal = np.empty(9)
    for i in range(nct):
        p = ct_obj[i]
        if p < 0 or (i > 0 and ct_obj[i - 1] == p):
            continue
        ax = ct_c[i, 0]
        ay = ct_c[i, 1]
        az = ct_c[i, 2]
        # pivot on p
        dx = gx - ax
        dy = gy - ay
        dz = gz - az
        dh = math.hypot(dx, dy)
        dl = math.sqrt(dh * dh + dz * dz)
        if dh > TOL_TOP * dl:
            wx = -dy / dh
            wy = dx / dh
            rate = dh / dl
            if rate > best_rate and descends(dx, dy, dz, wx, wy, 0.0) and rotation_feasible(
                    bpos, ct_k, ct_obj, ct_row, ct_c, nct, table, ax, ay, az, wx, wy, 0.0, p, p):
                best_rate = rate
                kind = PIVOT
                motion_out[1] = ax
                motion_out[2] = ay
                motion_out[3] = az
                motion_out[4] = wx
                motion_out[5] = wy
                motion_out[6] = 0.0
                motion_out[7] = p
                motion_out[8] = p
        elif not balanced_found and dz > 0.0:
            # g exactly above p: a drawn horizontal axis
            phi = TWO_PI * uniform(seed, key, draws)
            draws += 1
            wx = math.cos(phi)
            wy = math.sin(phi)
            if rotation_feasible(bpos, ct_k, ct_obj, ct_row, ct_c, nct, table, ax, ay, az,
                                 wx, wy, 0.0, p, p):
                balanced_found = True
                bal[0] = PIVOT
                bal[1] = ax
                bal[2] = ay
                bal[3] = az
                bal[4] = wx
                bal[5] = wy
                bal[6] = 0.0
                bal[7] = p
                bal[8] = p
    # hinges on p and a later obstacle (a sphere or a wall), unless a pivot
    # is feasible: a pivot on p is the steepest rotation about p, and at a
    # disconnect the two tie
    for i in range(nct):
        p = ct_obj[i]
        if kind == PIVOT or p < 0 or (i > 0 and ct_obj[i - 1] == p):
            continue
        ax = ct_c[i, 0]
        ay = ct_c[i, 1]
        az = ct_c[i, 2]
        dx = gx - ax
        dy = gy - ay
        dz = gz - az
        dl = math.sqrt(dx * dx + dy * dy + dz * dz)
        for j in range(nct):
            q = ct_obj[j]
            # each pair of spheres once; walls sort first (negative markers)
            if q == p or (j > 0 and ct_obj[j - 1] == q) or q == codes.FLOOR or \
                    (q >= 0 and j <= i):
                continue
            if q >= 0:
                ux = ct_c[j, 0] - ax
                uy = ct_c[j, 1] - ay
                uz = ct_c[j, 2] - az
            else:
                axis = int(table[ct_row[j], AXIS])
                ux = 1.0 if axis == 0 else 0.0
                uy = 1.0 if axis == 1 else 0.0
                uz = 0.0
            ul = math.sqrt(ux * ux + uy * uy + uz * uz)
            if ul <= 0.0:
                continue
            ux /= ul
            uy /= ul
            uz /= ul
            # velocity of g for a unit turn: u x d
            tx = uy * dz - uz * dy
            ty = uz * dx - ux * dz
            tz = ux * dy - uy * dx
            tl = math.sqrt(tx * tx + ty * ty + tz * tz)
            if tl <= TOL_TOP * dl:
                continue  # g on the hinge's line
            if math.fabs(tz) > TOL_LEVEL * tl:
                sense = -1.0 if tz > 0.0 else 1.0
                rate = math.fabs(tz) / tl
                if rate > best_rate and descends(dx, dy, dz, sense * ux, sense * uy,
                                                 sense * uz) and rotation_feasible(
                        bpos, ct_k, ct_obj, ct_row, ct_c, nct, table, ax, ay, az,
                        sense * ux, sense * uy, sense * uz, p, q):
                    best_rate = rate
                    kind = HINGE
                    motion_out[1] = ax
                    motion_out[2] = ay
                    motion_out[3] = az
                    motion_out[4] = sense * ux
                    motion_out[5] = sense * uy
                    motion_out[6] = sense * uz
                    motion_out[7] = p
                    motion_out[8] = q
            elif not balanced_found and dz - (dx * ux + dy * uy + dz * uz) * uz > 0.0:
                # a crest (g above the hinge's line): either sense, drawn
                sense = 1.0 if uniform(seed, key, draws) < 0.5 else -1.0
                draws += 1
                for attempt in range(2):
                    if balanced_found:
                        continue
                    if attempt == 1:
                        sense = -sense
                    if rotation_feasible(bpos, ct_k, ct_obj, ct_row, ct_c, nct, table,
                                         ax, ay, az, sense * ux, sense * uy, sense * uz,
                                         p, q):
                        balanced_found = True
                        bal[0] = HINGE
                        bal[1] = ax
                        bal[2] = ay
                        bal[3] = az
                        bal[4] = sense * ux
                        bal[5] = sense * uy
                        bal[6] = sense * uz
                        bal[7] = p
                        bal[8] = q
    if best_rate > TOL_LEVEL:
        motion_out[0] = kind
        return kind, draws
    if balanced_found:
        for m in range(9):
            motion_out[m] = bal[m]
        return int(bal[0]), draws
    motion_out[0] = STABLE
    return STABLE, draws


@jit
def _sort_contacts(ct_k, ct_obj, ct_row, ct_c, nct):
    """Sort the contacts by (obstacle, cluster row), insertion sort (few)."""
    for i in range(1, nct):
        j = i
        while j > 0 and (ct_obj[j - 1] > ct_obj[j] or
                         (ct_obj[j - 1] == ct_obj[j] and ct_k[j - 1] > ct_k[j])):
            ct_obj[j - 1], ct_obj[j] = ct_obj[j], ct_obj[j - 1]
            ct_k[j - 1], ct_k[j] = ct_k[j], ct_k[j - 1]
            ct_row[j - 1], ct_row[j] = ct_row[j], ct_row[j - 1]
            for axis in range(3):
                ct_c[j - 1, axis], ct_c[j, axis] = ct_c[j, axis], ct_c[j - 1, axis]
            j -= 1


@jit_inline
def _sphere_touches(x, y, z, cx, cy, cz, s, gap_tol):
    """Whether a body's sphere at (x, y, z) touches the fixed sphere at
    (cx, cy, cz), ``s`` the sum of their radii: gap within ``gap_tol * s``
    (the contact test of :func:`gather_contacts` and :func:`stable_check`,
    with ``TOL_CONTACT`` or ``JAM_GAP``). Scalars only."""
    dx = x - cx
    dy = y - cy
    dz = z - cz
    return math.sqrt(dx * dx + dy * dy + dz * dz) - s <= gap_tol * s


@jit_inline
def record_contact(ct_k, ct_obj, ct_row, ct_c, slot, k, obj, row, cx, cy, cz):
    """Write contact ``slot`` of the contact arrays: the body's sphere ``k``
    touches ``obj`` (a fixed sphere, ``row`` -1, centre ``(cx, cy, cz)`` as
    the body sees it; or a boundary's marker, ``row`` its table row, centre
    0)."""
    ct_k[slot] = k
    ct_obj[slot] = obj
    ct_row[slot] = row
    ct_c[slot, 0] = cx
    ct_c[slot, 1] = cy
    ct_c[slot, 2] = cz


@jit_inline
def _plane_touches(coordinate, radius, offset, side, gap_tol):
    """Whether a sphere of ``radius`` whose centre lies at ``coordinate``
    along a plane's axis touches the plane (``offset``, facing ``side``):
    gap within ``gap_tol * radius``, as :func:`_sphere_touches`."""
    return side * (coordinate - offset) - radius <= gap_tol * radius


@jit_inline
def bin_spheres(bpos, acc_rows, n_acc, lo_x, hi_x, lo_y, hi_y, lo_z, hi_z, side, flat,
                binned_rows):
    """The accessible rows ``acc_rows[:n_acc]`` binned into cubic cells
    (``flat``: square columns in x, y) over the box of their centres in
    ``bpos``, z fastest, so that each sphere search reads only the cells
    within its reach. ``side`` is the smallest side of a cell (larger when
    there would be more than ``4 n_acc + 4096`` cells).

    Returns ``(cell_start, x0, y0, z0, side, nx, ny, nz)``: the rows of cell
    ``(ix * ny + iy) * nz + iz`` are ``binned_rows[cell_start[key]:
    cell_start[key + 1]]``, the cell of a point ``(x, y, z)`` is
    ``int((x - x0) / side)`` etc., clamped (see :func:`cell_range`)."""
    x0 = lo_x
    y0 = lo_y
    z0 = lo_z
    while True:
        nx = int((hi_x - x0) / side) + 1
        ny = int((hi_y - y0) / side) + 1
        nz = 1 if flat else int((hi_z - z0) / side) + 1
        if nx * ny * nz <= 4 * n_acc + 4096:
            break
        side *= 1.5
    keys = np.empty(n_acc, dtype=np.int64)
    for a in range(n_acc):
        k = acc_rows[a]
        ix = min(int((bpos[k, 0] - x0) / side), nx - 1)
        iy = min(int((bpos[k, 1] - y0) / side), ny - 1)
        iz = 0 if flat else min(int((bpos[k, 2] - z0) / side), nz - 1)
        keys[a] = (ix * ny + iy) * nz + iz
    order = np.empty(n_acc, dtype=np.int64)
    cell_start = counting_sort(keys, n_acc, nx * ny * nz, order)
    for slot in range(n_acc):
        binned_rows[slot] = acc_rows[order[slot]]
    return cell_start, x0, y0, z0, side, nx, ny, nz


@jit_inline
def counting_sort(keys, count, n_cells, order):
    """The items ``0 .. count - 1`` sorted by their cell ``keys[item]`` (in
    ``0 .. n_cells - 1``), stably: ``order[:count]``. Returns ``cell_start``
    (n_cells + 1,): the items of cell ``key`` are ``order[cell_start[key]:
    cell_start[key + 1]]``."""
    cell_start = np.zeros(n_cells + 1, dtype=np.int64)
    for item in range(count):
        cell_start[keys[item] + 1] += 1
    for key in range(n_cells):
        cell_start[key + 1] += cell_start[key]
    for item in range(count):
        slot = cell_start[keys[item]]
        cell_start[keys[item]] = slot + 1
        order[slot] = item
    # the scatter moved each start to the next cell's: shift back
    for key in range(n_cells, 0, -1):
        cell_start[key] = cell_start[key - 1]
    cell_start[0] = 0
    return cell_start


@jit_inline
def cell_range(low, high, origin, side, n):
    """The cells ``[first, last]`` (of ``n`` of ``side`` from ``origin``) that
    meet ``[low, high]``; empty (``first > last``) if none."""
    first = int(math.floor((low - origin) / side))
    last = int(math.floor((high - origin) / side))
    return max(first, 0), min(last, n - 1)


@jit
def gather_contacts(bpos, brad, acc_rows, n_acc, xyzr, head, links, top, cell, ncx, ncy,
                    period_x, period_y, table, buf_ids, known, stamp, visit, ct_k, ct_obj,
                    ct_row, ct_c, gap_tol, binned_rows):
    """All contacts (relative gap <= ``gap_tol``: TOL_CONTACT, or JAM_GAP for a
    wedged body, then with ``known = -1``) of the accessible spheres
    ``acc_rows[:n_acc]`` (local rows of ``bpos``) with fixed spheres and
    boundaries, sorted; returns their number, -1 when ``buf_ids`` is too
    small, -2 when there are more than ``CONTACT_CAPACITY``.

    With ``known >= 0`` the candidates are ``buf_ids[:known]`` (those of the
    rotation that just ended, which hold every sphere within reach of its
    end), else they are searched in the grid. ``stamp`` (N,) and ``visit``
    skip a sphere listed twice (merged chains). ``binned_rows`` (at least
    ``n_acc``): scratch for the accessible spheres binned into cells
    (:func:`bin_spheres`), so that each candidate is tested against those
    within its reach only; the contacts are sorted at the end, so the
    order of the tests does not show."""
    lo_x = 1e300
    lo_y = 1e300
    lo_z = 1e300
    hi_x = -1e300
    hi_y = -1e300
    hi_z = -1e300
    radius = 0.0
    for a in range(n_acc):
        k = acc_rows[a]
        lo_x = smaller(lo_x, bpos[k, 0])
        hi_x = larger(hi_x, bpos[k, 0])
        lo_y = smaller(lo_y, bpos[k, 1])
        hi_y = larger(hi_y, bpos[k, 1])
        lo_z = smaller(lo_z, bpos[k, 2])
        hi_z = larger(hi_z, bpos[k, 2])
        radius = larger(radius, brad[k])
    ox = 0.5 * (lo_x + hi_x)
    oy = 0.5 * (lo_y + hi_y)
    oz = 0.5 * (lo_z + hi_z)
    scale = 1.0 + 4.0 * gap_tol
    reach_max = (radius + cell[2] * 0.5) * scale
    if known >= 0:
        m = known
    else:
        m = box_candidates(head, links, top, xyzr, buf_ids, radius, reach_max, scale,
                           lo_x, hi_x, lo_y, hi_y, lo_z, hi_z, ox, oy, oz, cell, ncx, ncy,
                           period_x, period_y)
    if m < 0:
        return -1
    cell_start, x0, y0, z0, side, nx, ny, nz = bin_spheres(
        bpos, acc_rows, n_acc, lo_x, hi_x, lo_y, hi_y, lo_z, hi_z, reach_max, False,
        binned_rows)
    nct = 0
    for c in range(m):
        j = buf_ids[c]
        if stamp[j] == visit:
            continue  # listed twice (merged chains)
        stamp[j] = visit
        cx = ox + min_image(xyzr[j, 0] - ox, period_x)
        cy = oy + min_image(xyzr[j, 1] - oy, period_y)
        cz = xyzr[j, 2]
        # the spheres within reach: in the cells that meet the cube of that
        # half side (the contacts are sorted at the end: the order of the
        # tests does not show)
        reach = (radius + xyzr[j, 3]) * scale
        ix_lo, ix_hi = cell_range(cx - reach, cx + reach, x0, side, nx)
        iy_lo, iy_hi = cell_range(cy - reach, cy + reach, y0, side, ny)
        iz_lo, iz_hi = cell_range(cz - reach, cz + reach, z0, side, nz)
        if iz_lo > iz_hi:
            continue
        for ix in range(ix_lo, ix_hi + 1):
            for iy in range(iy_lo, iy_hi + 1):
                column = (ix * ny + iy) * nz
                for a in range(cell_start[column + iz_lo], cell_start[column + iz_hi + 1]):
                    k = binned_rows[a]
                    s = brad[k] + xyzr[j, 3]
                    if _sphere_touches(bpos[k, 0], bpos[k, 1], bpos[k, 2], cx, cy, cz, s,
                                       gap_tol):
                        if nct == ct_k.shape[0]:
                            return -2
                        record_contact(ct_k, ct_obj, ct_row, ct_c, nct, k, j, -1, cx, cy, cz)
                        nct += 1
    for row in range(table.shape[0]):
        if table[row, TYPE] != PLANE:
            continue
        axis = int(table[row, AXIS])
        side = table[row, SIDE]
        for a in range(n_acc):
            k = acc_rows[a]
            if _plane_touches(bpos[k, axis], brad[k], table[row, OFFSET], side, gap_tol):
                if nct == ct_k.shape[0]:
                    return -2
                record_contact(ct_k, ct_obj, ct_row, ct_c, nct, k, int(table[row, MARKER]),
                               row, 0.0, 0.0, 0.0)
                nct += 1
    _sort_contacts(ct_k, ct_obj, ct_row, ct_c, nct)
    return nct


@jit
def first_pair_root(bpos, brad, acc_rows, n_acc, arc_frame, arc_lo, arc_hi, trial, ax, ay, az,
                    wx, wy, wz, ox, oy, oz, keep_a, keep_b, radius, rmax_fixed, xyzr, head,
                    links, top, cell, ncx, ncy, period_x, period_y, buf_ids, sorted_xyzr,
                    kept):
    """The first contact of a rotation with a fixed sphere, among the pairs
    that can meet it before the angle ``trial``.

    The body turns about the axis through ``(ax, ay, az)`` along the unit
    vector ``(wx, wy, wz)``; ``arc_frame[a]`` is accessible sphere ``a``'s
    arc (see :func:`deposit_clusters`): the centre's distance along the
    axis, its radius vector and that vector turned by a right angle.
    ``arc_lo``, ``arc_hi`` (n_acc, 3): scratch for the arcs' boxes.
    ``(ox, oy, oz)``: the reference point of the minimum images (the
    caller's, so that a candidate's coordinates do not depend on
    ``trial``). ``keep_a``, ``keep_b``: the supports kept (not met).
    ``radius``: the largest radius of the body. The candidates (the fixed
    spheres within reach of the arcs' boxes) are left in ``buf_ids``;
    ``sorted_xyzr`` (C, 4) and ``kept`` (C,) bool are scratch.

    Returns:
        ``(root, m)``: the smallest root of a pair whose candidate lies
        within reach of the sphere's box (``NO_EVENT`` if none), which is
        exact for every root below ``trial``; ``m`` the number of
        candidates, -1 when ``buf_ids`` is too small.
    """
    lo_x = 1e300
    lo_y = 1e300
    lo_z = 1e300
    hi_x = -1e300
    hi_y = -1e300
    hi_z = -1e300
    for a in range(n_acc):
        dot = arc_frame[a, 0]
        low, high = arc_range(ax + dot * wx, arc_frame[a, 1], arc_frame[a, 4], trial)
        arc_lo[a, 0] = low
        arc_hi[a, 0] = high
        lo_x = smaller(lo_x, low)
        hi_x = larger(hi_x, high)
        low, high = arc_range(ay + dot * wy, arc_frame[a, 2], arc_frame[a, 5], trial)
        arc_lo[a, 1] = low
        arc_hi[a, 1] = high
        lo_y = smaller(lo_y, low)
        hi_y = larger(hi_y, high)
        low, high = arc_range(az + dot * wz, arc_frame[a, 3], arc_frame[a, 6], trial)
        arc_lo[a, 2] = low
        arc_hi[a, 2] = high
        lo_z = smaller(lo_z, low)
        hi_z = larger(hi_z, high)
    scale = 1.0 + 4.0 * TOL_CONTACT
    m = box_candidates(head, links, top, xyzr, buf_ids, radius, (radius + rmax_fixed) * scale,
                       scale, lo_x, hi_x, lo_y, hi_y, lo_z, hi_z, ox, oy, oz, cell, ncx, ncy,
                       period_x, period_y)
    if m < 0:
        return NO_EVENT, -1
    # A pair can give a root below ``trial`` only if the candidate lies within
    # their contact distance of the sphere's arc up to ``trial``, so within it
    # of the arc's box: the others are skipped by six comparisons (the minimum
    # does not depend on the order of the pairs, so the event is the same to
    # the bit). A large fragment has thousands of accessible spheres and of
    # candidates: the candidates are binned into a grid over the arcs' box
    # (counting sort, z fastest, so that a column of cells is one run), and
    # each sphere reads the columns within reach of its own box only.
    reach_max = (radius + rmax_fixed) * scale
    x0 = lo_x - reach_max
    y0 = lo_y - reach_max
    z0 = lo_z - reach_max
    side = reach_max
    while True:
        nx = int((hi_x + reach_max - x0) / side) + 1
        ny = int((hi_y + reach_max - y0) / side) + 1
        nz = int((hi_z + reach_max - z0) / side) + 1
        if nx * ny * nz <= 4 * m + 4096:
            break
        side *= 1.5  # a wide swing with few candidates: coarser cells
    cand_cell = np.empty(m, dtype=np.int64)
    for c in range(m):
        j = buf_ids[c]
        jx = ox + min_image(xyzr[j, 0] - ox, period_x)
        jy = oy + min_image(xyzr[j, 1] - oy, period_y)
        ix = min(max(int((jx - x0) / side), 0), nx - 1)
        iy = min(max(int((jy - y0) / side), 0), ny - 1)
        iz = min(max(int((xyzr[j, 2] - z0) / side), 0), nz - 1)
        cand_cell[c] = (ix * ny + iy) * nz + iz
    order = np.empty(m, dtype=np.int64)
    cell_start = counting_sort(cand_cell, m, nx * ny * nz, order)
    for slot in range(m):
        j = buf_ids[order[slot]]
        sorted_xyzr[slot, 0] = ox + min_image(xyzr[j, 0] - ox, period_x)
        sorted_xyzr[slot, 1] = oy + min_image(xyzr[j, 1] - oy, period_y)
        sorted_xyzr[slot, 2] = xyzr[j, 2]
        sorted_xyzr[slot, 3] = xyzr[j, 3]
        kept[slot] = j == keep_a or j == keep_b  # the supports kept: never met
    best = NO_EVENT
    for a in range(n_acc):
        k = acc_rows[a]
        dot = arc_frame[a, 0]
        perp_x = arc_frame[a, 1]
        perp_y = arc_frame[a, 2]
        perp_z = arc_frame[a, 3]
        tx = arc_frame[a, 4]
        ty = arc_frame[a, 5]
        tz = arc_frame[a, 6]
        box_lo_x = arc_lo[a, 0]
        box_lo_y = arc_lo[a, 1]
        box_lo_z = arc_lo[a, 2]
        box_hi_x = arc_hi[a, 0]
        box_hi_y = arc_hi[a, 1]
        box_hi_z = arc_hi[a, 2]
        reach = (brad[k] + rmax_fixed) * scale
        ix_lo = max(int((box_lo_x - reach - x0) / side), 0)
        ix_hi = min(int((box_hi_x + reach - x0) / side), nx - 1)
        iy_lo = max(int((box_lo_y - reach - y0) / side), 0)
        iy_hi = min(int((box_hi_y + reach - y0) / side), ny - 1)
        iz_lo = max(int((box_lo_z - reach - z0) / side), 0)
        iz_hi = min(int((box_hi_z + reach - z0) / side), nz - 1)
        for ix in range(ix_lo, ix_hi + 1):
            for iy in range(iy_lo, iy_hi + 1):
                column = (ix * ny + iy) * nz
                for c in range(cell_start[column + iz_lo], cell_start[column + iz_hi + 1]):
                    if kept[c]:
                        continue
                    jx = sorted_xyzr[c, 0]
                    jy = sorted_xyzr[c, 1]
                    jz = sorted_xyzr[c, 2]
                    s = brad[k] + sorted_xyzr[c, 3]
                    margin = s * scale
                    if jx > box_hi_x + margin or jx < box_lo_x - margin \
                            or jy > box_hi_y + margin or jy < box_lo_y - margin \
                            or jz > box_hi_z + margin or jz < box_lo_z - margin:
                        continue
                    # e = circle centre - obstacle
                    e_x = ax + dot * wx - jx
                    e_y = ay + dot * wy - jy
                    e_z = az + dot * wz - jz
                    rho2 = perp_x * perp_x + perp_y * perp_y + perp_z * perp_z
                    big_a = 2.0 * (e_x * perp_x + e_y * perp_y + e_z * perp_z)
                    big_b = 2.0 * (e_x * tx + e_y * ty + e_z * tz)
                    big_c = s * s - (e_x * e_x + e_y * e_y + e_z * e_z) - rho2
                    # quick reject: the circle never comes within s
                    if -big_c > math.fabs(big_a) + math.fabs(big_b):
                        continue
                    qx = bpos[k, 0] - jx
                    qy = bpos[k, 1] - jy
                    qz = bpos[k, 2] - jz
                    in_contact = math.sqrt(qx * qx + qy * qy + qz * qz) - s \
                        <= TOL_CONTACT * s
                    t = entering_root(big_a, big_b, big_c)
                    if in_contact and t < TOL_START:
                        continue
                    best = smaller(best, t)
    return best, m


@jit
def deposit_clusters(positions, radii, offsets, access, body_start, insert, first_body,
                     xyzr, head, links, top, cell, ncx, ncy, period_x, period_y, table,
                     seed, max_events, buf_ids, body_supports, supports, counters, stamp,
                     last_body):
    """Deposit the bodies ``first_body ..`` in order (see
    :func:`btr.engine.clusters3d.run_clusters3d` for the arrays).

    Args:
        positions: (N, 3) centres; the rows of each body are written when it
            is fixed (x and y folded into the periods).
        radii: (N,) radii.
        offsets: (N, 3) each new row's offset from its body's centre of mass.
        access: (N,) bool, the rows a probe can touch.
        body_start: (B + 1,) first row of each body; insert: (B, 2).
        xyzr, head, links, top, cell, ncx, ncy: the grid of fixed spheres
            (:mod:`btr.backend.spatial3d`; only accessible rows are in it).
        period_x, period_y: periods (0: not periodic); table: the boundaries.
        seed: uint64; max_events: per body.
        buf_ids: (C,) int32 candidate buffer.
        body_supports: (B, 3, 2) int64 output; supports: (N - n_fixed, 3).
        counters: (3,) int64: events so far, highest occupied cell level,
            the last stamp of ``stamp``.
        stamp: (N,) int64 scratch of the contact search (kept between
            calls, with ``counters[2]``: no array of N per call).
        last_body: deposit the bodies ``first_body .. last_body - 1``.

    Returns:
        ``(status, body, extra)``: OK with ``last_body``, or a failure
        status of :mod:`btr.backend.codes` (``BUFFER_FULL``: enlarge
        ``buf_ids`` and call again from ``body``).
    """
    n_fixed = body_start[0]
    largest = 1
    for b in range(first_body, last_body):
        largest = max(largest, body_start[b + 1] - body_start[b])
    bpos = np.empty((largest, 3))
    brad = np.empty(largest)
    boff = np.empty((largest, 3))
    acc_rows = np.empty(largest, dtype=np.int64)
    # the accessible spheres binned into cells (the contact and fall searches)
    binned_rows = np.empty(largest, dtype=np.int64)
    # each accessible sphere's arc of a rotation: its bounding box, and its
    # frame (dot: the centre's distance along the axis; perp, t: the arc's
    # two radius vectors), computed once for the box and the pair tests
    arc_lo = np.empty((largest, 3))
    arc_hi = np.empty((largest, 3))
    arc_frame = np.empty((largest, 7))
    # the candidates of a rotation binned by cell (first_pair_root): their
    # (minimum-image) centres and radii, and which are supports kept
    sorted_xyzr = np.empty((buf_ids.shape[0], 4))
    kept = np.empty(buf_ids.shape[0], dtype=np.bool_)
    ct_k = np.empty(CONTACT_CAPACITY, dtype=np.int64)
    ct_obj = np.empty(CONTACT_CAPACITY, dtype=np.int64)
    ct_row = np.empty(CONTACT_CAPACITY, dtype=np.int64)
    ct_c = np.empty((CONTACT_CAPACITY, 3))
    motion = np.empty(9)
    one_ids = np.empty(CONTACT_CAPACITY, dtype=np.int64)
    one_n = np.empty((CONTACT_CAPACITY, 3))
    chosen = np.empty(3, dtype=np.int64)
    rot = np.empty((3, 3))
    q = np.empty((3, 3))
    qn = np.empty((3, 3))
    visit = counters[2]  # the stamps of earlier calls are all below it
    mask = head.shape[0] - 1
    top_mask = top.shape[0] - 1
    cx_side = cell[0]
    cy_side = cell[1]
    cz_side = cell[2]
    rmax_fixed = 0.5 * cz_side  # cells are 2 Rmax high
    for b in range(first_body, last_body):
        lo = body_start[b]
        hi = body_start[b + 1]
        size = hi - lo
        n_acc = 0
        below = 0.0  # largest extent of the body below g (with radii)
        for k in range(size):
            row = lo + k
            brad[k] = radii[row]
            for axis in range(3):
                boff[k, axis] = offsets[row, axis]
            if access[row]:
                acc_rows[n_acc] = k
                n_acc += 1
            below = larger(below, radii[row] - offsets[row, 2])
        for r in range(3):
            for c in range(3):
                q[r, c] = 1.0 if r == c else 0.0
        gx = insert[b, 0]
        gy = insert[b, 1]
        gz = (counters[1] + 2) * cz_side + below + 2.0 * rmax_fixed
        draws = 0
        events = 0
        known = 0  # it enters above every fixed sphere: no contact yet
        still = 0
        creep = 0  # creep steps in a row (see CREEP_DROP)
        rmin_body = brad[0]
        for k in range(size):
            rmin_body = smaller(rmin_body, brad[k])
        while True:
            for k in range(size):
                for axis in range(3):
                    bpos[k, axis] = (q[axis, 0] * boff[k, 0] + q[axis, 1] * boff[k, 1]
                                     + q[axis, 2] * boff[k, 2])
                bpos[k, 0] += gx
                bpos[k, 1] += gy
                bpos[k, 2] += gz
            visit += 1
            counters[2] = visit
            wedged = creep >= CREEP_EVENTS
            nct = gather_contacts(bpos, brad, acc_rows, n_acc, xyzr, head, links, top, cell,
                                  ncx, ncy, period_x, period_y, table, buf_ids,
                                  -1 if wedged else known, stamp, visit, ct_k, ct_obj, ct_row,
                                  ct_c, JAM_GAP if wedged else TOL_CONTACT, binned_rows)
            if nct == -1:
                return codes.BUFFER_FULL, b, 0
            if nct == -2:
                return codes.TOO_MANY_CONTACTS, b, CONTACT_CAPACITY
            kind, draws = decide(bpos, ct_k, ct_obj, ct_row, ct_c, nct, table, gx, gy, gz,
                                 seed, lo, draws, motion)
            if kind == STABLE:
                break
            events += 1
            if events > max_events:
                return codes.MAX_EVENTS, b, 0
            gz_before = gz
            if kind == FALL:
                # drop to the floor, then to the first sphere met below
                drop = 1e300
                lo_x = 1e300
                lo_y = 1e300
                hi_x = -1e300
                hi_y = -1e300
                z_low = 1e300
                radius = 0.0
                for a in range(n_acc):
                    k = acc_rows[a]
                    drop = smaller(drop, bpos[k, 2] - brad[k])
                    lo_x = smaller(lo_x, bpos[k, 0])
                    hi_x = larger(hi_x, bpos[k, 0])
                    lo_y = smaller(lo_y, bpos[k, 1])
                    hi_y = larger(hi_y, bpos[k, 1])
                    z_low = smaller(z_low, bpos[k, 2])
                    radius = larger(radius, brad[k])
                reach = radius + rmax_fixed
                ox = 0.5 * (lo_x + hi_x)
                oy = 0.5 * (lo_y + hi_y)
                fall_scale = 1.0 + 4.0 * TOL_CONTACT
                # the accessible spheres in columns of cells, so that each fixed
                # sphere reads only those within reach in x and y
                cell_start, x0, y0, _, side, nx, ny, _ = bin_spheres(
                    bpos, acc_rows, n_acc, lo_x, hi_x, lo_y, hi_y, 0.0, 0.0,
                    (radius + rmax_fixed) * fall_scale, True, binned_rows)
                ix_lo, ix_hi = cell_span(lo_x, hi_x, reach, cx_side, ncx)
                iy_lo, iy_hi = cell_span(lo_y, hi_y, reach, cy_side, ncy)
                level = -1
                found = 0
                for ix in range(ix_lo, ix_hi + 1):
                    for iy in range(iy_lo, iy_hi + 1):
                        base = column_key(fold(ix, ncx), fold(iy, ncy))
                        level = larger(level, int(top[base & top_mask]))
                while level >= 0:
                    # spheres of this level lie below (level + 1) cz: none can
                    # be met before the best drop so far
                    if z_low - (level + 1) * cz_side - reach >= drop:
                        break
                    for ix in range(ix_lo, ix_hi + 1):
                        for iy in range(iy_lo, iy_hi + 1):
                            base = column_key(fold(ix, ncx), fold(iy, ncy))
                            j = head[(base + level) & mask]
                            while j >= 0:
                                jx = ox + min_image(xyzr[j, 0] - ox, period_x)
                                jy = oy + min_image(xyzr[j, 1] - oy, period_y)
                                near = False
                                # only the spheres within reach in x and y can
                                # be near or met (the drop is a minimum and
                                # near an or: their order does not matter)
                                span = (radius + xyzr[j, 3]) * fall_scale
                                jx_lo, jx_hi = cell_range(jx - span, jx + span, x0, side, nx)
                                jy_lo, jy_hi = cell_range(jy - span, jy + span, y0, side, ny)
                                if jy_lo > jy_hi:
                                    jx_hi = jx_lo - 1  # out of reach in y
                                for cx in range(jx_lo, jx_hi + 1):
                                    for a in range(cell_start[cx * ny + jy_lo],
                                                   cell_start[cx * ny + jy_hi + 1]):
                                        k = binned_rows[a]
                                        s = brad[k] + xyzr[j, 3]
                                        hx = bpos[k, 0] - jx
                                        hy = bpos[k, 1] - jy
                                        h2 = hx * hx + hy * hy
                                        if h2 <= s * s * (1.0 + 4.0 * TOL_CONTACT):
                                            near = True
                                        if h2 < s * s:
                                            dz = bpos[k, 2] - xyzr[j, 2]
                                            # a contact at or below the sphere's
                                            # equator: the fall leaves it
                                            if dz > TOL_DIRECTION * s:
                                                step = dz - math.sqrt(s * s - h2)
                                                if step < drop:
                                                    drop = larger(step, 0.0)
                                if near:
                                    # a candidate for the contacts at the end
                                    # (every sphere the fall can end on is
                                    # under the fall: gathered from these)
                                    if found == buf_ids.shape[0]:
                                        return codes.BUFFER_FULL, b, 0
                                    buf_ids[found] = j
                                    found += 1
                                j = links[j, 0]
                    level -= 1
                if drop <= 0.0:
                    still += 1
                else:
                    still = 0
                gz -= drop
                known = found
            else:
                ax = motion[1]
                ay = motion[2]
                az = motion[3]
                wx = motion[4]
                wy = motion[5]
                wz = motion[6]
                keep_a = int(motion[7])
                keep_b = int(motion[8])
                best = NO_EVENT
                # lowest point of g
                dx = gx - ax
                dy = gy - ay
                dz = gz - az
                dot = dx * wx + dy * wy + dz * wz
                px = dx - dot * wx
                py = dy - dot * wy
                pz = dz - dot * wz
                # (w x perp)_z
                turn_z = wx * py - wy * px
                best = smaller(best, lowest_root(pz, turn_z))
                radius = 0.0
                for a in range(n_acc):
                    k = acc_rows[a]
                    mx = bpos[k, 0] - ax
                    my = bpos[k, 1] - ay
                    mz = bpos[k, 2] - az
                    dot = mx * wx + my * wy + mz * wz
                    perp_x = mx - dot * wx
                    perp_y = my - dot * wy
                    perp_z = mz - dot * wz
                    centre_x = ax + dot * wx
                    centre_y = ay + dot * wy
                    centre_z = az + dot * wz
                    radius = larger(radius, brad[k])
                    # (w x perp)
                    tx = wy * perp_z - wz * perp_y
                    ty = wz * perp_x - wx * perp_z
                    tz = wx * perp_y - wy * perp_x
                    # the floor and the walls
                    for row in range(table.shape[0]):
                        if table[row, TYPE] != PLANE:
                            continue
                        axis = int(table[row, AXIS])
                        side = table[row, SIDE]
                        if axis == 0:
                            cc = centre_x
                            pc = perp_x
                            tc = tx
                        elif axis == 1:
                            cc = centre_y
                            pc = perp_y
                            tc = ty
                        else:
                            cc = centre_z
                            pc = perp_z
                            tc = tz
                        marker = int(table[row, MARKER])
                        in_contact = side * (bpos[k, axis] - table[row, OFFSET]) - brad[k] \
                            <= TOL_CONTACT * brad[k]
                        if marker == keep_b and in_contact:
                            continue  # the wall of a wall hinge stays in contact
                        t = entering_root(side * pc, side * tc,
                                          brad[k] - side * (cc - table[row, OFFSET]))
                        if in_contact and t < TOL_START:
                            continue
                        best = smaller(best, t)
                # kept sphere contacts: release (down to the obstacle's centre)
                # and, in a hinge, the disconnect of each support
                for i in range(nct):
                    obj = ct_obj[i]
                    if obj != keep_a and obj != keep_b:
                        continue
                    k = ct_k[i]
                    mx = bpos[k, 0] - ax
                    my = bpos[k, 1] - ay
                    mz = bpos[k, 2] - az
                    dot = mx * wx + my * wy + mz * wz
                    perp_x = mx - dot * wx
                    perp_y = my - dot * wy
                    perp_z = mz - dot * wz
                    tz = wx * perp_y - wy * perp_x
                    if obj >= 0:
                        rel = bpos[k, 2] - ct_c[i, 2]
                        # above the obstacle's equator (at it, a fall leaves it)
                        if rel > TOL_DIRECTION * (brad[k] + xyzr[obj, 3]):
                            t = entering_root(perp_z, tz, -(az + dot * wz - ct_c[i, 2]))
                            best = smaller(best, larger(t, 0.0))
                    if keep_a == keep_b:
                        continue
                    # the pivot on the other support: opening this contact when
                    # e_z . (n (n.d) ... ) rises through zero (see module doc)
                    other = keep_b if obj == keep_a else keep_a
                    if other < 0:
                        continue  # the wall alone is a fall: its release above
                    # pivot centre o = the other support's centre
                    ocx = ax
                    ocy = ay
                    ocz = az
                    for e in range(nct):
                        if ct_obj[e] == other:
                            ocx = ct_c[e, 0]
                            ocy = ct_c[e, 1]
                            ocz = ct_c[e, 2]
                            break
                    # n: the contact normal of this contact (sphere or wall)
                    if obj >= 0:
                        nx = bpos[k, 0] - ct_c[i, 0]
                        ny = bpos[k, 1] - ct_c[i, 1]
                        nz = bpos[k, 2] - ct_c[i, 2]
                    else:
                        row = ct_row[i]
                        axis = int(table[row, AXIS])
                        nx = table[row, SIDE] if axis == 0 else 0.0
                        ny = table[row, SIDE] if axis == 1 else 0.0
                        nz = 0.0
                    mx = bpos[k, 0] - ocx
                    my = bpos[k, 1] - ocy
                    mz = bpos[k, 2] - ocz
                    ddx = gx - ocx
                    ddy = gy - ocy
                    ddz = gz - ocz
                    nd = nx * ddx + ny * ddy + nz * ddz
                    dm = ddx * mx + ddy * my + ddz * mz
                    vx = nd * mx - dm * nx
                    vy = nd * my - dm * ny
                    vz = nd * mz - dm * nz
                    # F(t) = e_z . R(t) v: the pivot opens this contact when F >= 0
                    dot = vx * wx + vy * wy + vz * wz
                    perp_x = vx - dot * wx
                    perp_y = vy - dot * wy
                    perp_z = vz - dot * wz
                    tz = wx * perp_y - wy * perp_x
                    if perp_z + dot * wz < -TOL_DIRECTION * math.sqrt(vx * vx + vy * vy + vz * vz):
                        t = entering_root(-perp_z, -tz, dot * wz)
                        best = smaller(best, larger(t, 0.0))
                # the arcs' frames (they do not depend on the angle), the
                # reference point of the minimum images (the centre of the
                # arcs' box up to ``best``) and the largest arc radius
                lo_x = 1e300
                lo_y = 1e300
                lo_z = 1e300
                hi_x = -1e300
                hi_y = -1e300
                hi_z = -1e300
                rho_max = 0.0
                for a in range(n_acc):
                    k = acc_rows[a]
                    mx = bpos[k, 0] - ax
                    my = bpos[k, 1] - ay
                    mz = bpos[k, 2] - az
                    dot = mx * wx + my * wy + mz * wz
                    perp_x = mx - dot * wx
                    perp_y = my - dot * wy
                    perp_z = mz - dot * wz
                    arc_frame[a, 0] = dot
                    arc_frame[a, 1] = perp_x
                    arc_frame[a, 2] = perp_y
                    arc_frame[a, 3] = perp_z
                    arc_frame[a, 4] = wy * perp_z - wz * perp_y  # (w x perp)
                    arc_frame[a, 5] = wz * perp_x - wx * perp_z
                    arc_frame[a, 6] = wx * perp_y - wy * perp_x
                    rho_max = larger(rho_max, perp_x * perp_x + perp_y * perp_y
                                     + perp_z * perp_z)
                    low, high = arc_range(ax + dot * wx, perp_x, arc_frame[a, 4], best)
                    lo_x = smaller(lo_x, low)
                    hi_x = larger(hi_x, high)
                    low, high = arc_range(ay + dot * wy, perp_y, arc_frame[a, 5], best)
                    lo_y = smaller(lo_y, low)
                    hi_y = larger(hi_y, high)
                    low, high = arc_range(az + dot * wz, perp_z, arc_frame[a, 6], best)
                    lo_z = smaller(lo_z, low)
                    hi_z = larger(hi_z, high)
                ox = 0.5 * (lo_x + hi_x)
                oy = 0.5 * (lo_y + hi_y)
                oz = 0.5 * (lo_z + hi_z)
                rho_max = math.sqrt(rho_max)
                # the first contact with a fixed sphere, searched up to a trial
                # angle that doubles until a contact comes before it: the
                # pairs that can meet before ``trial`` are all found within
                # the arcs' boxes up to ``trial``, so the first of them is the
                # first of all (the same root, to the bit, as one search up
                # to ``best``), and a large body turning by a small angle
                # reads the cells along its arcs, not around its whole swing
                bound = best
                trial = bound
                if n_acc >= TRIAL_MIN_SPHERES and rho_max > 0.0:
                    trial = smaller(bound, TRIAL_ARC * rmin_body / rho_max)
                while True:
                    pair_min, m = first_pair_root(
                        bpos, brad, acc_rows, n_acc, arc_frame, arc_lo, arc_hi, trial, ax,
                        ay, az, wx, wy, wz, ox, oy, oz, keep_a, keep_b, radius, rmax_fixed,
                        xyzr, head, links, top, cell, ncx, ncy, period_x,
                        period_y, buf_ids, sorted_xyzr, kept)
                    if m < 0:
                        return codes.BUFFER_FULL, b, 0
                    if pair_min < trial:
                        best = pair_min
                        break
                    if trial >= bound:
                        best = smaller(bound, pair_min)
                        break
                    trial = smaller(bound, 2.0 * trial)
                known = m
                if best >= NO_EVENT:
                    best = TWO_PI  # cannot happen (the lowest point of g exists)
                if best <= 0.0:
                    still += 1
                else:
                    still = 0
                # rotate: g about the axis, q <- R q
                cs = math.cos(best)
                sn = math.sin(best)
                one = 1.0 - cs
                rot[0, 0] = cs + wx * wx * one
                rot[0, 1] = wx * wy * one - wz * sn
                rot[0, 2] = wx * wz * one + wy * sn
                rot[1, 0] = wy * wx * one + wz * sn
                rot[1, 1] = cs + wy * wy * one
                rot[1, 2] = wy * wz * one - wx * sn
                rot[2, 0] = wz * wx * one - wy * sn
                rot[2, 1] = wz * wy * one + wx * sn
                rot[2, 2] = cs + wz * wz * one
                dx = gx - ax
                dy = gy - ay
                dz = gz - az
                gx = ax + rot[0, 0] * dx + rot[0, 1] * dy + rot[0, 2] * dz
                gy = ay + rot[1, 0] * dx + rot[1, 1] * dy + rot[1, 2] * dz
                gz = az + rot[2, 0] * dx + rot[2, 1] * dy + rot[2, 2] * dz
                for r in range(3):
                    for c in range(3):
                        qn[r, c] = rot[r, 0] * q[0, c] + rot[r, 1] * q[1, c] + rot[r, 2] * q[2, c]
                for r in range(3):
                    for c in range(3):
                        q[r, c] = qn[r, c]
            if gz_before - gz < CREEP_DROP * rmin_body:
                creep += 1
            else:
                creep = 0
            if still > MAX_STILL_EVENTS:
                return codes.STUCK, b, events
        counters[0] += events
        # fix the body: positions (folded), supports, grid
        for k in range(size):
            row = lo + k
            x = bpos[k, 0]
            y = bpos[k, 1]
            if period_x > 0.0:
                x -= period_x * math.floor(x / period_x)
                if x >= period_x:
                    x = 0.0
            if period_y > 0.0:
                y -= period_y * math.floor(y / period_y)
                if y >= period_y:
                    y = 0.0
            positions[row, 0] = x
            positions[row, 1] = y
            positions[row, 2] = bpos[k, 2]
            for slot in range(3):
                supports[row - n_fixed, slot] = codes.NONE
        for slot in range(3):
            body_supports[b, slot, 0] = codes.NONE
            body_supports[b, slot, 1] = codes.NONE
        if size == 1:
            # a body of one sphere records what the 3D engine records: the
            # three contacts that hold it with the largest margin, or the floor
            for i in range(nct):
                k = ct_k[i]
                one_ids[i] = ct_obj[i]
                if ct_obj[i] >= 0:
                    nx = bpos[k, 0] - ct_c[i, 0]
                    ny = bpos[k, 1] - ct_c[i, 1]
                    nz = bpos[k, 2] - ct_c[i, 2]
                    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
                    one_n[i, 0] = nx / norm
                    one_n[i, 1] = ny / norm
                    one_n[i, 2] = nz / norm
                else:
                    axis = int(table[ct_row[i], AXIS])
                    for e in range(3):
                        one_n[i, e] = table[ct_row[i], SIDE] if e == axis else 0.0
            choose_supports(one_ids, one_n, nct, chosen)
            for slot in range(3):
                supports[lo - n_fixed, slot] = chosen[slot]
                if chosen[slot] != codes.NONE:
                    body_supports[b, slot, 0] = lo
                    body_supports[b, slot, 1] = chosen[slot]
        used = 0
        for i in range(nct):
            if size == 1:
                continue
            k = ct_k[i]
            if used < 3:
                body_supports[b, used, 0] = lo + k
                body_supports[b, used, 1] = ct_obj[i]
                used += 1
            for slot in range(3):
                if supports[lo + k - n_fixed, slot] == codes.NONE:
                    supports[lo + k - n_fixed, slot] = ct_obj[i]
                    break
        for k in range(size):
            row = lo + k
            if access[row]:
                for axis in range(3):
                    xyzr[row, axis] = positions[row, axis]
                xyzr[row, 3] = radii[row]
                grid_insert(row, positions, head, links, top, cell, ncx, ncy)
                level = larger(int(math.floor(positions[row, 2] / cz_side)), 0)
                if level > counters[1]:
                    counters[1] = level
    return codes.OK, last_body, 0


@jit
def insert_rows(start, stop, positions, radii, xyzr, head, links, top, cell, ncx, ncy,
                counters):
    """Insert the fixed spheres ``start .. stop - 1`` into a grid of
    :mod:`btr.backend.spatial3d` (``xyzr`` rows, then
    :func:`~btr.backend.spatial3d.grid_insert`, in order) and raise the
    highest occupied level ``counters[1]``: the spheres that the
    single-sphere engine fixed between two calls of
    :func:`deposit_clusters` into its grid, or those that this kernel
    fixed into the engine's grid (the state :class:`btr.engine.engine3d.Engine3D`
    builds from fixed spheres)."""
    for row in range(start, stop):
        for axis in range(3):
            xyzr[row, axis] = positions[row, axis]
        xyzr[row, 3] = radii[row]
        grid_insert(row, positions, head, links, top, cell, ncx, ncy)
        level = larger(int(math.floor(positions[row, 2] / cell[2])), 0)
        if level > counters[1]:
            counters[1] = level


@jit
def stable_check(positions, radii, rows, candidates, table, period_x, period_y, seed,
                 motion):
    """The motion :func:`decide` chooses for the body made of ``rows`` (all of
    its spheres are tested) against the fixed spheres ``candidates`` (int64,
    ascending: ``0 .. n_before - 1`` for brute force, or any ascending subset
    that holds every sphere within ``JAM_GAP`` of the body, which gives the
    same contacts in the same order) and the boundaries; returns its kind
    (``STABLE`` when none). As
    the kernel fixes a body held by its contacts within ``TOL_CONTACT`` or,
    wedged in a creep, by those within ``JAM_GAP`` (:data:`CREEP_DROP`), the
    body is held when either set holds it (more contacts are not only more
    constraints but also more pivots: the two are tested one after the
    other); otherwise the kind is the motion of the first set."""
    size = rows.shape[0]
    bpos = np.empty((size, 3))
    brad = np.empty(size)
    volume = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    for k in range(size):
        row = rows[k]
        for axis in range(3):
            bpos[k, axis] = positions[row, axis]
        # the body's spheres as one piece: unfold them around the first one
        if k > 0:
            bpos[k, 0] = bpos[0, 0] + min_image(bpos[k, 0] - bpos[0, 0], period_x)
            bpos[k, 1] = bpos[0, 1] + min_image(bpos[k, 1] - bpos[0, 1], period_y)
        brad[k] = radii[row]
        w = radii[row] ** 3
        volume += w
        gx += w * bpos[k, 0]
        gy += w * bpos[k, 1]
        gz += w * bpos[k, 2]
    gx /= volume
    gy /= volume
    gz /= volume
    cap = CONTACT_CAPACITY
    ct_k = np.empty(cap, dtype=np.int64)
    ct_obj = np.empty(cap, dtype=np.int64)
    ct_row = np.empty(cap, dtype=np.int64)
    ct_c = np.empty((cap, 3))
    first_kind = STABLE
    for attempt in range(2):
        gap_tol = TOL_CONTACT if attempt == 0 else JAM_GAP
        nct = 0
        for c in range(candidates.shape[0]):
            j = candidates[c]
            for k in range(size):
                s = brad[k] + radii[j]
                cx = bpos[k, 0] + min_image(positions[j, 0] - bpos[k, 0], period_x)
                cy = bpos[k, 1] + min_image(positions[j, 1] - bpos[k, 1], period_y)
                cz = positions[j, 2]
                if _sphere_touches(bpos[k, 0], bpos[k, 1], bpos[k, 2], cx, cy, cz, s,
                                   gap_tol) and nct < cap:
                    record_contact(ct_k, ct_obj, ct_row, ct_c, nct, k, j, -1, cx, cy, cz)
                    nct += 1
        for row in range(table.shape[0]):
            if table[row, TYPE] != PLANE:
                continue
            axis = int(table[row, AXIS])
            side = table[row, SIDE]
            for k in range(size):
                if _plane_touches(bpos[k, axis], brad[k], table[row, OFFSET], side,
                                  gap_tol) and nct < cap:
                    record_contact(ct_k, ct_obj, ct_row, ct_c, nct, k,
                                   int(table[row, MARKER]), row, 0.0, 0.0, 0.0)
                    nct += 1
        _sort_contacts(ct_k, ct_obj, ct_row, ct_c, nct)
        kind, _ = decide(bpos, ct_k, ct_obj, ct_row, ct_c, nct, table, gx, gy, gz, seed, 0, 0,
                         motion)
        if kind == STABLE:
            return STABLE
        if attempt == 0:
            first_kind = kind
    return first_kind


@jit
def run_mixed(runs, first_run, resume_body, positions, radii, offsets, access, body_start,
              insert, single_xy, xyzr, head, links, top, cell, ncx, ncy, period_x, period_y,
              table, seed, max_events, buf_ids, body_supports, supports, counters, stamp,
              engine_fixed, rmax, supports_all, engine_xyzr, engine_head, engine_links,
              engine_top, engine_cell, engine_ncx, engine_ncy, buf, engine_buf_ids, c_ids, c_n,
              c_s, c_slot, chosen, path_xyz, path_info, path_count, engine_counters, level):
    """Deposit the runs of bodies ``runs[first_run:]`` (rows ``(first body,
    last body + 1, single)``, :func:`btr.engine.clusters.body_runs`) in one
    compiled loop: a run of clusters with :func:`deposit_clusters` (the
    first run from ``resume_body`` if it is inside it), a run of single
    spheres with the single-sphere engine (:func:`btr.backend.deposit3d.trace`,
    after :func:`insert_rows` of what this kernel fixed since into the
    engine's grid), whose spheres then go into this kernel's grid. One call
    instead of a few compiled calls per run from Python, whose dispatch
    cost more than the runs of a powder.

    The arguments are those of :func:`deposit_clusters`, ``single_xy`` (B,
    2) where each body's first sphere enters (used for single spheres), and
    the arrays of :class:`btr.engine.engine3d.Engine3D`: its fixed count
    ``engine_fixed`` (1,) int64 (updated), ``rmax``, ``supports_all`` (N,
    3) (``supports`` is its view of rows ``n_fixed ..``), its xyzr and grid,
    the scratch of :func:`btr.backend.deposit3d.scratch_arrays`, the (empty)
    path buffer, its counters and ``level`` (2,) int64 scratch.

    Returns:
        ``(status, run, who, extra)``: :data:`codes.OK`, or the status of
        run ``run``: for clusters as :func:`deposit_clusters` (``who`` the
        body: ``BUFFER_FULL`` to resume from it with a larger buffer); for
        single spheres, ``who`` the sphere at which the engine stopped (the
        caller's engine finishes the run, and calls again from the next).
    """
    status = codes.OK
    who = -1
    extra = 0
    r = first_run
    no_heights = np.empty(0)
    no_rests = np.empty((0, 6))
    while r < runs.shape[0] and status == codes.OK:
        b0 = runs[r, 0]
        b1 = runs[r, 1]
        row0 = body_start[b0]
        row1 = body_start[b1]
        if runs[r, 2] == 0:
            begin = b0
            if r == first_run and resume_body > b0:
                begin = resume_body
            status, who, extra = deposit_clusters(
                positions, radii, offsets, access, body_start, insert, begin, xyzr, head, links,
                top, cell, ncx, ncy, period_x, period_y, table, seed, max_events, buf_ids,
                body_supports, supports, counters, stamp, b1)
        else:
            start = row0
            if engine_fixed[0] < row0:
                insert_rows(engine_fixed[0], row0, positions, radii, engine_xyzr, engine_head,
                            engine_links, engine_top, engine_cell, engine_ncx, engine_ncy, level)
                engine_fixed[0] = row0
            else:
                start = engine_fixed[0]  # resumed inside the run
            status, particle, extra = trace(
                start, row1, True, single_xy[b0:b1], no_heights, row0, rmax, positions, radii,
                supports_all, engine_xyzr, engine_head, engine_links, engine_top, engine_cell,
                engine_ncx, engine_ncy, table, period_x, period_y, seed, max_events, buf,
                engine_buf_ids, c_ids, c_n, c_s, c_slot, chosen, path_xyz, path_info,
                path_count, engine_counters, no_rests)
            engine_fixed[0] = particle
            who = particle
            if status == codes.OK:
                finish_singles(b0, b1, body_start, positions, radii, supports_all,
                               body_supports, xyzr, head, links, top, cell, ncx, ncy, counters)
        if status == codes.OK:
            r += 1
    return status, r, who, extra


@jit
def finish_singles(b0, b1, body_start, positions, radii, supports_all, body_supports, xyzr, head,
                   links, top, cell, ncx, ncy, counters):
    """After the single-sphere engine fixed the one-sphere bodies ``b0 ..
    b1 - 1``: their body supports (``(row, s)`` in each slot whose support
    ``s`` is not NONE, as :func:`deposit_clusters` records a one-sphere
    body) and their place in this kernel's grid (:func:`insert_rows`)."""
    for b in range(b0, b1):
        row = body_start[b]
        for slot in range(3):
            s = supports_all[row, slot]
            body_supports[b, slot, 0] = row if s != codes.NONE else codes.NONE
            body_supports[b, slot, 1] = s
    insert_rows(body_start[b0], body_start[b1], positions, radii, xyzr, head, links, top, cell,
                ncx, ncy, counters)
