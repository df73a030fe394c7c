"""The geometry and the decision of the 3D kernel: circular motions solved in
closed form, and the steepest descent under one-sided contact constraints.

A circular motion is parametrised as ``C + rc (cos t u1 + sin t u2)`` with
``t`` from 0 (the start) to at most pi; each event is the first root of
``A cos t + B sin t = K``, and a candidate's contact sphere cuts the plane of
the circle in a circle, so its hit is a planar circle-circle intersection.
Points are kept as ``(cos t, sin t)`` and ordered by ``tan(t / 2)``
(:func:`progress`): no trigonometric function is evaluated on the per-event
path.

The decision (:func:`decide`) takes the id-sorted contact set of
:mod:`btr.backend.contacts` and chooses, among the active sets of size 0
(fall), 1 (roll on one sphere) and 2 (roll in a groove), the one whose motion
descends fastest while no other contact is pressed and every active contact
pushes. By Farkas' lemma, when none exists the upward vertical lies in the
cone of the contact normals: the sphere is stable. Balanced positions (on
the exact top of a sphere, on the crest of a groove) have no first-order
descent but are unstable: the sphere leaves them in a random feasible
direction, drawn counter-based from (seed, particle, draw number).
"""
import math

import numpy as np

from . import codes
from .circles import circle_intersections
from .codes import FALL, ROLL1, ROLL2, STABLE
from .jit import jit, jit_inline
from .rng import uniform
from .scalar import larger, smaller
from .tolerances import (START_PROGRESS, TOL_CONTACT, TOL_DIRECTION, TOL_LEVEL,
                         TOL_PARALLEL, TOL_PASS, TOL_TANGENT, TOL_TOP)

TWO_PI = 2.0 * math.pi


@jit_inline
def progress(a, b, radius):
    """Progress along a circle of ``radius`` of the point ``(a, b) = radius
    (cos t, sin t)``: ``tan(t / 2)``, increasing on (-pi, pi), +inf at pi.
    Events are ordered by it: no angle (no atan2) is ever computed. Each half
    circle uses the form that is well-conditioned there."""
    if a >= 0.0:
        value = b / (radius + a)
    elif b != 0.0:
        value = (radius - a) / b
    else:
        value = np.inf  # exactly half a turn
    return value


@jit_inline
def first_root(a, b, k, lo, hi):
    """The first point with ``a cos t + b sin t = k`` whose progress lies in
    [lo, hi]: ``(progress, cos t, sin t)``, progress inf if there is none."""
    m2 = a * a + b * b
    best = np.inf
    best_c = 1.0
    best_s = 0.0
    if m2 > 0.0 and k * k <= m2:
        inv = 1.0 / m2
        c0 = k * a * inv
        s0 = k * b * inv
        h = math.sqrt(m2 - k * k) * inv
        for sign in (-1.0, 1.0):
            c = c0 - sign * h * b
            s = s0 + sign * h * a
            root_progress = progress(c, s, 1.0)
            if lo <= root_progress <= hi and root_progress < best:
                best = root_progress
                best_c = c
                best_s = s
    return best, best_c, best_s


@jit_inline
def plane_root(a, b, k, normal, lo, hi):
    """Where a circular motion reaches a plane it may not cross: the first
    root of ``a cos t + b sin t = k`` with progress in [lo, hi] (see
    :func:`first_root`), the allowed side being ``(a cos t + b sin t - k) *
    normal >= 0``.

    A start already on the far side, within rounding (the plane is no
    contact, but the circle through the start, rebuilt from its centre and
    radius, may lie 1e-10 beyond it), moving further in, reaches the plane at
    once: its crossing lies behind the start, and the motion would pass
    through the wall or the floor."""
    if lo <= 0.0 and (a - k) * normal < 0.0 and b * normal < 0.0:
        return 0.0, 1.0, 0.0
    return first_root(a, b, k, lo, hi)


