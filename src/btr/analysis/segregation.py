"""Size segregation and stratification of mixtures (the paper's Sec. 4), for
2D packings of disks and 3D packings of spheres (vertical axis last)."""
import math

import numpy as np

from .._checks import positive_finite
from ..errors import ConfigurationError
from ._base import Analysis, result


#: half opening of the wedges of wave vectors compared by the anisotropy (degrees)
WEDGE_HALF_ANGLE_DEG = 15.0


def small_mask(radii, threshold=None):
    """Which particles count as small: radius below ``threshold`` (default:
    the midpoint between the smallest and the largest radius)."""
    radii = np.asarray(radii)
    if threshold is None:
        threshold = 0.5 * (float(radii.min()) + float(radii.max()))
    return radii < threshold


def _fraction_field(x, y, weight, is_small, x_edges, y_edges):
    """Area fraction of small particles per cell (NaN in empty cells)."""
    total, _, _ = np.histogram2d(x, y, bins=(x_edges, y_edges), weights=weight)
    small, _, _ = np.histogram2d(x[is_small], y[is_small], bins=(x_edges, y_edges),
                                 weights=weight[is_small])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, small / total, np.nan)


def _binned_fraction(distance, weight, is_small, edges):
    """(bin centres, weighted fraction of small particles per bin; NaN if empty)."""
    total, _ = np.histogram(distance, edges, weights=weight)
    small, _ = np.histogram(distance[is_small], edges, weights=weight[is_small])
    with np.errstate(invalid="ignore", divide="ignore"):
        return 0.5 * (edges[:-1] + edges[1:]), np.where(total > 0, small / total, np.nan)


def stripe_analysis(field, cell, longest=None):
    """Orientation, spacing and strength of stripes in a 2D field.

    Stripes show as a peak of the power spectrum of the field's fluctuations
    at a wave vector normal to them. Cells outside the packing (NaN) count as
    zero fluctuation.

    Args:
        field: ``(nx, ny)`` values on square cells of size ``cell`` (NaN = outside).
        cell: cell size (length units).
        longest: longest stripe spacing considered (length units; default a
            third of the smaller side of the field).

    Returns:
        dict with ``orientation_deg`` (direction of the stripes, degrees from
        +x, in [0, 180)), ``spacing`` (distance between equal stripes, length
        units), ``contrast`` (peak power over the median power in the band
        considered) and ``anisotropy`` (spectral power within
        :data:`WEDGE_HALF_ANGLE_DEG` of the peak's direction over the power
        at right angles to it; about 1 for an isotropic field).
    """
    mask = np.isfinite(field)
    nan = float("nan")
    if mask.sum() < 16:
        return {"orientation_deg": nan, "spacing": nan, "contrast": nan, "anisotropy": nan}
    values = np.where(mask, field - np.nanmean(field), 0.0)
    nx, ny = field.shape
    pad = 4  # zero padding interpolates the spectrum between its natural frequencies
    power = np.abs(np.fft.fft2(values, (pad * nx, pad * ny))) ** 2
    fx = np.fft.fftfreq(pad * nx, d=cell)
    fy = np.fft.fftfreq(pad * ny, d=cell)
    kx, ky = np.meshgrid(fx, fy, indexing="ij")
    frequency = np.hypot(kx, ky)
    if longest is None:
        longest = min(nx, ny) * cell / 3.0
    band = (frequency >= 1.0 / longest) & (frequency <= 0.5 / cell)
    if not band.any() or not np.any(power[band] > 0):
        return {"orientation_deg": nan, "spacing": nan, "contrast": nan, "anisotropy": nan}
    # the direction of wave vectors that carries the most power (a wedge of
    # +-WEDGE_HALF_ANGLE_DEG scanned in 1-degree steps) is normal to the
    # stripes; the anisotropy compares it with the wedge at right angles
    direction = np.arctan2(ky[band], kx[band])
    weights = power[band]
    bins = np.histogram(np.degrees(direction) % 180.0, bins=180, range=(0.0, 180.0),
                        weights=weights)[0]
    half = int(WEDGE_HALF_ANGLE_DEG)
    wedges = np.array([bins.take(range(c - half, c + half + 1), mode="wrap").sum()
                       for c in range(180)])
    normal = int(np.argmax(wedges))
    across = wedges[(normal + 90) % 180]
    # the spacing: the strongest wave vector inside the winning wedge
    offset = np.abs((np.degrees(direction) - normal + 90.0) % 180.0 - 90.0)
    inside = offset <= WEDGE_HALF_ANGLE_DEG
    peak = np.argmax(np.where(inside, weights, -1.0))
    peak_x, peak_y = kx[band][peak], ky[band][peak]
    frequency_peak = math.hypot(peak_x, peak_y)
    # the orientation of the strongest wave vector in the wedge: exact for
    # clean stripes, and within the wedge for noisy ones
    return {"orientation_deg": (math.degrees(math.atan2(peak_y, peak_x)) + 90.0) % 180.0,
            "spacing": float(1.0 / frequency_peak),
            "contrast": float(weights[peak] / np.median(weights)),
            "anisotropy": float(wedges[normal] / across) if across > 0 else nan}


