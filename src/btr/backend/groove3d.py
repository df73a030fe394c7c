"""The drum wall of the 3D kernel: motions on and against a cylinder.

The wall of a :class:`btr.Drum` is a cylinder along y, of radius ``R`` about
the axis through ``x = ax`` at height ``az``. A sphere of radius ``r`` keeps
its centre within ``rho = R - r`` of the axis, as it would outside a fixed
sphere of negative radius. Three kinds of events need more than the circles
of :mod:`btr.backend.motion3d`:

* a circular motion (a roll on one sphere, a groove of two spheres) meets
  the cylinder where ``|P (c(t) - A)|^2 = rho^2`` (``P`` drops y): a
  trigonometric polynomial of degree 2 in the circle's angle, a quartic in
  ``u = tan(t / 2)`` (:func:`circle_cylinder_coefficients`);
* the groove of the wall and a sphere ``p`` (contact distance ``s``) is the
  intersection of the cylinder and the sphere, not a circle. It is
  parametrised by the angle ``phi`` about the axis, ``x = ax + rho sin phi``,
  ``z = az - rho cos phi`` (``phi = 0`` on the lowest line), with ``y = y_p
  + sigma sqrt(q(phi))``, ``q = s^2 - (x - x_p)^2 - (z - z_p)^2``. In ``t =
  tan(phi / 2)`` its events are roots of quartics: another sphere's contact
  (the sphere's equation minus p's is linear in the centre, so ``(c - p) . d
  = K``, squared), either support's multiplier reaching zero, and ``q = 0``
  (a quadratic: the end of the branch, where the groove turns back);
* the height depends on ``phi`` only, so the groove descends towards ``phi
  = 0`` (``t -> 0``) along its branch.

Roots are found by isolation: the roots of the second derivative (closed
form) split the interval into pieces where the first derivative is
monotone, its roots (bisection) split it into pieces where the quartic is
monotone, and each sign change is bisected to machine precision. No root is
missed and no step size is involved; which roots are events is decided by
the sign of the exact (unsquared) function between consecutive roots.

All functions take and return scalars only (no array: a compiled call with
arrays costs reference counting in the event loop).
"""
import math

from .jit import jit, jit_inline

#: iterations of a bisection: enough for full float64 precision on any
#: bracket the kernels pass (|t| <= 1e3, widths down to 1e-300 are not needed)
_BISECTIONS = 200


@jit_inline
def poly4(c0, c1, c2, c3, c4, u):
    """``c0 + c1 u + c2 u^2 + c3 u^3 + c4 u^4`` (Horner)."""
    return (((c4 * u + c3) * u + c2) * u + c1) * u + c0


@jit_inline
def _bisect(c0, c1, c2, c3, c4, a, b, fa):
    """The root of the quartic in the bracket [a, b] (``fa`` its value at
    a, of the other sign than at b or zero), to machine precision."""
    root = a
    if fa != 0.0:
        for _ in range(_BISECTIONS):
            mid = 0.5 * (a + b)
            if mid <= a or mid >= b:
                break
            fm = poly4(c0, c1, c2, c3, c4, mid)
            if fm == 0.0:
                a = mid
                b = mid
                break
            if (fm > 0.0) == (fa > 0.0):
                a = mid
                fa = fm
            else:
                b = mid
        root = 0.5 * (a + b)
        if fa == 0.0:
            root = a
    return root


@jit_inline
def _quadratic_roots(a, b, c, lo, hi):
    """The roots of ``a u^2 + b u + c`` strictly inside (lo, hi), sorted:
    ``(count, r1, r2)``."""
    count = 0
    r1 = 0.0
    r2 = 0.0
    if a == 0.0:
        if b != 0.0:
            r = -c / b
            if lo < r < hi:
                count = 1
                r1 = r
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            qq = -0.5 * (b + (sq if b >= 0.0 else -sq))
            x1 = qq / a
            x2 = c / qq if qq != 0.0 else x1
            if x2 < x1:
                x1, x2 = x2, x1
            if lo < x1 < hi:
                count = 1
                r1 = x1
            if lo < x2 < hi and x2 != x1:
                if count == 0:
                    r1 = x2
                else:
                    r2 = x2
                count += 1
    return count, r1, r2