@jit_inline
def arc_range(centre, a1, a2, rc, c_end, s_end):
    """(min, max) of ``centre + rc (a1 cos t + a2 sin t)`` over the arc from
    t = 0 to the end point ``(c_end, s_end)`` (at most a half circle)."""
    v0 = centre + rc * a1
    v1 = centre + rc * (a1 * c_end + a2 * s_end)
    lo = smaller(v0, v1)
    hi = larger(v0, v1)
    # an interior extremum: the derivative changes sign along the arc
    slope_start = a2
    slope_end = a2 * c_end - a1 * s_end
    if slope_start > 0.0 > slope_end:
        hi = centre + rc * math.sqrt(a1 * a1 + a2 * a2)
    elif slope_start < 0.0 < slope_end:
        lo = centre - rc * math.sqrt(a1 * a1 + a2 * a2)
    return lo, hi


@jit_inline
def arc_hit(qa, qb, sp, rc, leaving, best, best_a, best_b):
    """First point, ahead of the start (angle 0) and before progress ``best``,
    where the circle of radius ``rc`` around the origin meets the circle of
    radius ``sp`` around ``(qa, qb)`` (planar coordinates of the motion's
    circle). Returns the updated ``(best, point_a, point_b)``."""
    found, a1, b1, a2, b2 = circle_intersections(qa, qb, qa * qa + qb * qb, sp, rc)
    if found:
        for side in range(2):
            pa = a1 if side == 0 else a2
            pb = b1 if side == 0 else b2
            hit_progress = progress(pa, pb, rc)
            if leaving:
                if hit_progress <= START_PROGRESS:
                    continue
            elif hit_progress < -0.5 * TOL_DIRECTION:
                continue  # behind the start (or past a half circle)
            if hit_progress < best:
                best = hit_progress
                best_a = pa
                best_b = pb
    return best, best_a, best_b


@jit_inline
def feasible(vx, vy, vz, wx, wy, wz, c_n, c_s, nc, skip1, skip2):
    """Whether the motion with start direction ``v`` on a circle of radius
    vector ``w`` (from its centre to the sphere's; 0 for a fall) presses into
    no contact except ``skip1, skip2``.

    A contact tangent to the motion (``v . n`` zero within tolerance) is
    decided at second order: the circle must curve away from its contact
    sphere (radius ``c_s``; 0 for a wall's plane). A sphere contact is
    passed even when it is pressed at first order, down to ``v . n =
    -TOL_PASS``, if the circle curves away from it fast enough that the
    overlap on the way stays below ``TOL_CONTACT``: in crystals of equal
    spheres the normals of contacts that should be exactly tangent carry
    rounding of 1e-7 to 1e-6, and treating them as pressing declared spheres
    stable that were not (a roll along a row of neighbours). Walls and
    falls, which have no curvature to leave by, keep the strict test.

    A contact with ``c_s < 0`` is the drum wall (a cylinder along y whose
    axis is at distance ``-c_s`` from the sphere's centre, the normal
    pointing towards the axis): the constraint of a sphere of negative
    radius, except that the cylinder is straight along y.
    """
    ok = True
    ww = wx * wx + wy * wy + wz * wz
    for j in range(nc):
        if j != skip1 and j != skip2:
            slope = vx * c_n[j, 0] + vy * c_n[j, 1] + vz * c_n[j, 2]
            if slope < -TOL_PASS or (slope < -TOL_DIRECTION
                                     and (ww <= 0.0 or c_s[j] <= 0.0)):
                ok = False
                break
            if slope <= TOL_TANGENT and ww > 0.0:
                bend = wx * c_n[j, 0] + wy * c_n[j, 1] + wz * c_n[j, 2]
                if c_s[j] > 0.0:
                    # ww - s bend is ww times the second derivative of |p - K|^2 / 2
                    # along the path: passing a contact pressed at a slope costs
                    # an overlap of slope^2 / (2 (that - slope^2)) of s, at most
                    # TOL_CONTACT
                    curvature = ww - c_s[j] * bend
                    curving_in = curvature < -TOL_DIRECTION * ww
                    if slope < -TOL_DIRECTION:
                        curving_in = curvature < slope * slope * (1.0 + 0.5 / TOL_CONTACT) * ww
                elif c_s[j] < 0.0:
                    # the drum wall, a cylinder along y of radius -c_s: |P(p - A)|^2 / 2
                    # (P drops y) has the second derivative ww |P v|^2 + rho (n . w)
                    # along the path; positive presses through the wall
                    curving_in = (ww * (vx * vx + vz * vz) - c_s[j] * bend
                                  > TOL_DIRECTION * ww)
                else:
                    curving_in = bend > TOL_DIRECTION * math.sqrt(ww)
                if curving_in:
                    ok = False
                    break
    return ok


