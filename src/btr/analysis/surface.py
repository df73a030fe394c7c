"""Surface height by the paper's strip method (Sec. 5)."""
import numpy as np

from .._checks import positive_finite


class SurfaceHeight:
    """Cut the packing into vertical strips; the height of a strip is the top
    ``y + R`` of the highest particle whose centre lies in it.

    Args:
        strip_width: strip width (length units); default: the largest diameter.
    """

    def __init__(self, strip_width=None):
        self.strip_width = None if strip_width is None else positive_finite(
            strip_width, "strip width")
        self._x = self._heights = None

    def compute(self, packing):
        """Heights of the strips covering the packing; returns self."""
        x = packing.positions[:, 0]
        top = packing.positions[:, -1] + packing.radii
        width = self.strip_width or 2.0 * float(packing.radii.max())
        if packing.container.width is not None:
            lo, hi = 0.0, float(packing.container.width)
        else:
            lo, hi = float(x.min()), float(x.max()) + 1e-12 * max(1.0, abs(float(x.max())))
        count = max(1, int(np.ceil((hi - lo) / width)))
        index = np.clip(((x - lo) / width).astype(np.int64), 0, count - 1)
        heights = np.full(count, np.nan)
        np.fmax.at(heights, index, top)
        self._x = lo + (np.arange(count) + 0.5) * width
        self._heights = heights
        self._used_width = width
        return self

    @property
    def x(self):
        """Strip centres, ``(S,)``."""
        return self._x

    @property
    def heights(self):
        """Height of each strip (NaN for an empty strip), ``(S,)``."""
        return self._heights

    @property
    def mean_height(self):
        """Mean over the non-empty strips, the paper's <h>."""
        return float(np.nanmean(self._heights))

    def plot(self, ax=None):
        """Draw h(x); returns the Axes."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        ax.plot(self._x, self._heights, lw=1)
        ax.set_xlabel("x")
        ax.set_ylabel("surface height h(x)")
        return ax