@jit_inline
def _roots_between(c0, c1, c2, c3, c4, lo, hi, nb, b1, b2, b3):
    """The roots in [lo, hi] of a quartic that is monotone between the
    sorted breakpoints ``b1 .. b_nb`` (inside (lo, hi)): ``(count, r1, r2,
    r3, r4)``, sorted, each sign change bisected."""
    count = 0
    r1 = r2 = r3 = r4 = 0.0
    a = lo
    fa = poly4(c0, c1, c2, c3, c4, a)
    last = math.nan
    for piece in range(nb + 1):
        if piece < nb:
            b = b1 if piece == 0 else (b2 if piece == 1 else b3)
        else:
            b = hi
        fb = poly4(c0, c1, c2, c3, c4, b)
        root = math.nan
        if fa == 0.0:
            root = a
        elif (fa > 0.0) != (fb > 0.0) or fb == 0.0:
            root = _bisect(c0, c1, c2, c3, c4, a, b, fa)
        if not math.isnan(root) and root != last:
            if count == 0:
                r1 = root
            elif count == 1:
                r2 = root
            elif count == 2:
                r3 = root
            else:
                r4 = root
            count += 1
            last = root
        a = b
        fa = fb
    if fa == 0.0 and a != last and count < 4:
        # the upper end itself
        if count == 0:
            r1 = a
        elif count == 1:
            r2 = a
        elif count == 2:
            r3 = a
        else:
            r4 = a
        count += 1
    return count, r1, r2, r3, r4


@jit
def quartic_roots(c0, c1, c2, c3, c4, lo, hi):
    """All real roots in [lo, hi] (finite, lo < hi) of ``c0 + c1 u + ... +
    c4 u^4``, sorted: ``(count, r1, r2, r3, r4)`` (a root of even
    multiplicity is found only if a value is exactly zero there: the motions
    treat a grazing contact as no contact).

    Example:
        >>> quartic_roots(0.0, -1.0, 0.0, 1.0, 0.0, -2.0, 2.0)[:4]
        (3, -1.0, 0.0, 1.0)
    """
    # the cubic's breakpoints: roots of the second derivative
    n2, q1, q2 = _quadratic_roots(12.0 * c4, 6.0 * c3, 2.0 * c2, lo, hi)
    # the roots of the first derivative on its monotone pieces
    n1, d1, d2, d3, _ = _roots_between(c1, 2.0 * c2, 3.0 * c3, 4.0 * c4, 0.0, lo, hi, n2, q1, q2,
                                       0.0)
    # drop the derivative's roots at the ends: breakpoints lie inside
    k = 0
    e1 = e2 = e3 = 0.0
    for i in range(n1):
        d = d1 if i == 0 else (d2 if i == 1 else d3)
        if lo < d < hi:
            if k == 0:
                e1 = d
            elif k == 1:
                e2 = d
            else:
                e3 = d
            k += 1
    return _roots_between(c0, c1, c2, c3, c4, lo, hi, k, e1, e2, e3)


@jit_inline
def circle_cylinder_coefficients(dx, dz, ax_, az_, bx_, bz_, rc, rho):
    """The quartic in ``u = tan(t / 2)`` whose sign is that of
    ``|P (c(t) - A)|^2 - rho^2`` (positive: beyond the wall) for the circle
    ``c(t) = O + rc (cos t u1 + sin t u2)``, times ``(1 + u^2)^2``.

    ``(dx, dz)``: ``O - A`` in x and z; ``(ax_, az_)``, ``(bx_, bz_)``: the
    x and z components of u1 and u2."""
    e = dx * dx + dz * dz - rho * rho
    fa = 2.0 * rc * (dx * ax_ + dz * az_)
    fb = 2.0 * rc * (dx * bx_ + dz * bz_)
    aa = rc * rc * (ax_ * ax_ + az_ * az_)
    ab = rc * rc * (ax_ * bx_ + az_ * bz_)
    bb = rc * rc * (bx_ * bx_ + bz_ * bz_)
    return (e + fa + aa, 2.0 * fb + 4.0 * ab, 2.0 * e - 2.0 * aa + 4.0 * bb, 2.0 * fb - 4.0 * ab,
            e - fa + aa)