@jit_inline
def groove_radius(c_n, c_s, k, j):
    """Radius vector ``w`` (centre of the groove circle of supports k, j to
    the sphere's centre): the part of ``s_k n_k`` across the groove axis.

    The groove of a sphere and the drum wall (``c_s < 0``) is not a circle:
    ``w = -kappa / |kappa|^2`` from the curvature vector ``kappa`` of the
    curve where the contact sphere (normal curvature ``1 / s`` away from
    ``n``) meets the cylinder (normal curvature ``|P T|^2 / rho`` towards
    the axis, ``T`` the tangent, ``P`` dropping y)."""
    if c_s[k] < 0.0 or c_s[j] < 0.0:
        sphere = j if c_s[k] < 0.0 else k
        wall = k if c_s[k] < 0.0 else j
        tx = c_n[sphere, 1] * c_n[wall, 2] - c_n[sphere, 2] * c_n[wall, 1]
        ty = c_n[sphere, 2] * c_n[wall, 0] - c_n[sphere, 0] * c_n[wall, 2]
        tz = c_n[sphere, 0] * c_n[wall, 1] - c_n[sphere, 1] * c_n[wall, 0]
        tt = tx * tx + ty * ty + tz * tz
        k_sphere = -1.0 / c_s[sphere]
        k_wall = (tx * tx + tz * tz) / (tt * -c_s[wall])
        cosine = (c_n[sphere, 0] * c_n[wall, 0] + c_n[sphere, 1] * c_n[wall, 1]
                  + c_n[sphere, 2] * c_n[wall, 2])
        den = 1.0 - cosine * cosine
        a = (k_sphere - cosine * k_wall) / den
        b = (k_wall - cosine * k_sphere) / den
        kk = a * k_sphere + b * k_wall
        wx = -(a * c_n[sphere, 0] + b * c_n[wall, 0]) / kk
        wy = -(a * c_n[sphere, 1] + b * c_n[wall, 1]) / kk
        wz = -(a * c_n[sphere, 2] + b * c_n[wall, 2]) / kk
    else:
        if c_s[j] > 0.0 and c_s[k] > 0.0:
            ex = c_s[k] * c_n[k, 0] - c_s[j] * c_n[j, 0]
            ey = c_s[k] * c_n[k, 1] - c_s[j] * c_n[j, 1]
            ez = c_s[k] * c_n[k, 2] - c_s[j] * c_n[j, 2]
            sphere = k
        elif c_s[k] > 0.0:
            ex = c_n[j, 0]
            ey = c_n[j, 1]
            ez = c_n[j, 2]
            sphere = k
        else:
            ex = c_n[k, 0]
            ey = c_n[k, 1]
            ez = c_n[k, 2]
            sphere = j
        norm = math.sqrt(ex * ex + ey * ey + ez * ez)
        ex /= norm
        ey /= norm
        ez /= norm
        along = c_n[sphere, 0] * ex + c_n[sphere, 1] * ey + c_n[sphere, 2] * ez
        rho = c_s[sphere]
        wx = rho * (c_n[sphere, 0] - along * ex)
        wy = rho * (c_n[sphere, 1] - along * ey)
        wz = rho * (c_n[sphere, 2] - along * ez)
    return wx, wy, wz


