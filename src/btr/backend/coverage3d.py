"""Which fixed spheres can still be touched: exact coverage of probe spheres.

A future sphere of radius ``probe`` touches a fixed sphere ``i`` only with its
centre on the probe sphere ``S_i`` (radius ``rho_i = radius_i + probe``
around ``i``). A point of ``S_i`` is unusable when it lies strictly inside
the exclusion sphere (radius ``rho_j``) of another sphere ``j``, below the
height ``probe`` (the floor) or beyond a wall's plane. Each of these is an
open cap of ``S_i``: the unit directions ``u`` with ``u . n > h``. Sphere
``i`` is *buried* when its caps cover ``S_i``.

The test is exact, not sampled: if the usable set ``F`` (the complement of
the caps) is neither empty nor the whole sphere, it has a boundary point,
which lies on the circle of some cap and in no other open cap. So ``i`` is
exposed if and only if it has no cap, or some cap's circle has a point that
no other cap covers; the caps met along one circle are angular intervals,
and a sweep over them sorted by start finds a gap (the arcs that wrap
past a full turn cover the start of the sweep as well). Arc ends are
ordered by a pseudo-angle, without trigonometry. Every cap is shrunk by
``tol`` first (``h + tol``), so that exactly touching configurations (a
probe that just fits) count as exposed: the test never buries a sphere that
can be touched, as the 2D bins do (:mod:`btr.backend.coverage2d`).

Like the 2D surface, this is a local criterion: a sphere inside a closed
pore in which a probe fits counts as exposed.

The neighbours come from a cell list built by the caller: ``order`` sorts
the spheres by cell, ``cell_start[c] .. cell_start[c + 1]`` are the entries
of cell ``c = (ix * ny + iy) * nz + iz``, with cells at least ``2 (rmax +
probe)`` wide (all exclusion spheres that can cut ``S_i`` are in the 27
cells around ``i``'s own).
"""
import math

import numpy as np

from .boundaries import PLANE, TYPE, plane_of
from .jit import jit
from .scalar import larger, smaller

FULL_TURN = 4.0  # of the pseudo-angle of :func:`_turn`


@jit
def _cell_of(value, lo, size, n, periodic):
    """Cell index along one axis (folded for a periodic axis, clamped otherwise)."""
    index = int(math.floor((value - lo) / size))
    if periodic:
        index %= n
    return larger(0, smaller(index, n - 1))


@jit
def _turn(x, y):
    """A pseudo-angle of the direction (x, y): increasing with its angle over
    [0, 2 pi), in [0, FULL_TURN) (no trigonometric function: the test of a
    buried sphere orders some 300 arc ends)."""
    if y >= 0.0:
        if x >= 0.0:
            return y / (x + y)
        return 1.0 - x / (y - x)
    if x < 0.0:
        return 2.0 - y / (-x - y)
    return 3.0 + x / (x - y)


@jit
def _unturn(value):
    """A unit direction ``(cos, sin)`` whose pseudo-angle is ``value`` (mod 4)."""
    value -= FULL_TURN * math.floor(value / FULL_TURN)
    quarter = int(value)
    f = value - quarter
    x, y = 1.0 - f, f
    if quarter == 1:
        x, y = -f, 1.0 - f
    elif quarter == 2:
        x, y = f - 1.0, -f
    elif quarter >= 3:
        x, y = f, f - 1.0
    norm = math.sqrt(x * x + y * y)
    return x / norm, y / norm


@jit
def _add_cap(caps, count, nx, ny, nz, h):
    """Append the cap ``u . n > h``; returns the new count, or -1 when the
    cap is the whole sphere (h <= -1). Empty caps (h >= 1) are dropped."""
    if h <= -1.0:
        return -1
    if h >= 1.0:
        return count
    caps[count, 0] = nx
    caps[count, 1] = ny
    caps[count, 2] = nz
    caps[count, 3] = h
    return count + 1


