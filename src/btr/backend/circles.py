"""Planar circle-circle intersection, shared by the 2D and 3D kernels (a
roll's circle against a candidate's contact circle)."""
import math

from .jit import jit_inline


@jit_inline
def circle_intersections(qa, qb, d2, sp, rc):
    """Where the circle of radius ``rc`` around the origin meets the circle
    of radius ``sp`` around ``(qa, qb)`` (``d2 = qa**2 + qb**2``).

    Computed from factored differences: a tiny circle near the big one (d ~
    rc, sp << rc) would otherwise lose its contact distance to cancellation.
    Scalars only (an array argument would be reference-counted per call).

    Returns:
        ``(found, a1, b1, a2, b2)``: whether the circles cross, and the two
        points (the first to the right of the line of centres seen from the
        origin, the second to its left).
    """
    found = (rc - sp) * (rc - sp) < d2 < (rc + sp) * (rc + sp)
    a1 = b1 = a2 = b2 = 0.0
    if found:
        d = math.sqrt(d2)
        inv_d = 1.0 / d
        along = 0.5 * ((d - rc) * (d + rc) + sp * sp) * inv_d
        # two products of two lengths each: four would under- or overflow
        # for radii beyond 1e+-75
        outer = (rc + sp + d) * ((rc - d) + sp)
        inner = ((d - sp) + rc) * ((d - rc) + sp)
        h = 0.5 * math.sqrt(outer) * math.sqrt(inner) * inv_d \
            if outer > 0.0 and inner > 0.0 else 0.0
        ua = qa * inv_d
        ub = qb * inv_d
        a1 = qa - along * ua + h * ub
        b1 = qb - along * ub - h * ua
        a2 = qa - along * ua - h * ub
        b2 = qb - along * ub + h * ua
    return found, a1, b1, a2, b2