@jit_inline
def azimuth_arc(c_n, c_s, nc, skip):
    """The arc ``(start, length)`` of horizontal directions off the top of
    contact ``skip`` that press into no other contact and do not climb back
    over the top (length 0: none; 2 pi: all)."""
    start = 0.0
    length = TWO_PI
    rho = c_s[skip]
    for j in range(nc):
        hj = math.hypot(c_n[j, 0], c_n[j, 1])
        if j == skip:
            if hj <= TOL_LEVEL:
                continue  # on the top within rounding: every way leads down
            # a direction d rises at the rate -(d . n) n_z: the half circle
            # away from the top, within rounding
            half = math.acos(larger(-1.0, -TOL_LEVEL / hj))
        elif hj <= TOL_DIRECTION:
            # tangent to every horizontal move: second order (the roll's
            # radius vector is rho * up)
            if c_s[j] > 0.0 and rho * rho - c_s[j] * rho * c_n[j, 2] < -TOL_DIRECTION * rho * rho:
                length = 0.0
                break
            continue
        else:
            half = math.acos(larger(-1.0, -TOL_DIRECTION / hj))
        new_start = math.atan2(c_n[j, 1], c_n[j, 0]) - half
        new_length = 2.0 * half
        if length >= TWO_PI:
            start = new_start
            length = new_length
            continue
        offset = new_start - start
        offset -= TWO_PI * math.floor(offset / TWO_PI)
        # two arcs of at most ~pi meet in at most two pieces: keep the longer
        s1 = larger(0.0, offset)
        e1 = smaller(length, offset + new_length)
        s2 = 0.0
        e2 = smaller(length, offset - TWO_PI + new_length)
        if e2 - s2 > e1 - s1:
            s1 = s2
            e1 = e2
        if e1 - s1 <= TOL_DIRECTION:
            length = 0.0
            break
        start += s1
        length = e1 - s1
    return start, length


@jit_inline
def _steepest_roll(c_ids, c_n, c_s, nc):
    """The steepest feasible roll on one support sphere (its tangent plane's
    downhill direction): ``(mode, slot, tx, ty, tz, best)``, ``mode`` STABLE
    when there is none; ``best`` is the descent rate a groove must beat."""
    mode = STABLE
    slot_a = -1
    tx = 0.0
    ty = 0.0
    tz = 0.0
    best = TOL_DIRECTION  # a first-order motion must descend faster than this
    for k in range(nc):
        nz = c_n[k, 2]
        # a plane wall never carries a roll alone; the drum wall (c_s < 0)
        # does, down from its equator
        if (c_ids[k] < 0 or nz <= TOL_DIRECTION) \
                and not (c_s[k] < 0.0 and nz > -TOL_DIRECTION):
            continue
        h = math.sqrt(c_n[k, 0] * c_n[k, 0] + c_n[k, 1] * c_n[k, 1])
        if h <= TOL_TOP or h <= best:
            continue
        vx = nz * c_n[k, 0] / h
        vy = nz * c_n[k, 1] / h
        rho = c_s[k]
        if feasible(vx, vy, -h, rho * c_n[k, 0], rho * c_n[k, 1], rho * c_n[k, 2],
                    c_n, c_s, nc, k, -1):
            best = h
            mode = ROLL1
            slot_a = k
            tx = vx
            ty = vy
            tz = -h
    return mode, slot_a, tx, ty, tz, best


@jit_inline
def _steepest_groove(c_ids, c_n, c_s, nc, best):
    """The steepest feasible roll in a groove of two supports, both pushing,
    descending faster than ``best``: ``(mode, slot a, slot b, tx, ty, tz)``,
    ``mode`` STABLE when there is none."""
    mode = STABLE
    slot_a = -1
    slot_b = -1
    tx = 0.0
    ty = 0.0
    tz = 0.0
    for k in range(nc):
        for j in range(k + 1, nc):
            if c_ids[k] < 0 and c_ids[j] < 0:
                continue  # two walls: a vertical line, i.e. a fall
            vx = c_n[k, 1] * c_n[j, 2] - c_n[k, 2] * c_n[j, 1]
            vy = c_n[k, 2] * c_n[j, 0] - c_n[k, 0] * c_n[j, 2]
            vz = c_n[k, 0] * c_n[j, 1] - c_n[k, 1] * c_n[j, 0]
            length = math.sqrt(vx * vx + vy * vy + vz * vz)
            if length <= TOL_PARALLEL:
                continue
            if vz > 0.0:
                length = -length
            vx /= length
            vy /= length
            vz /= length
            if -vz <= best:
                continue
            cosine = c_n[k, 0] * c_n[j, 0] + c_n[k, 1] * c_n[j, 1] + c_n[k, 2] * c_n[j, 2]
            # both must push; a multiplier negative within TOL_TANGENT is
            # accepted too: rolling on the other support alone was refused
            # before, so it curves back into this one (the sphere is held
            # in the groove by curvature)
            if c_n[k, 2] - cosine * c_n[j, 2] < -TOL_TANGENT \
                    or c_n[j, 2] - cosine * c_n[k, 2] < -TOL_TANGENT:
                continue  # one of them would not push: not this active set
            wx, wy, wz = groove_radius(c_n, c_s, k, j)
            if feasible(vx, vy, vz, wx, wy, wz, c_n, c_s, nc, k, j):
                best = -vz
                mode = ROLL2
                slot_a = k
                slot_b = j
                tx = vx
                ty = vy
                tz = vz
    return mode, slot_a, slot_b, tx, ty, tz