@jit
def circle_cylinder_hit(dx, dz, ax_, az_, bx_, bz_, rc, rho, lo, hi):
    """The first progress ``u`` in [lo, hi] (``0 <= lo``, ``hi`` may be
    inf) at which the circle of :func:`circle_cylinder_coefficients` goes
    beyond the wall: the left end of the first stretch between consecutive
    roots on which the centre lies beyond ``rho`` (inf if none). With ``lo
    > 0`` the stretch that begins at ``lo`` does not count (the wall is a
    contact being left); with ``lo = 0`` a start beyond the wall that moves
    further out reaches the wall at once (0)."""
    c0, c1, c2, c3, c4 = circle_cylinder_coefficients(dx, dz, ax_, az_, bx_, bz_, rc, rho)
    best = math.inf
    # two passes: u in [lo, 1], then w = 1/u in [1/hi, 1] (u in [1, hi])
    for part in range(2):
        if best < math.inf:
            break
        if part == 0:
            a = lo
            b = hi if hi < 1.0 else 1.0
            if a >= b:
                continue
            n, r1, r2, r3, r4 = quartic_roots(c0, c1, c2, c3, c4, a, b)
        else:
            if hi <= 1.0:
                continue
            a = 1.0 / hi if hi < math.inf else 0.0
            b = 1.0 if lo <= 1.0 else 1.0 / lo
            if a >= b:
                continue
            # w^4 P(1/w): the coefficients reversed; roots sorted by u, i.e.
            # by w descending
            n, w1, w2, w3, w4 = quartic_roots(c4, c3, c2, c1, c0, a, b)
            r1 = r2 = r3 = r4 = 0.0
            for i in range(n):
                w = w1 if i == 0 else (w2 if i == 1 else (w3 if i == 2 else w4))
                u = 1.0 / w if w > 0.0 else math.inf
                j = n - 1 - i
                if j == 0:
                    r1 = u
                elif j == 1:
                    r2 = u
                elif j == 2:
                    r3 = u
                else:
                    r4 = u
            a = 1.0 if lo <= 1.0 else lo
            b = hi
        # the stretches between consecutive roots (and the ends)
        left = a
        for i in range(n + 1):
            if i < n:
                right = r1 if i == 0 else (r2 if i == 1 else (r3 if i == 2 else r4))
            else:
                right = b
            if right > left:
                if right < math.inf:
                    mid = 0.5 * (left + right)
                else:
                    mid = 2.0 * left + 1.0
                value = poly4(c0, c1, c2, c3, c4, mid)
                skip = left == lo and lo > 0.0
                if value > 0.0 and not skip and best == math.inf:
                    best = left
            left = right
    return best


@jit_inline
def groove_point(t, ax, az, rho, px, py, pz, s, sigma):
    """The centre on the wall-sphere groove at ``t = tan(phi / 2)``:
    ``(x, y, z, q)`` (q clamped at 0 for y)."""
    inv = 1.0 / (1.0 + t * t)
    sin_phi = 2.0 * t * inv
    cos_phi = (1.0 - t * t) * inv
    x = ax + rho * sin_phi
    z = az - rho * cos_phi
    ex = x - px
    ez = z - pz
    q = s * s - ex * ex - ez * ez
    y = py + sigma * math.sqrt(q if q > 0.0 else 0.0)
    return x, y, z, q


@jit_inline
def groove_q_coefficients(ax, az, rho, px, pz, s):
    """``q (1 + t^2)`` as a quadratic in t: ``(k0, k1, k2)``, with ``X =
    x_p - ax``, ``Z = az - z_p``: ``q = s^2 - rho^2 - X^2 - Z^2 + 2 rho (X
    sin phi + Z cos phi)``."""
    big_x = px - ax
    big_z = az - pz
    base = s * s - rho * rho - big_x * big_x - big_z * big_z
    return base + 2.0 * rho * big_z, 4.0 * rho * big_x, base - 2.0 * rho * big_z


@jit
def groove_end(t0, ax, az, rho, px, pz, s):
    """Where the wall-sphere groove from ``t0`` (not 0) towards ``t = 0``
    ends without an event: at the lowest line (0), or first where ``q``
    turns negative (the branch's end, where the groove turns back).
    Returns t."""
    k0, k1, k2 = groove_q_coefficients(ax, az, rho, px, pz, s)
    lo = t0 if t0 < 0.0 else 0.0
    hi = 0.0 if t0 < 0.0 else t0
    end = 0.0
    n, r1, r2 = _quadratic_roots(k2, k1, k0, lo, hi)
    found = False
    for i in range(n):
        # in the order of the motion (towards 0)
        j = n - 1 - i if t0 > 0.0 else i
        r = r1 if j == 0 else r2
        # the next root ahead, or 0
        ahead = 0.0
        if i + 1 < n:
            ahead = r1 if (n - 1 - (i + 1) if t0 > 0.0 else i + 1) == 0 else r2
        probe_t = 0.5 * (r + ahead)
        if not found and (k2 * probe_t + k1) * probe_t + k0 < 0.0:
            end = r
            found = True
    return end


@jit_inline
def _ordered(t0, t_end, r1, r2, r3, r4, i, n):
    """Root ``i`` of ``n`` (sorted ascending) in the order of the motion
    from ``t0`` towards ``t_end``."""
    j = i if t_end > t0 else n - 1 - i
    return r1 if j == 0 else (r2 if j == 1 else (r3 if j == 2 else r4))


