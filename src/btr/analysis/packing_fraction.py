"""Area fraction of disks in a window and along the height."""
import numpy as np

from ..errors import ConfigurationError
from .geometry import disk_rectangle_area
from .windows import bulk_window


def _with_periodic_images(packing):
    positions = np.asarray(packing.positions, dtype=float)
    radii = np.asarray(packing.radii, dtype=float)
    if packing.container.kind != "periodic":
        return positions, radii
    width = float(packing.container.width)
    near_low = positions[:, 0] < radii
    near_high = positions[:, 0] > width - radii
    low = positions[near_low] + [width, 0.0]
    high = positions[near_high] - [width, 0.0]
    return (np.concatenate([positions, low, high]),
            np.concatenate([radii, radii[near_low], radii[near_high]]))


class PackingFraction:
    """Fraction of a window's area covered by disks (exact disk-rectangle
    areas; periodic images included).

    Args:
        window: ``(x0, x1, y0, y1)``; default :func:`bulk_window`.
        slab: thickness of the horizontal slabs of the height profile
            (default: one largest diameter).
    """

    def __init__(self, window=None, slab=None):
        self.window = window
        self.slab = slab
        self._fraction = None
        self._profile = None

    def compute(self, packing):
        """Fraction in the window and the profile over the window's width; returns self."""
        if packing.dim != 2:
            raise ConfigurationError("PackingFraction handles 2D packings")
        window = self.window if self.window is not None else bulk_window(packing)
        self._used_window = window
        positions, radii = _with_periodic_images(packing)
        if window is None:
            self._fraction = float("nan")
        else:
            x0, x1, y0, y1 = window
            area = disk_rectangle_area(positions, radii, x0, x1, y0, y1).sum()
            self._fraction = float(area / ((x1 - x0) * (y1 - y0)))
        slab = self.slab or 2.0 * float(packing.radii.max())
        top = float((packing.positions[:, -1] + packing.radii).max())
        edges = np.arange(0.0, top + slab, slab)
        if window is not None:
            x0, x1 = window[0], window[1]
        elif packing.container.width is not None:
            x0, x1 = 0.0, float(packing.container.width)
        else:
            x0 = float((packing.positions[:, 0] - packing.radii).min())
            x1 = float((packing.positions[:, 0] + packing.radii).max())
        profile = np.empty(edges.size - 1)
        # particles sorted by height: each slab reads only the disks that can reach it
        order = np.argsort(positions[:, 1], kind="stable")
        heights = positions[order, 1]
        largest = float(radii.max())
        for k in range(edges.size - 1):
            lo, hi = edges[k], edges[k + 1]
            first, last = np.searchsorted(heights, [lo - largest, hi + largest])
            near = order[first:last]
            area = disk_rectangle_area(positions[near], radii[near], x0, x1, lo, hi).sum()
            profile[k] = area / ((x1 - x0) * (hi - lo))
        self._profile = (0.5 * (edges[:-1] + edges[1:]), profile)
        return self

    @property
    def fraction(self):
        """Area fraction in the window (NaN when there is no bulk window)."""
        return self._fraction

    @property
    def used_window(self):
        """The window actually used ``(x0, x1, y0, y1)`` or None."""
        return self._used_window

    @property
    def profile(self):
        """(slab centre heights, area fraction per slab)."""
        return self._profile

    def plot(self, ax=None):
        """Draw the height profile; returns the Axes."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        heights, values = self._profile
        ax.plot(values, heights)
        ax.set_xlabel("area fraction")
        ax.set_ylabel("height")
        return ax