@jit_inline
def _balanced_way(c_ids, c_n, c_s, nc, seed, particle, draw):
    """A sphere balanced on a top or a crest (no first-order descent): count
    the feasible ways off it in canonical order, then take one at random
    (second pass). Returns ``(mode, slot a, slot b, tx, ty, tz, draws
    used)``, ``mode`` STABLE when there is no way off."""
    mode = STABLE
    slot_a = -1
    slot_b = -1
    tx = 0.0
    ty = 0.0
    tz = 0.0
    used = 0
    options = 0
    pick = -1
    for counting in (True, False):
        if not counting:
            if options == 0:
                break
            pick = smaller(int(uniform(seed, particle, draw) * options), options - 1)
            used = 1
        index = 0
        for k in range(nc):
            nz = c_n[k, 2]
            if c_ids[k] < 0 or nz <= TOL_DIRECTION:
                continue
            if math.hypot(c_n[k, 0], c_n[k, 1]) > TOL_TOP:
                continue
            start, length = azimuth_arc(c_n, c_s, nc, k)
            if length <= TOL_DIRECTION:
                continue
            if not counting and index == pick:
                angle = start + length * uniform(seed, particle, draw + 1)
                used = 2
                mode = ROLL1
                slot_a = k
                tx = math.cos(angle)
                ty = math.sin(angle)
                tz = 0.0
            index += 1
        for k in range(nc):
            for j in range(k + 1, nc):
                if c_ids[k] < 0 and c_ids[j] < 0:
                    continue
                if c_n[k, 2] <= TOL_DIRECTION and c_n[j, 2] <= TOL_DIRECTION:
                    continue
                vx = c_n[k, 1] * c_n[j, 2] - c_n[k, 2] * c_n[j, 1]
                vy = c_n[k, 2] * c_n[j, 0] - c_n[k, 0] * c_n[j, 2]
                vz = c_n[k, 0] * c_n[j, 1] - c_n[k, 1] * c_n[j, 0]
                length = math.sqrt(vx * vx + vy * vy + vz * vz)
                if length <= TOL_PARALLEL or math.fabs(vz) > TOL_DIRECTION * length:
                    continue
                cosine = (c_n[k, 0] * c_n[j, 0] + c_n[k, 1] * c_n[j, 1]
                          + c_n[k, 2] * c_n[j, 2])
                if c_n[k, 2] - cosine * c_n[j, 2] < -TOL_DIRECTION \
                        or c_n[j, 2] - cosine * c_n[k, 2] < -TOL_DIRECTION:
                    continue
                h = math.hypot(vx, vy)
                wx, wy, wz = groove_radius(c_n, c_s, k, j)
                if wz <= 0.0:
                    continue  # the lowest point of the groove, not its crest
                for sign in (1.0, -1.0):
                    if sign * vz > TOL_LEVEL * length:
                        continue  # before the crest's top that way: uphill
                    ux = sign * vx / h
                    uy = sign * vy / h
                    if not feasible(ux, uy, 0.0, wx, wy, wz, c_n, c_s, nc, k, j):
                        continue
                    if not counting and index == pick:
                        mode = ROLL2
                        slot_a = k
                        slot_b = j
                        tx = ux
                        ty = uy
                        tz = 0.0
                    index += 1
        if counting:
            options = index
    return mode, slot_a, slot_b, tx, ty, tz, used


