"""Shape of a point-source heap: height, base radius, angle of repose."""
import math

import numpy as np

from ..errors import ConfigurationError
from ._base import Analysis, result
from .surface import SurfaceHeight


class HeapShape(Analysis):
    """Angle of repose from the flanks of the surface profile.

    2D: the profile h(x) is the paper's strip method (:class:`SurfaceHeight`).
    On each side of the apex a straight line is fitted (least squares) to the
    strips whose height lies between ``low`` and ``high`` times the heap
    height; the angle of that side is ``atan(|slope|)``.

    3D: the column heights h(x, y) (:class:`SurfaceHeight`) are averaged over
    rings around the heap axis (ring width: one column side), which gives
    the azimuthally averaged profile h(r). One straight line is fitted to the
    rings whose mean height lies between ``low`` and ``high`` times the heap
    height; ``angle_deg`` is ``atan(|slope|)``. The axis is ``axis`` if given,
    else the median centre of the particles. ``base_radius`` is the largest
    horizontal distance from the axis reached by a particle on the floor;
    ``height`` the top of the highest column. The left and right flank
    angles are not defined in 3D (NaN).

    Args:
        low, high: fractions of the height bounding the fitted flank.
        strip_width: strip width (3D: column side; default: the largest
            diameter).
        axis: 3D only, ``(x, y)`` of the heap axis (default: median centre);
            e.g. ``(0, 0)`` for a point source at the origin.
    """

    _config = ("low", "high", "strip_width", "axis")

    def __init__(self, low=0.2, high=0.8, strip_width=None, axis=None):
        if not 0.0 <= low < high <= 1.0:
            raise ConfigurationError(f"need 0 <= low < high <= 1, got {low}, {high}")
        self.low = low
        self.high = high
        self.strip_width = strip_width
        self.axis = axis

    def _compute(self, packing):
        """Fit both flanks (3D: the azimuthally averaged flank)."""
        if packing.dim == 3:
            return self._compute_3d(packing)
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
        self._dim = 2
        return self

    def _compute_3d(self, packing):
        surface = SurfaceHeight(self.strip_width).compute(packing)
        h = surface.heights
        cx, cy = np.meshgrid(surface.x, surface.y, indexing="ij")
        positions, radii = packing.positions, packing.radii
        if self.axis is not None:
            axis = (float(self.axis[0]), float(self.axis[1]))
        else:
            axis = (float(np.median(positions[:, 0])), float(np.median(positions[:, 1])))
        filled = np.isfinite(h)
        distance = np.hypot(cx - axis[0], cy - axis[1])[filled]
        h = h[filled]
        ring = surface.cell
        index = (distance / ring).astype(np.int64)
        count = np.bincount(index)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.bincount(index, weights=h) / count
        r = (np.arange(count.size) + 0.5) * ring
        keep = count > 0
        r, mean = r[keep], mean[keep]
        height = float(h.max())
        on_floor = positions[:, -1] <= radii * (1.0 + 1e-9)
        reach = np.hypot(positions[:, 0] - axis[0], positions[:, 1] - axis[1]) + radii
        base_radius = float(reach[on_floor].max() if on_floor.any() else reach.max())
        band = (mean >= self.low * height) & (mean <= self.high * height)
        if band.sum() >= 3:
            slope = float(np.polyfit(r[band], mean[band], 1)[0])
            angle = math.degrees(math.atan(abs(slope)))
        else:
            slope = angle = float("nan")
        nan = float("nan")
        self._result = {
            "apex_x": axis[0],
            "apex_y": axis[1],
            "height": height,
            "base_radius": base_radius,
            "angle_deg": angle,
            "angle_left_deg": nan,
            "angle_right_deg": nan,
            "slopes": (slope,),
        }
        self._profile = (r, mean)
        self._dim = 3
        return self

    @result
    def height(self):
        """Height of the heap: top of the highest strip."""
        return self._result["height"]

    @result
    def base_radius(self):
        """Half the width of the heap's footprint on the floor."""
        return self._result["base_radius"]

    @result
    def angle_left_deg(self):
        """Angle of repose of the left flank (degrees)."""
        return self._result["angle_left_deg"]

    @result
    def angle_right_deg(self):
        """Angle of repose of the right flank (degrees)."""
        return self._result["angle_right_deg"]

    @result
    def angle_deg(self):
        """Mean of the two flank angles (degrees); 3D: the angle of the
        azimuthally averaged flank."""
        if "angle_deg" in self._result:
            return self._result["angle_deg"]
        return 0.5 * (self.angle_left_deg + self.angle_right_deg)

    @result
    def apex_x(self):
        """Abscissa of the highest strip (3D: x of the heap axis)."""
        return self._result["apex_x"]

    @result
    def heap_axis(self):
        """3D: ``(x, y)`` of the heap axis used; None in 2D."""
        if self._dim != 3:
            return None
        return (self._result["apex_x"], self._result["apex_y"])

    @result
    def profile(self):
        """2D: (strip centres x, heights h(x)); 3D: (ring mid-radii r, mean
        column height h(r))."""
        return self._profile

    def plot(self, ax=None):
        """Draw the profile with the fitted flanks; returns the Axes."""
        self._require("plot")
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        x, h = self._profile
        if self._dim == 3:
            ax.plot(x, h, lw=1, color="0.3", label="h(r), azimuthal mean")
            slope = self._result["slopes"][0]
            if math.isfinite(slope):
                band = (h >= self.low * self.height) & (h <= self.high * self.height)
                intercept = float(np.mean(h[band] - slope * x[band]))
                xs = np.array([0.0, intercept / abs(slope)])
                ax.plot(xs, intercept + slope * xs, "--", label=f"{self.angle_deg:.1f} deg")
            ax.set_aspect("equal")
            ax.set_xlabel("distance from the axis r")
            ax.set_ylabel("height")
            ax.legend()
            return ax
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
