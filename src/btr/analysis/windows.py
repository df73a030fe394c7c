"""Where the bulk of a packing is: away from the floor, walls and the top."""
import numpy as np

from .surface import SurfaceHeight


def bulk_window(packing, margin_diameters=5.0):
    """A rectangle ``(x0, x1, y0, y1)`` inside the bulk, or None if the
    packing is too small to have one.

    * box / periodic box: the full width (minus ``margin`` at walls), from
      ``margin`` above the floor to ``margin`` below the lowest 10 % of the
      strip heights;
    * open floor (heap): the central 60 % of the base width (centred on the
      median abscissa), up to half the lowest surface height over it.
    """
    if packing.n == 0:
        return None
    margin = margin_diameters * 2.0 * float(packing.radii.max())
    heights = SurfaceHeight().compute(packing)
    strips = heights.x
    h = heights.heights
    kind = packing.container.kind
    if kind in ("box", "periodic"):
        width = float(packing.container.width)
        x0, x1 = (margin, width - margin) if kind == "box" else (0.0, width)
        inside = (strips >= x0) & (strips <= x1) & np.isfinite(h)
        if not inside.any():
            return None
        y1 = float(np.percentile(h[inside], 10)) - margin
    else:
        x = packing.positions[:, 0]
        on_floor = packing.positions[:, -1] <= packing.radii * (1 + 1e-9)
        base = x[on_floor] if on_floor.any() else x
        centre = float(np.median(x))
        half = 0.3 * (float(base.max()) - float(base.min()))
        x0, x1 = centre - half, centre + half
        inside = (strips >= x0) & (strips <= x1) & np.isfinite(h)
        if not inside.any():
            return None
        y1 = 0.5 * float(h[inside].min())
    y0 = margin
    if x1 - x0 <= 2.0 * margin or y1 - y0 <= margin:
        return None
    return (float(x0), float(x1), float(y0), float(y1))