@jit
def decide(c_ids, c_n, c_s, nc, seed, particle, draw):
    """Next motion from the (id-sorted) contact set ``c_ids, c_n, c_s`` of
    :mod:`btr.backend.contacts` (``nc`` entries).

    Returns ``(mode, slot a, slot b, tx, ty, tz, draws used)``: the motion
    (:data:`codes.FALL`, ``ROLL1``, ``ROLL2`` or ``STABLE``), the contact
    slots of the supports of a roll and the unit direction of its start.
    A sphere touching the floor (or the lowest line of the drum wall, a
    contact with ``c_s < 0``: see :func:`feasible`) is stable; one that no
    contact pushes up
    falls; otherwise the steepest feasible roll, else the steepest groove,
    else a random way off a top or crest, else stable.

    A function of its own, not inlined: the event loop then keeps its
    registers for itself (a heap of 3·10^4 spheres took 4 % less time).
    """
    # one return statement: with several, Numba's reference-count pruning
    # leaves an incref/decref pair per array argument on every event
    mode = FALL
    slot_a = -1
    slot_b = -1
    tx = 0.0
    ty = 0.0
    tz = 0.0
    used = 0
    on_floor = False
    pushes = False
    for k in range(nc):
        if c_ids[k] == codes.FLOOR:
            on_floor = True
        if c_n[k, 2] > TOL_DIRECTION:
            pushes = True
        if c_s[k] < 0.0:
            # the drum wall: it holds a sphere on its equator (a fall there
            # would go through it at second order), and on its lowest line
            # it is a floor (level along y: neutral, taken as stable)
            if c_n[k, 2] > -TOL_DIRECTION:
                pushes = True
            if c_n[k, 2] > 0.0 and math.fabs(c_n[k, 0]) <= TOL_TOP:
                on_floor = True
    if on_floor:
        mode = STABLE
    elif pushes:
        mode, slot_a, tx, ty, tz, best = _steepest_roll(c_ids, c_n, c_s, nc)
        # a feasible roll on one support is already the steepest descent
        # (the projection is unique): grooves are tried only without one
        if mode == STABLE:
            mode, slot_a, slot_b, tx, ty, tz = _steepest_groove(c_ids, c_n, c_s, nc, best)
        if mode == STABLE:
            mode, slot_a, slot_b, tx, ty, tz, used = _balanced_way(c_ids, c_n, c_s, nc, seed,
                                                                   particle, draw)
    return mode, slot_a, slot_b, tx, ty, tz, used


@jit
def choose_supports(c_ids, c_n, nc, out):
    """Write into ``out`` (3,) the three contacts whose cone holds the upward
    vertical with the largest margin (or the floor)."""
    out[0] = codes.NONE
    out[1] = codes.NONE
    out[2] = codes.NONE
    for k in range(nc):
        if c_ids[k] == codes.FLOOR:
            out[0] = codes.FLOOR
            return
        if c_ids[k] == codes.DRUM_WALL and c_n[k, 2] > 0.0 and math.fabs(c_n[k, 0]) <= TOL_TOP:
            out[0] = codes.DRUM_WALL  # its lowest line, a floor
            return
    best = -np.inf
    for a in range(nc):
        for b in range(a + 1, nc):
            for c in range(b + 1, nc):
                # N lambda = e_z by Cramer's rule (z components of cross products)
                nbc_z = c_n[b, 0] * c_n[c, 1] - c_n[b, 1] * c_n[c, 0]
                nca_z = c_n[c, 0] * c_n[a, 1] - c_n[c, 1] * c_n[a, 0]
                nab_z = c_n[a, 0] * c_n[b, 1] - c_n[a, 1] * c_n[b, 0]
                det = (c_n[a, 0] * (c_n[b, 1] * c_n[c, 2] - c_n[b, 2] * c_n[c, 1])
                       + c_n[a, 1] * (c_n[b, 2] * c_n[c, 0] - c_n[b, 0] * c_n[c, 2])
                       + c_n[a, 2] * nbc_z)
                if math.fabs(det) <= 1e-12:
                    continue
                la = nbc_z / det
                lb = nca_z / det
                lc = nab_z / det
                total = la + lb + lc
                if total <= 0.0:
                    continue
                margin = smaller(smaller(la, lb), lc) / total
                if margin > best:
                    best = margin
                    out[0] = c_ids[a]
                    out[1] = c_ids[b]
                    out[2] = c_ids[c]
    if best == -np.inf:
        # fewer than three independent normals (a stack exactly vertical, a
        # crest blocked on both sides): the contacts that push most
        filled = 0
        for k in range(nc):
            if filled < 3 and c_n[k, 2] > TOL_DIRECTION:
                out[filled] = c_ids[k]
                filled += 1