@jit
def groove_sphere_hit(t0, t_end, leaving, ax, az, rho, px, py, pz, s, sigma, qx, qy, qz, sq):
    """The first ``t`` between ``t0`` and ``t_end`` at which the centre on
    the wall-sphere groove (support p at (px, py, pz), contact distance s,
    branch ``sigma``) enters the contact sphere of radius ``sq`` about
    (qx, qy, qz); ``nan`` if it does not. ``leaving``: that sphere is a
    contact at the start (the stretch that begins there does not count)."""
    big_x = px - ax
    big_z = az - pz
    dx = qx - px
    dy = qy - py
    dz = qz - pz
    kk = 0.5 * (s * s + dx * dx + dy * dy + dz * dz - sq * sq)
    # (c - p) . d = K with c - p = (rho sin - X, sigma sqrt q, Z - rho cos):
    # lin(phi) + dy sigma sqrt(q) = K, times (1 + t^2): lin2 = l0 + l1 t + l2 t^2
    const = -dx * big_x + dz * big_z - kk
    l0 = const - dz * rho
    l1 = 2.0 * dx * rho
    l2 = const + dz * rho
    k0, k1, k2 = groove_q_coefficients(ax, az, rho, px, pz, s)
    # dy^2 q (1 + t^2)^2 - lin2^2 = dy^2 (k0 + k1 t + k2 t^2)(1 + t^2) - lin2^2
    w = dy * dy
    c0 = w * k0 - l0 * l0
    c1 = w * k1 - 2.0 * l0 * l1
    c2 = w * (k2 + k0) - (l1 * l1 + 2.0 * l0 * l2)
    c3 = w * k1 - 2.0 * l1 * l2
    c4 = w * k2 - l2 * l2
    lo = t0 if t0 < t_end else t_end
    hi = t_end if t0 < t_end else t0
    found = math.nan
    if hi > lo:
        n, r1, r2, r3, r4 = quartic_roots(c0, c1, c2, c3, c4, lo, hi)
        left = t0
        for i in range(n + 1):
            right = _ordered(t0, t_end, r1, r2, r3, r4, i, n) if i < n else t_end
            if right != left and math.isnan(found):
                mid = 0.5 * (left + right)
                x, y, z, _ = groove_point(mid, ax, az, rho, px, py, pz, s, sigma)
                ex = x - qx
                ey = y - qy
                ez = z - qz
                inside = ex * ex + ey * ey + ez * ez < sq * sq
                if inside and not (leaving and left == t0):
                    found = left
            left = right
    return found


@jit
def groove_release(t0, t_end, ax, az, rho, px, pz, s):
    """The first ``t`` between ``t0`` and ``t_end`` where a support of the
    wall-sphere groove stops pushing (its multiplier turns negative), or
    nan. The multipliers are proportional to ``n_w.z - cos(angle) n_p.z``
    (the wall) and ``n_p.z - cos(angle) n_w.z`` (the sphere), both
    polynomials in ``t`` times ``(1 + t^2)^2``. A multiplier negative at the
    start (within the decision's tolerance) does not release there."""
    big_x = px - ax
    big_z = az - pz
    # s cos(angle) (1 + t^2) = C2 = g0 + g1 t + g2 t^2, (z - z_p)... :
    # Zc2 = s n_p.z (1 + t^2) = h0 + h2 t^2
    g0 = big_z - rho
    g1 = 2.0 * big_x
    g2 = -rho - big_z
    h0 = big_z - rho
    h2 = big_z + rho
    lo = t0 if t0 < t_end else t_end
    hi = t_end if t0 < t_end else t0
    found = math.nan
    for which in range(2):
        if which == 0:
            # s^2 (1 - t^4) - C2 Zc2
            c0 = s * s - g0 * h0
            c1 = -g1 * h0
            c2 = -(g2 * h0 + g0 * h2)
            c3 = -g1 * h2
            c4 = -s * s - g2 * h2
        else:
            # Zc2 (1 + t^2) - C2 (1 - t^2)
            c0 = h0 - g0
            c1 = -g1
            c2 = h0 + h2 - g2 + g0
            c3 = g1
            c4 = h2 + g2
        if hi > lo:
            n, r1, r2, r3, r4 = quartic_roots(c0, c1, c2, c3, c4, lo, hi)
            left = t0
            hit = math.nan
            for i in range(n + 1):
                right = _ordered(t0, t_end, r1, r2, r3, r4, i, n) if i < n else t_end
                if right != left and math.isnan(hit) and left != t0:
                    mid = 0.5 * (left + right)
                    if poly4(c0, c1, c2, c3, c4, mid) < 0.0:
                        hit = left
                left = right
            if not math.isnan(hit):
                earlier = (t0 > t_end and hit > found) or (t0 < t_end and hit < found)
                if math.isnan(found) or earlier:
                    found = hit
    return found
