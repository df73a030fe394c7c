"""Measurements of a rotating drum (:mod:`btr.applications.drum`): the free
surface, the flowing layer, radial segregation and tracer orbits.

Example:
    >>> import btr
    >>> from btr.analysis.drum import RadialSegregation
    >>> drum = btr.RotatingDrum(400, btr.Discrete([0.4, 0.8], [0.5, 0.5]), seed=1)
    >>> index = RadialSegregation().compute(drum.packing).index
    >>> bool(-1.0 < index < 1.0)
    True
"""
import math

import numpy as np

from .._checks import finite, positive_finite
from ..errors import ConfigurationError
from ._base import Analysis, result


def _drum(packing):
    container = packing.container.for_dim(packing.dim)
    axis = container.rotation_axis()
    if axis is None:
        raise ConfigurationError("this analysis needs a drum packing")
    return container, axis


def _weights(packing):
    """Area (2D) or volume (3D) weights of the particles."""
    return packing.radii ** packing.dim


def _turn(positions, axis, angle):
    from ..applications.drum import rotate

    return rotate(positions, axis, angle)


class DrumSurface(Analysis):
    """The free surface of the bed: the strip method of
    :class:`~btr.analysis.SurfaceHeight` across the drum (the highest top
    in each vertical strip; 3D: strips along x over the whole depth), the
    free surface being the longest run of strips whose highest particle is
    not against the wall (where the bed meets the wall, a strip ends at the
    wall), and a straight line fitted over the middle of that chord.

    Args:
        strip_width: width of the strips (length units); default the largest
            diameter.
        middle: the fraction of the chord (the strips that hold particles)
            the line is fitted over, centred on its middle (default 0.5).

    Results:
        angle: the slope of the fitted line (degrees; positive when the
            surface rises towards +x, where a drum turning counter-clockwise
            carries the bed up).
        x, height: the free surface's profile, ``(S,)`` each.
    """

    _config = ("strip_width", "middle")

    def __init__(self, strip_width=None, middle=0.5):
        self.strip_width = strip_width
        self.middle = finite(middle, "middle fraction")
        if not 0.0 < self.middle <= 1.0:
            raise ConfigurationError(f"the middle fraction must lie in (0, 1], got {middle!r}")

    def _compute(self, packing):
        container, _ = _drum(packing)
        radii = packing.radii
        rmax = float(radii.max())
        width = 2.0 * rmax if self.strip_width is None else positive_finite(
            self.strip_width, "strip width")
        x = packing.positions[:, 0]
        top = packing.positions[:, -1] + radii
        lo = float(x.min())
        count = max(1, int(np.ceil((float(x.max()) - lo) / width)) + 1)
        index = ((x - lo) / width).astype(np.int64)
        # the highest particle of each strip
        order = np.lexsort((top, index))
        last = np.flatnonzero(np.diff(np.append(index[order], count)) != 0)
        highest = order[last]
        strip = index[highest]
        # a strip whose highest particle lies against the wall ends at the
        # wall, not at the free surface: the free surface is the longest run
        # of neighbouring strips whose highest particle is farther than a
        # largest diameter from the wall
        free = container.wall(packing.dim).distance(packing.positions[highest]) \
            - radii[highest] > 2.0 * rmax
        runs = np.split(np.arange(strip.size), np.flatnonzero(
            (np.diff(strip) != 1) | (np.diff(free.astype(np.int8)) != 0)) + 1)
        runs = [run for run in runs if free[run[0]]]
        if not runs:
            raise ConfigurationError("the bed has no free surface away from the wall")
        run = max(runs, key=len)
        self._x = lo + (strip[run] + 0.5) * width
        self._height = top[highest[run]]
        if self._x.size < 2:
            raise ConfigurationError("the bed is too small to fit a surface")
        lo, hi = self._x.min(), self._x.max()
        centre, half = 0.5 * (lo + hi), 0.5 * self.middle * (hi - lo)
        window = np.abs(self._x - centre) <= half
        if window.sum() < 2:
            window = np.ones_like(window)
        slope, offset = np.polyfit(self._x[window], self._height[window], 1)
        self._slope, self._offset = float(slope), float(offset)
        self._window = (centre - half, centre + half)

    @result
    def angle(self):
        """Angle of the fitted surface line against the horizontal (degrees)."""
        return math.degrees(math.atan(self._slope))

    @result
    def line(self):
        """``(slope, offset)`` of the fitted line ``height = slope x + offset``."""
        return self._slope, self._offset

    @result
    def x(self):
        """Centres of the strips that hold particles, ``(S,)``."""
        return self._x

    @result
    def height(self):
        """Surface height of those strips, ``(S,)``."""
        return self._height

    def plot(self, ax=None):
        """The profile and the fitted line."""
        self._require("plot")
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        ax.plot(self._x, self._height, ".", ms=3, label="surface (strips)")
        xs = np.array(self._window)
        ax.plot(xs, self._slope * xs + self._offset, "-",
                label=f"fit over the middle: {self.angle:.1f}°")
        ax.set_xlabel("x")
        ax.set_ylabel("surface height")
        ax.legend()
        return ax


