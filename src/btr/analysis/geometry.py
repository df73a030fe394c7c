"""Exact areas of disks inside rectangles (for packing fractions)."""
import numpy as np


def _chord_integral(u, radius):
    """Antiderivative of sqrt(r^2 - u^2) for |u| <= r."""
    s = np.sqrt(np.maximum(radius * radius - u * u, 0.0))
    return 0.5 * (u * s + radius * radius * np.arcsin(np.clip(u / radius, -1.0, 1.0)))


def _quadrant_area(x, y, radius):
    """Area of the disk of radius r at the origin with u <= x and v <= y."""
    x = np.clip(x, -radius, radius)
    y = np.clip(y, -radius, radius)
    half = np.sqrt(np.maximum(radius * radius - y * y, 0.0))  # |u| < half: chord crosses v = y

    def integral(a, b):  # of sqrt(r^2 - u^2) over [a, b] (empty if b < a)
        inside = _chord_integral(b, radius) - _chord_integral(np.minimum(a, b), radius)
        return np.where(b > a, inside, 0.0)

    def length(a, b):
        return np.maximum(b - a, 0.0)

    middle_hi = np.minimum(x, half)
    middle = integral(-half, middle_hi)
    middle_length = length(-half, middle_hi)
    upper = y >= 0
    # y >= 0: full chords (2 s) outside |u| < half, y + s inside
    outer = integral(-radius, np.minimum(x, -half)) + integral(half, x)
    area_upper = 2.0 * outer + middle + y * middle_length
    # y < 0: only |u| < half contributes y + s
    area_lower = middle + y * middle_length
    return np.where(upper, area_upper, area_lower)


def disk_rectangle_area(centres, radii, x0, x1, y0, y1):
    """Area of each disk inside the rectangle [x0, x1] x [y0, y1].

    Args:
        centres: ``(N, 2)`` disk centres.
        radii: ``(N,)`` radii.

    Returns:
        ``(N,)`` areas (length units squared), exact up to round-off.

    >>> import numpy as np
    >>> float(disk_rectangle_area(np.array([[0.0, 0.0]]), np.array([1.0]), 0, 5, -5, 5)[0])
    1.5707963267948966
    """
    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    cx = centres[:, 0]
    cy = centres[:, 1]
    corners = (
        _quadrant_area(x1 - cx, y1 - cy, radii) - _quadrant_area(x0 - cx, y1 - cy, radii)
        - _quadrant_area(x1 - cx, y0 - cy, radii) + _quadrant_area(x0 - cx, y0 - cy, radii))
    return np.maximum(corners, 0.0)
