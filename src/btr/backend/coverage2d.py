"""Which fixed disks can still be touched: angular coverage masks.

A future disk of radius ``probe`` (the smallest radius still to come) touches
a fixed disk ``j`` only with its centre on the circle ``C_j`` of radius
``radius_j + probe`` around ``j``. A point of ``C_j`` is unusable when it lies
strictly inside the exclusion disk (radius ``radius_k + probe``) of another
particle ``k``, below the floor or beyond a wall. ``C_j`` is split into 64
equal angular bins; bit ``b`` of ``mask[j]`` is set once bin ``b`` lies
entirely inside one such region. A disk whose 64 bits are all set can never
be touched again and leaves the surface.

This test is conservative (a bin covered only by the union of two regions
stays unset), so it never removes a particle that could still be touched; it
may keep a few buried ones, which costs time, not correctness. It is exact
for every probe radius >= ``probe``: a larger disk touching ``j`` contains a
probe-sized disk touching ``j`` at the same point.
"""
import math

import numpy as np

from .jit import jit

NBINS = 64
FULL = np.uint64(0xFFFFFFFFFFFFFFFF)
_ONE = np.uint64(1)
_BIN_WIDTH = 2.0 * math.pi / NBINS
# angular safety margin (rad): a bin must be covered by this much more than its width
MARGIN = 1e-9


@jit
def bin_mask(lo, hi):
    """Bits of the bins lying entirely in the open angular interval (lo, hi) (rad)."""
    b0 = int(math.ceil(lo / _BIN_WIDTH))
    b1 = int(math.floor(hi / _BIN_WIDTH)) - 1
    count = b1 - b0 + 1
    if count <= 0:
        return np.uint64(0)
    if count >= NBINS:
        return FULL
    start = ((b0 % NBINS) + NBINS) % NBINS
    bits = (_ONE << np.uint64(count)) - _ONE
    if start == 0:
        return bits
    return (bits << np.uint64(start)) | (bits >> np.uint64(NBINS - start))


@jit
def arc_mask(dx, dy, rho, sigma):
    """Bins of the circle of radius ``rho`` around the origin lying strictly
    inside the disk of radius ``sigma`` centred at (dx, dy)."""
    d2 = dx * dx + dy * dy
    if d2 >= (rho + sigma) * (rho + sigma) or d2 <= 0.0:
        return np.uint64(0)
    d = math.sqrt(d2)
    c = (rho * rho + d2 - sigma * sigma) / (2.0 * rho * d)
    if c >= 1.0:
        return np.uint64(0)
    if c <= -1.0:
        return FULL
    alpha = math.acos(c)
    beta = math.atan2(dy, dx)
    return bin_mask(beta - alpha + MARGIN, beta + alpha - MARGIN)


@jit
def half_plane_mask(direction, distance, rho):
    """Bins of the circle of radius ``rho`` around the origin beyond the line at
    ``distance`` from the origin, in the direction of angle ``direction`` (rad)."""
    if distance >= rho:
        return np.uint64(0)
    if distance <= -rho:
        return FULL
    alpha = math.acos(distance / rho)
    return bin_mask(direction - alpha + MARGIN, direction + alpha - MARGIN)


@jit
def boundary_mask(x, y, radius, probe, walls, width):
    """Bins of ``C_j`` made unusable by the floor and, with ``walls``, by the
    walls at x = 0 and x = width."""
    rho = radius + probe
    # a probe centre must stay at height >= probe
    mask = half_plane_mask(-0.5 * math.pi, y - probe, rho)
    if walls:
        mask |= half_plane_mask(math.pi, x - probe, rho)
        mask |= half_plane_mask(0.0, (width - probe) - x, rho)
    return mask