class FlowingLayer(Analysis):
    """The particles that did not turn rigidly with the drum in one step.

    Args:
        previous: the drum packing before the step (with the same ``ids``).
        step_angle: the drum's rotation in the step (degrees).
        threshold: a particle flows when it ends farther than this fraction
            of its radius from where the rigid rotation took it (default 0.1).

    Results:
        flowing: ``(N,)`` bool, in the order of the packing computed.
        fraction: the fraction of the particles that flow.
        thickness: the layer's mean thickness across the middle half of the
            chord: per strip, the depth below the fitted surface line of the
            lowest flowing particle's bottom, measured normal to the line.
    """

    _config = ("step_angle", "threshold")

    def __init__(self, previous, step_angle, threshold=0.1):
        self.previous = previous
        self.step_angle = finite(step_angle, "step angle")
        self.threshold = positive_finite(threshold, "threshold")

    def _compute(self, packing):
        _, axis = _drum(packing)
        before = self.previous
        if before.n != packing.n or not np.array_equal(np.sort(before.ids),
                                                       np.sort(packing.ids)):
            raise ConfigurationError("the two drum packings do not hold the same particles")
        where = np.empty(packing.n, dtype=np.int64)
        where[before.ids] = np.arange(before.n)
        rigid = _turn(before.positions, axis, math.radians(self.step_angle))[where[packing.ids]]
        shift = np.linalg.norm(packing.positions - rigid, axis=1) / packing.radii
        self._flowing = shift > self.threshold
        surface = DrumSurface().compute(packing)
        slope, offset = surface.line
        lo, hi = surface._window
        width = 2.0 * float(packing.radii.max())
        x = packing.positions[:, 0]
        depth = (slope * x + offset - packing.positions[:, -1]) / math.hypot(1.0, slope) \
            + packing.radii
        depths = []
        for left in np.arange(lo, hi, width):
            inside = self._flowing & (x >= left) & (x < left + width)
            if inside.any():
                depths.append(float(depth[inside].max()))
        self._thickness = float(np.mean(depths)) if depths else 0.0

    @result
    def flowing(self):
        """``(N,)`` bool: the particles that flowed in the step."""
        return self._flowing

    @result
    def fraction(self):
        """Fraction of the particles that flowed."""
        return float(np.mean(self._flowing)) if self._flowing.size else 0.0

    @result
    def thickness(self):
        """Mean thickness of the flowing layer (length units)."""
        return self._thickness


