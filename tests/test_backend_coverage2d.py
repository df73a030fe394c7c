"""The angular coverage masks that decide which disks leave the surface."""
import math

from hypothesis import given, settings, strategies as st

import btr
from btr.backend.coverage2d import NBINS, bin_of, boundary_mask, pair_masks

WIDTH = 2 * math.pi / NBINS
# the boundary tables of an open floor and of a box 10 wide
OPEN = btr.OpenFloor().kernel_table(2)
BOX = btr.Box(10.0).kernel_table(2)


def bits(mask):
    return {b for b in range(NBINS) if (int(mask) >> b) & 1}


def reference_arc_bins(dx, dy, rho, sigma, margin=1e-9):
    """Bins of the circle (radius rho, origin) strictly inside disk(sigma, (dx, dy)), by trig."""
    d = math.hypot(dx, dy)
    if d >= rho + sigma:
        return set()
    c = (rho * rho + d * d - sigma * sigma) / (2 * rho * d)
    if c >= 1 or c <= -1:
        return set()
    alpha = math.acos(c)
    beta = math.atan2(dy, dx)
    if alpha < WIDTH:
        return set()
    first = math.ceil((beta - alpha + margin) / WIDTH)
    last = math.floor((beta + alpha - margin) / WIDTH) - 1
    return {b % NBINS for b in range(first, last + 1)}


@settings(max_examples=400, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1))
def test_bin_of_matches_atan2(x, y):
    if math.hypot(x, y) < 1e-6:
        return
    angle = math.atan2(y, x) % (2 * math.pi)
    expected = int(angle // WIDTH) % NBINS
    got = bin_of(x, y)
    # the two may differ only for directions within round-off of a bin boundary
    if got != expected:
        assert abs(angle / WIDTH - round(angle / WIDTH)) < 1e-9


@settings(max_examples=400, deadline=None)
@given(st.floats(0.3, 3.0), st.floats(0.3, 3.0), st.floats(0, 2 * math.pi),
       st.floats(0.0, 3.0))
def test_pair_masks_match_trigonometry(rho_a, rho_b, angle, gap):
    # two non-overlapping disks of radii rho - probe at distance >= the radius sum
    probe = 0.25
    d = (rho_a - probe) + (rho_b - probe) + gap
    dx, dy = d * math.cos(angle), d * math.sin(angle)
    mask_a, mask_b = pair_masks(dx, dy, rho_a, rho_b)
    assert bits(mask_a) == reference_arc_bins(dx, dy, rho_a, rho_b)
    assert bits(mask_b) == reference_arc_bins(-dx, -dy, rho_b, rho_a)


def test_triangular_neighbours_bury_a_disk():
    # six touching equal neighbours cover the whole probe circle (probe = radius)
    full = 0
    for k in range(6):
        a = k * math.pi / 3
        full |= int(pair_masks(2 * math.cos(a), 2 * math.sin(a), 2.0, 2.0)[0])
    assert full == 2 ** NBINS - 1


def test_five_neighbours_leave_the_sixth_site_open():
    mask = 0
    for k in range(5):
        a = k * math.pi / 3
        mask |= int(pair_masks(2 * math.cos(a), 2 * math.sin(a), 2.0, 2.0)[0])
    open_bins = set(range(NBINS)) - bits(mask)
    # the free site is at 300 degrees: its bin (and only bins near it) stay open
    assert int(math.radians(300) // WIDTH) in open_bins
    assert all(abs((b + 0.5) * WIDTH - math.radians(300)) < math.radians(61) for b in open_bins)


def test_tangent_circles_cover_nothing():
    # regression: an arc narrower than a bin must not wrap into an almost full mask
    mask_a, mask_b = pair_masks(4.0 * (1 - 1e-15), 0.0, 2.0, 2.0)
    assert mask_a == 0 and mask_b == 0


def test_floor_covers_lower_half_of_a_floor_disk():
    mask = bits(boundary_mask(OPEN, 5.0, 1.0, 1.0, 1.0))
    assert mask == set(range(NBINS // 2 + 1, NBINS - 1))
    assert bits(boundary_mask(OPEN, 5.0, 10.0, 1.0, 1.0)) == set()


def test_walls_cover_their_side():
    left = bits(boundary_mask(BOX, 1.0, 50.0, 1.0, 1.0))
    assert int(math.pi // WIDTH) in left and 0 not in left
    right = bits(boundary_mask(BOX, 9.0, 50.0, 1.0, 1.0))
    assert 1 in right and int(math.pi // WIDTH) not in right