@jit
def _usable_point(caps, count, arcs, witness, row, centre, rho):
    """Whether the caps ``caps[:count]`` leave a point of the unit sphere
    uncovered; if so and ``witness`` has rows, ``witness[row]`` is set to
    ``centre + rho * u`` for one such point ``u``."""
    if count == 0:
        if witness.shape[0] > 0:
            for axis in range(3):
                witness[row, axis] = centre[axis] + (rho if axis == 2 else 0.0)
        return True
    for j in range(count):
        njx = caps[j, 0]
        njy = caps[j, 1]
        njz = caps[j, 2]
        hj = caps[j, 3]
        sj = math.sqrt(larger(0.0, 1.0 - hj * hj))
        # an orthonormal basis (e1, e2) of the circle's plane
        if math.fabs(njx) <= math.fabs(njy) and math.fabs(njx) <= math.fabs(njz):
            e1x, e1y, e1z = 0.0, njz, -njy      # n x e_x
        elif math.fabs(njy) <= math.fabs(njz):
            e1x, e1y, e1z = -njz, 0.0, njx      # n x e_y
        else:
            e1x, e1y, e1z = njy, -njx, 0.0      # n x e_z
        norm = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        e1x /= norm
        e1y /= norm
        e1z /= norm
        e2x = njy * e1z - njz * e1y
        e2y = njz * e1x - njx * e1z
        e2z = njx * e1y - njy * e1x
        # the arcs of the circle inside the other caps:
        # h_j c + s_j m cos(phi - phi0) > h_k
        n_arcs = 0
        whole = False
        for k in range(count):
            if k == j:
                continue
            c = njx * caps[k, 0] + njy * caps[k, 1] + njz * caps[k, 2]
            a = e1x * caps[k, 0] + e1y * caps[k, 1] + e1z * caps[k, 2]
            b = e2x * caps[k, 0] + e2y * caps[k, 1] + e2z * caps[k, 2]
            amplitude = sj * math.sqrt(a * a + b * b)
            excess = caps[k, 3] - hj * c
            if amplitude <= 1e-15:
                # the circle is (nearly) a point or parallel to cap k's
                if excess < 0.0:
                    whole = True
                    break
                continue
            q = excess / amplitude
            if q >= 1.0:
                continue
            if q <= -1.0:
                whole = True
                break
            # the arc's ends: the direction (a, b) turned by -/+ acos(q)
            norm = math.sqrt(a * a + b * b)
            ca = a / norm
            sa = b / norm
            sh = math.sqrt(1.0 - q * q)
            start = _turn(ca * q + sa * sh, sa * q - ca * sh)
            end = _turn(ca * q - sa * sh, sa * q + ca * sh)
            if end <= start:
                end += FULL_TURN
            # insertion into the start-sorted list
            i = n_arcs
            while i > 0 and arcs[i - 1, 0] > start:
                arcs[i, 0] = arcs[i - 1, 0]
                arcs[i, 1] = arcs[i - 1, 1]
                i -= 1
            arcs[i, 0] = start
            arcs[i, 1] = end
            n_arcs += 1
        if whole:
            continue
        # sweep: a gap between the covered intervals is a usable point
        gap = -1.0
        if n_arcs == 0:
            gap = 0.0
        else:
            # the start of the sweep is also covered by the arcs that wrap
            # past a full turn
            reach = arcs[0, 1]
            for i in range(1, n_arcs):
                reach = larger(reach, arcs[i, 1] - FULL_TURN)
            for i in range(1, n_arcs):
                if arcs[i, 0] > reach:
                    gap = 0.5 * (reach + arcs[i, 0])
                    break
                reach = larger(reach, arcs[i, 1])
            if gap < 0.0 and reach < arcs[0, 0] + FULL_TURN:
                gap = 0.5 * (reach + arcs[0, 0] + FULL_TURN)
        if gap >= 0.0:
            if witness.shape[0] > 0:
                cg, sg = _unturn(gap)
                cg *= sj
                sg *= sj
                witness[row, 0] = centre[0] + rho * (hj * njx + cg * e1x + sg * e2x)
                witness[row, 1] = centre[1] + rho * (hj * njy + cg * e1y + sg * e2y)
                witness[row, 2] = centre[2] + rho * (hj * njz + cg * e1z + sg * e2z)
            return True
    return False


@jit
def _axis_cells(centre_cell, n, periodic, out):
    """The cells next to and including ``centre_cell`` on an axis of ``n``
    cells, each once (a periodic axis of fewer than 3 cells has them all):
    written to ``out`` (3,), returns their number."""
    count = 0
    if periodic and n < 3:
        for cell in range(n):
            out[count] = cell
            count += 1
        return count
    for cell in range(centre_cell - 1, centre_cell + 2):
        if periodic:
            out[count] = cell % n
            count += 1
        elif 0 <= cell < n:
            out[count] = cell
            count += 1
    return count


