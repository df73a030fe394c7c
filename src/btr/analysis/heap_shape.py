"""Shape of a point-source heap: height, base radius, angle of repose."""
import math

import numpy as np

from ..errors import ConfigurationError
from .surface import SurfaceHeight


class HeapShape:
    """Angle of repose from the flanks of the surface profile h(x).

    The profile is the paper's strip method (:class:`SurfaceHeight`). On each
    side of the apex a straight line is fitted (least squares) to the strips
    whose height lies between ``low`` and ``high`` times the heap height; the
    angle of that side is ``atan(|slope|)``.

    Args:
        low, high: fractions of the height bounding the fitted flank.
        strip_width: strip width (default: the largest diameter).
    """

    def __init__(self, low=0.2, high=0.8, strip_width=None):
        if not 0.0 <= low < high <= 1.0:
            raise ConfigurationError(f"need 0 <= low < high <= 1, got {low}, {high}")
        self.low = low
        self.high = high
        self.strip_width = strip_width
        self._result = None

    def compute(self, packing):
        """Fit both flanks; returns self."""
        if packing.dim != 2:
            raise ConfigurationError("HeapShape handles 2D heaps")
        profile = SurfaceHeight(self.strip_width).compute(packing)
        x, h = profile.x, profile.heights
        filled = np.isfinite(h)
        x, h = x[filled], h[filled]
        apex = int(np.argmax(h))
        height = float(h[apex])
        on_floor = packing.positions[:, 1] <= packing.radii * (1.0 + 1e-9)
        left = packing.positions[:, 0] - packing.radii
        right = packing.positions[:, 0] + packing.radii
        base = (float(left[on_floor].min()), float(right[on_floor].max())) if on_floor.any() \
            else (float(left.min()), float(right.max()))
        sides = {}
        for name, part in (("left", slice(0, apex + 1)), ("right", slice(apex, None))):
            xs, hs = x[part], h[part]
            band = (hs >= self.low * height) & (hs <= self.high * height)
            if band.sum() < 3:
                sides[name] = (float("nan"), float("nan"))
                continue
            slope, intercept = np.polyfit(xs[band], hs[band], 1)
            sides[name] = (math.degrees(math.atan(abs(slope))), float(slope))
        self._result = {
            "apex_x": float(x[apex]),
            "height": height,
            "base": base,
            "base_radius": 0.5 * (base[1] - base[0]),
            "angle_left_deg": sides["left"][0],
            "angle_right_deg": sides["right"][0],
            "slopes": (sides["left"][1], sides["right"][1]),
        }
        self._profile = (x, h)
        return self

    @property
    def height(self):
        """Height of the heap: top of the highest strip."""
        return self._result["height"]

    @property
    def base_radius(self):
        """Half the width of the heap's footprint on the floor."""
        return self._result["base_radius"]

    @property
    def angle_left_deg(self):
        """Angle of repose of the left flank (degrees)."""
        return self._result["angle_left_deg"]

    @property
    def angle_right_deg(self):
        """Angle of repose of the right flank (degrees)."""
        return self._result["angle_right_deg"]

    @property
    def angle_deg(self):
        """Mean of the two flank angles (degrees)."""
        return 0.5 * (self.angle_left_deg + self.angle_right_deg)

    @property
    def apex_x(self):
        """Abscissa of the highest strip."""
        return self._result["apex_x"]

    def plot(self, ax=None):
        """Draw the profile with the fitted flanks; returns the Axes."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        x, h = self._profile
        ax.plot(x, h, lw=1, color="0.3", label="h(x)")
        height = self.height
        for slope, sign in zip(self._result["slopes"], (-1, 1)):
            if math.isfinite(slope):
                xs = np.array([self.apex_x, self.apex_x + sign * height / abs(slope)])
                ax.plot(xs, height - np.abs(xs - self.apex_x) * abs(slope), "--",
                        label=f"{math.degrees(math.atan(abs(slope))):.1f} deg")
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("height")
        ax.legend()
        return ax