class Segregation(Analysis):
    """Local fraction of small particles: a map, radial and flank profiles,
    and the stripes of stratification.

    Fractions are by area in 2D and by volume in 3D (each particle weighted
    by its area or volume, binned by its centre). A particle is small if its
    radius is below ``threshold`` (:func:`small_mask`).

    2D: the map covers the plane of the packing (x, y); the radial profile is
    the fraction against ``|x - x_c|`` (``x_c`` the median x of the
    particles) and the flank profile the fraction within ``layer`` below the
    surface h(x) against ``|x - apex|``.

    "Open floor" below means any container that is not bounded
    (:attr:`~btr.containers.Container.bounded` False), "box" one that is.

    3D (spheres, vertical axis z): the map lies in the vertical x-z plane.
    On an open floor it is the vertical section through the heap axis: the
    particles whose centres lie in the slab ``|y - axis_y| <= slab / 2``.
    In a box or periodic box it is the x-z map of all particles (averaged
    over y). On an open floor the radial profile is the fraction in
    cylindrical shells around the heap axis (distance in the x-y plane, all
    heights), and the flank profile the same for the particles within
    ``layer`` below the azimuthally averaged surface h(r)
    (:class:`~btr.analysis.HeapShape`). The stripes of a 3D heap (cones
    parallel to its surface) show in the section as stripes parallel to the
    flanks; :attr:`stripes` and :attr:`stratification` analyse the section
    map as in 2D.

    Args:
        cell: cell size of the map and the bin width of the profiles
            (default: two largest diameters).
        threshold: radius below which a particle is small (default: the
            midpoint of the smallest and largest radius).
        region: ``(x0, x1, y0, y1)`` in which stripes are analysed (default:
            the whole packing); 3D: ``(x0, x1, z0, z1)`` in the x-z plane.
        layer: depth below the surface of the flank profile (default: ten
            largest diameters).
        shuffles: random relabellings of the sizes that give the stripe
            contrast of an unstratified packing with the same positions.
        axis: 3D on an open floor: ``(x, y)`` of the heap axis (default: the
            median centre of the particles, as :class:`HeapShape`); ignored
            otherwise.
        slab: 3D on an open floor: thickness (along y) of the vertical slab
            around the axis that makes the section map (default: two largest
            diameters); ignored otherwise.
    """

    _config = ("cell", "threshold", "region", "layer", "shuffles", "axis", "slab")

    def __init__(self, cell=None, threshold=None, region=None, layer=None, shuffles=5,
                 axis=None, slab=None):
        self.cell = cell
        self.threshold = threshold
        self.region = region
        self.layer = layer
        self.shuffles = shuffles
        self.axis = None if axis is None else (float(axis[0]), float(axis[1]))
        self.slab = None if slab is None else positive_finite(slab, "slab thickness")

    def _compute(self, packing):
        """Compute the map, the profiles and the stripe analysis."""
        if packing.dim == 3:
            return self._compute_3d(packing)
        if packing.dim != 2:
            raise ConfigurationError("Segregation handles 2D and 3D packings")
        radii = packing.radii
        if radii.min() == radii.max():
            raise ConfigurationError("segregation needs particles of different sizes")
        is_small = small_mask(radii, self.threshold)
        x = packing.positions[:, 0]
        y = packing.positions[:, 1]
        weight = np.pi * radii ** 2
        cell = self.cell or 4.0 * float(radii.max())
        x0, x1, y0, y1 = self.region or (float(x.min()), float(x.max()) + 1e-9,
                                         0.0, float(y.max()) + 1e-9)
        x_edges = np.arange(x0, x1 + cell, cell)
        y_edges = np.arange(y0, y1 + cell, cell)
        field = _fraction_field(x, y, weight, is_small, x_edges, y_edges)
        self._field = (x_edges, y_edges, field)
        self._null_anisotropy = self._null(x, y, weight, is_small, x_edges, y_edges, cell)
        self._small_fraction = float(weight[is_small].sum() / weight.sum())
        # a heap needs an unbounded floor; bounded containers have no heap axis
        centre = None if packing.container.bounded else float(np.median(x))
        if centre is not None:
            distance = np.abs(x - centre)
            edges = np.arange(0.0, distance.max() + cell, cell)
            self._radial = _binned_fraction(distance, weight, is_small, edges)
        else:
            self._radial = None
        self._stripes = stripe_analysis(field, cell)
        self._flank = self._flank_profile(packing, is_small, weight) if centre is not None \
            else None
        self._heap_axis = None
        self._used_slab = None
        self._dim = 2
        return self

    def _null(self, x, y, weight, is_small, x_edges, y_edges, cell, in_map=None):
        """Mean anisotropy of the map with the sizes shuffled among the positions.

        ``is_small`` labels all particles and is permuted among all of them;
        ``x``, ``y``, ``weight`` are those of the particles in the map, which
        ``in_map`` selects (default: all)."""
        rng = np.random.default_rng(0)
        null = []
        for _ in range(self.shuffles):
            shuffled = rng.permutation(is_small)
            if in_map is not None:
                shuffled = shuffled[in_map]
            null.append(stripe_analysis(
                _fraction_field(x, y, weight, shuffled, x_edges, y_edges), cell)["anisotropy"])
        return float(np.mean(null)) if null else float("nan")

    def _flank_profile(self, packing, is_small, weight):
        from .surface import SurfaceHeight

        radii = packing.radii
        x = packing.positions[:, 0]
        y = packing.positions[:, 1]
        layer = self.layer or 20.0 * float(radii.max())
        profile = SurfaceHeight().compute(packing)
        surface = np.interp(x, profile.x[np.isfinite(profile.heights)],
                            profile.heights[np.isfinite(profile.heights)])
        near = (surface - (y + radii)) <= layer
        apex = float(profile.x[np.nanargmax(profile.heights)])
        distance = np.abs(x - apex)
        step = self.cell or 4.0 * float(radii.max())
        edges = np.arange(0.0, distance.max() + step, step)
        return _binned_fraction(distance[near], weight[near], is_small[near], edges)

    def _compute_3d(self, packing):
        from .heap_shape import HeapShape

        radii = packing.radii
        if radii.min() == radii.max():
            raise ConfigurationError("segregation needs particles of different sizes")
        rmax = float(radii.max())
        is_small = small_mask(radii, self.threshold)
        x, y, z = packing.positions.T
        weight = (4.0 * np.pi / 3.0) * radii ** 3
        cell = self.cell or 4.0 * rmax
        heap = not packing.container.bounded
        if heap:
            axis = self.axis or (float(np.median(x)), float(np.median(y)))
            slab = self.slab or 4.0 * rmax
            in_map = np.abs(y - axis[1]) <= 0.5 * slab
            if not in_map.any():
                raise ConfigurationError(f"no particle centre within {slab / 2:g} of "
                                         f"y = {axis[1]:g} (the section through the axis)")
        else:
            axis = slab = None
            in_map = np.ones(packing.n, dtype=bool)
        xs, zs, ws = x[in_map], z[in_map], weight[in_map]
        x0, x1, z0, z1 = self.region or (float(xs.min()), float(xs.max()) + 1e-9,
                                         0.0, float(zs.max()) + 1e-9)
        x_edges = np.arange(x0, x1 + cell, cell)
        z_edges = np.arange(z0, z1 + cell, cell)
        field = _fraction_field(xs, zs, ws, is_small[in_map], x_edges, z_edges)
        self._field = (x_edges, z_edges, field)
        self._null_anisotropy = self._null(xs, zs, ws, is_small, x_edges, z_edges, cell,
                                           in_map)
        self._small_fraction = float(weight[is_small].sum() / weight.sum())
        self._stripes = stripe_analysis(field, cell)
        if heap:
            distance = np.hypot(x - axis[0], y - axis[1])
            edges = np.arange(0.0, distance.max() + cell, cell)
            self._radial = _binned_fraction(distance, weight, is_small, edges)
            # the flank: within ``layer`` below the azimuthally averaged surface h(r)
            ring_r, ring_h = HeapShape(axis=axis).compute(packing).profile
            surface = np.interp(distance, ring_r, ring_h)
            near = (surface - (z + radii)) <= (self.layer or 20.0 * rmax)
            self._flank = _binned_fraction(distance[near], weight[near], is_small[near], edges)
        else:
            self._radial = self._flank = None
        self._heap_axis = axis
        self._used_slab = slab
        self._dim = 3
        return self

    @result
    def small_fraction(self):
        """Area (3D: volume) fraction of small particles in the whole packing."""
        return self._small_fraction

    @result
    def field(self):
        """(x edges, y edges, fraction per cell ``(nx, ny)``); 3D: (x edges,
        z edges, fraction per cell ``(nx, nz)``) in the vertical x-z plane
        (the section through the axis on an open floor, all of y in a box)."""
        return self._field

    @result
    def radial_profile(self):
        """(distance from the heap axis, small fraction) or None for boxes.
        3D: distance in the x-y plane from the axis, cylindrical shells of
        width ``cell`` over the whole height of the heap."""
        return self._radial

    @result
    def flank_profile(self):
        """(horizontal distance from the apex, small fraction within ``layer``
        of the surface), or None for boxes. 3D: distance in the x-y plane
        from the heap axis, within ``layer`` below the azimuthally averaged
        surface h(r)."""
        return self._flank

    @result
    def heap_axis(self):
        """3D on an open floor: ``(x, y)`` of the heap axis used; else None."""
        return self._heap_axis

    @result
    def used_slab(self):
        """3D on an open floor: thickness of the slab of the section map; else None."""
        return self._used_slab

    @result
    def stripes(self):
        """Stripe orientation, spacing and contrast (see :func:`stripe_analysis`;
        3D: in the x-z plane, orientation from +x)."""
        return dict(self._stripes)

    @result
    def stratification(self):
        """The stripes, with ``null_anisotropy`` (same positions, sizes
        shuffled) and ``significance`` = anisotropy / null_anisotropy (about 1
        without stratification)."""
        out = dict(self._stripes)
        out["null_anisotropy"] = self._null_anisotropy
        out["significance"] = out["anisotropy"] / self._null_anisotropy
        return out

    def plot(self, ax=None):
        """Draw the fraction map (3D: in the x-z plane); returns the Axes."""
        self._require("plot")
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        x_edges, y_edges, field = self._field
        image = ax.pcolormesh(x_edges, y_edges, field.T, cmap="viridis", vmin=0, vmax=1)
        if self._dim == 3:
            ax.figure.colorbar(image, ax=ax, label="volume fraction of small particles")
            ax.set_xlabel("x")
            ax.set_ylabel("height z")
            if self._heap_axis is not None:
                ax.set_title(f"section |y - {self._heap_axis[1]:.3g}| <= "
                             f"{0.5 * self._used_slab:.3g}", fontsize="small")
        else:
            ax.figure.colorbar(image, ax=ax, label="area fraction of small particles")
        ax.set_aspect("equal")
        return ax