@jit
def _boundary_caps(table, xi, yi, zi, rho, probe, tol, caps):
    """The caps that the boundaries of ``table`` (the floor first) cut from
    the probe sphere of radius ``rho`` around (xi, yi, zi): a probe centre
    stays ``probe`` inside every plane. Returns their number, or -1 when one
    is the whole sphere."""
    count = 0
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) != PLANE or count < 0:
            continue
        axis, offset, side = plane_of(table, row, 0.0)
        position = xi if axis == 0 else (yi if axis == 1 else zi)
        # the distance the probe's centre may still go towards the plane
        if side > 0.0:
            distance = (position - offset) - probe
        else:
            distance = (offset - probe) - position
        # the cap's normal points out of the container
        count = _add_cap(caps, count, -side if axis == 0 else 0.0, -side if axis == 1 else 0.0,
                         -side if axis == 2 else 0.0, distance / rho + tol)
    return count


@jit
def _gather_caps(i, positions, radii, probe, order, cell_start, shape, lo, size, table,
                 period_x, period_y, tol, caps, cells):
    """The caps of sphere ``i``'s probe sphere, written to ``caps``; returns
    their number, -1 when one of them is the whole sphere, -2 when ``caps``
    is too small."""
    xi = positions[i, 0]
    yi = positions[i, 1]
    zi = positions[i, 2]
    rho = radii[i] + probe
    count = _boundary_caps(table, xi, yi, zi, rho, probe, tol, caps)
    if count < 0:
        return -1
    periodic_x = period_x > 0.0
    periodic_y = period_y > 0.0
    n_x = _axis_cells(_cell_of(xi, lo[0], size[0], shape[0], periodic_x), shape[0],
                      periodic_x, cells[0])
    n_y = _axis_cells(_cell_of(yi, lo[1], size[1], shape[1], periodic_y), shape[1],
                      periodic_y, cells[1])
    n_z = _axis_cells(_cell_of(zi, lo[2], size[2], shape[2], False), shape[2], False,
                      cells[2])
    capacity = caps.shape[0]
    for a in range(n_x):
        for b in range(n_y):
            for c in range(n_z):
                cell = (cells[0, a] * shape[1] + cells[1, b]) * shape[2] + cells[2, c]
                for entry in range(cell_start[cell], cell_start[cell + 1]):
                    j = order[entry]
                    if j == i:
                        continue
                    dx = positions[j, 0] - xi
                    dy = positions[j, 1] - yi
                    dz = positions[j, 2] - zi
                    if periodic_x:
                        dx -= period_x * math.floor(dx / period_x + 0.5)
                    if periodic_y:
                        dy -= period_y * math.floor(dy / period_y + 0.5)
                    rho_j = radii[j] + probe
                    d2 = dx * dx + dy * dy + dz * dz
                    if d2 >= (rho + rho_j) * (rho + rho_j):
                        continue
                    if d2 <= 0.0:
                        if rho_j >= rho:
                            return -1
                        continue
                    if count == capacity:
                        return -2
                    d = math.sqrt(d2)
                    count = _add_cap(caps, count, dx / d, dy / d, dz / d,
                                     (rho * rho + d2 - rho_j * rho_j) / (2.0 * rho * d) + tol)
                    if count < 0:
                        return -1
    return count


@jit
def exposed_spheres(positions, radii, probe, order, cell_start, shape, lo, size, table,
                    period_x, period_y, tol, out, witness, caps, arcs):
    """Set ``out[i]`` (bool, (N,)) to whether sphere ``i`` can still be touched
    by a sphere of radius ``probe``.

    Args:
        positions: (N, 3) centres (periodic axes folded into [0, period)).
        radii: (N,) radii.
        probe: radius of the probe sphere (> 0).
        order, cell_start: the cell list (see the module docstring).
        shape: (3,) int64 cells per axis; lo, size: (3,) lower corner and cell sides.
        table: the container's boundaries (:mod:`btr.backend.boundaries`).
        period_x, period_y: the periods of x and y (0: not periodic).
        tol: relative shrink of every cap (of ``h``, a cosine).
        out: (N,) bool output.
        witness: (N, 3) or (0, 3): a usable probe centre of each exposed sphere.
        caps: (K, 4) scratch, K at least the number of caps of one sphere;
            arcs: (K, 2) scratch.

    Returns:
        0, or ``-(i + 1)`` when sphere ``i`` has more than K caps (the caller
        enlarges the scratch and calls again).
    """
    cells = np.empty((3, 3), dtype=np.int64)
    for i in range(positions.shape[0]):
        count = _gather_caps(i, positions, radii, probe, order, cell_start, shape, lo, size,
                             table, period_x, period_y, tol, caps, cells)
        if count == -2:
            return -(i + 1)
        out[i] = count >= 0 and _usable_point(caps, count, arcs, witness, i, positions[i],
                                              radii[i] + probe)
    return 0