class RadialSegregation(Analysis):
    """Radial segregation in the drum: where the small and the large
    particles sit relative to the bed's centre of mass.

    Particles are ranked by radius and split into thirds by number; equal
    radii are ranked by a fixed random key of their identity (so a
    monodisperse bed has random thirds and an index near 0, within about
    ``1 / sqrt(N)``).

    Args:
        bins: number of distance bins of :attr:`profile`.

    Results:
        index: (mean distance of the largest third from the bed's centre of
            mass - that of the smallest third) / drum radius: positive when
            the small particles gather in a core.
        centres_index: the distance between the centres of mass of the
            smallest and the largest third / drum radius.
        profile: ``(distances (bins,), mean radius (bins,))``.
    """

    _config = ("bins",)

    def __init__(self, bins=20):
        self.bins = int(bins)
        if self.bins < 1:
            raise ConfigurationError(f"bins must be positive, got {bins!r}")

    def _compute(self, packing):
        container, _ = _drum(packing)
        if packing.n < 3:
            raise ConfigurationError("radial segregation needs at least 3 particles")
        plane = packing.positions[:, [0, packing.dim - 1]]
        weights = _weights(packing)
        centre = np.average(plane, axis=0, weights=weights)
        distance = np.linalg.norm(plane - centre, axis=1)
        # equal radii are ranked by a fixed random key of their identity, so
        # that the thirds of a monodisperse bed are random, not spatial
        keys = np.random.default_rng(0x5E6).random(int(packing.ids.max()) + 1)[packing.ids]
        rank = np.lexsort((keys, packing.radii))
        third = packing.n // 3
        small, large = rank[:third], rank[-third:]
        scale = container.radius
        self._index = float(distance[large].mean() - distance[small].mean()) / scale
        self._centres = float(np.linalg.norm(
            np.average(plane[large], axis=0, weights=weights[large])
            - np.average(plane[small], axis=0, weights=weights[small]))) / scale
        edges = np.linspace(0.0, distance.max() * (1 + 1e-12), self.bins + 1)
        which = np.clip(np.digitize(distance, edges) - 1, 0, self.bins - 1)
        counts = np.bincount(which, minlength=self.bins)
        sums = np.bincount(which, weights=packing.radii, minlength=self.bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            self._profile = (0.5 * (edges[1:] + edges[:-1]), sums / counts)

    @result
    def index(self):
        """Segregation index (see the class docstring)."""
        return self._index

    @result
    def centres_index(self):
        """Distance between the centres of mass of the smallest and largest
        third, in drum radii."""
        return self._centres

    @result
    def profile(self):
        """``(distance, mean radius)`` from the bed's centre of mass."""
        return self._profile

    def plot(self, ax=None):
        """Mean radius against the distance from the bed's centre of mass."""
        self._require("plot")
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        ax.plot(*self._profile, "o-", ms=3)
        ax.set_xlabel("distance from the bed's centre of mass")
        ax.set_ylabel("mean radius")
        ax.set_title(f"segregation index {self._index:.3f}")
        return ax


class WallLayer(Analysis):
    """Particles carried up the drum wall above the free surface: those
    within ``reach`` diameters of the wall whose tops lie more than ``margin``
    largest diameters above the fitted surface line (:class:`DrumSurface`).
    Geometric stability allows a chain of particles along a concave wall,
    each wedged between the wall and the one below it; this measures it.

    Args:
        margin: height above the surface line, in largest diameters.
        reach: distance from the wall, in the particle's diameters.

    Results:
        mask: ``(N,)`` bool, the particles of the layer.
        count: how many.
        highest: the angle (degrees above the axis's horizontal) of the
            highest of them on the wall, or None.
    """

    _config = ("margin", "reach")

    def __init__(self, margin=2.0, reach=0.5):
        self.margin = positive_finite(margin, "margin")
        self.reach = positive_finite(reach, "reach")

    def _compute(self, packing):
        container, axis = _drum(packing)
        slope, offset = DrumSurface().compute(packing).line
        x = packing.positions[:, 0]
        z = packing.positions[:, -1]
        radii = packing.radii
        gap = container.wall(packing.dim).distance(packing.positions) - radii
        above = z + radii - (slope * x + offset)
        self._mask = (gap <= 2.0 * self.reach * radii) & \
            (above > self.margin * 2.0 * float(radii.max()))
        self._highest = None
        if self._mask.any():
            angles = np.degrees(np.arctan2(z[self._mask] - axis[1],
                                           np.abs(x[self._mask] - axis[0])))
            self._highest = float(angles.max())

    @result
    def mask(self):
        """``(N,)`` bool: the particles of the wall layer."""
        return self._mask

    @result
    def count(self):
        """Number of particles in the wall layer."""
        return int(self._mask.sum())

    @result
    def highest(self):
        """Angle of the highest wall-layer particle above the axis's
        horizontal (degrees; negative below it), or None."""
        return self._highest


def tracer_orbits(packings, ids):
    """Where the tracer particles ``ids`` were in each packing, in the drum's
    frame (turned back by the drum's total angle, ``meta["drum"]["angle"]``).

    Args:
        packings: drum packings (snapshots of one run), in time order.
        ids: the identities of the tracers, ``(k,)``.

    Returns:
        ``(T, k, d)`` float64.
    """
    ids = np.asarray(ids, dtype=np.int64)
    out = []
    for packing in packings:
        _, axis = _drum(packing)
        where = np.full(int(packing.ids.max()) + 1, -1, dtype=np.int64)
        where[packing.ids] = np.arange(packing.n)
        if ids.min() < 0 or ids.max() >= where.size or np.any(where[ids] < 0):
            raise ConfigurationError("a tracer id is not in every packing")
        angle = float(packing.meta.get("drum", {}).get("angle", 0.0))
        out.append(_turn(packing.positions[where[ids]], axis, -math.radians(angle)))
    return np.array(out)
