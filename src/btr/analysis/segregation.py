"""Size segregation and stratification of mixtures (the paper's Sec. 4)."""
import math

import numpy as np

from ..errors import ConfigurationError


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


class Segregation:
    """Local fraction of small particles: a map, radial and flank profiles,
    and the stripes of stratification.

    Fractions are by area (each particle weighted by its area, binned by
    its centre).

    Args:
        cell: cell size of the map (default: two largest diameters).
        threshold: radius below which a particle is small (default: the
            midpoint of the smallest and largest radius).
        region: ``(x0, x1, y0, y1)`` in which stripes are analysed (default:
            the whole packing).
        layer: depth below the surface of the flank profile (default: ten
            largest diameters).
        shuffles: random relabellings of the sizes that give the stripe
            contrast of an unstratified packing with the same positions.
    """

    def __init__(self, cell=None, threshold=None, region=None, layer=None, shuffles=5):
        self.cell = cell
        self.threshold = threshold
        self.region = region
        self.layer = layer
        self.shuffles = shuffles

    def compute(self, packing):
        """Compute the map, the profiles and the stripe analysis; returns self."""
        if packing.dim != 2:
            raise ConfigurationError("Segregation handles 2D packings")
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
        # the same analysis with the sizes shuffled among the positions
        rng = np.random.default_rng(0)
        null = []
        for _ in range(self.shuffles):
            shuffled = rng.permutation(is_small)
            null.append(stripe_analysis(
                _fraction_field(x, y, weight, shuffled, x_edges, y_edges), cell)["anisotropy"])
        self._null_anisotropy = float(np.mean(null)) if null else float("nan")
        self._small_fraction = float(weight[is_small].sum() / weight.sum())
        centre = float(np.median(x)) if packing.container.kind == "open" else None
        if centre is not None:
            distance = np.abs(x - centre)
            edges = np.arange(0.0, distance.max() + cell, cell)
            total, _ = np.histogram(distance, edges, weights=weight)
            small, _ = np.histogram(distance[is_small], edges, weights=weight[is_small])
            with np.errstate(invalid="ignore", divide="ignore"):
                self._radial = (0.5 * (edges[:-1] + edges[1:]),
                                np.where(total > 0, small / total, np.nan))
        else:
            self._radial = None
        self._stripes = stripe_analysis(field, cell)
        self._flank = self._flank_profile(packing, is_small, weight) if centre is not None \
            else None
        return self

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
        total, _ = np.histogram(distance[near], edges, weights=weight[near])
        small, _ = np.histogram(distance[near & is_small], edges,
                                weights=weight[near & is_small])
        with np.errstate(invalid="ignore", divide="ignore"):
            return 0.5 * (edges[:-1] + edges[1:]), np.where(total > 0, small / total, np.nan)

    @property
    def small_fraction(self):
        """Area fraction of small particles in the whole packing."""
        return self._small_fraction

    @property
    def field(self):
        """(x edges, y edges, fraction per cell ``(nx, ny)``)."""
        return self._field

    @property
    def radial_profile(self):
        """(distance from the heap axis, small fraction) or None for boxes."""
        return self._radial

    @property
    def flank_profile(self):
        """(horizontal distance from the apex, small fraction within ``layer``
        of the surface), or None for boxes."""
        return self._flank

    @property
    def stripes(self):
        """Stripe orientation, spacing and contrast (see :func:`stripe_analysis`)."""
        return dict(self._stripes)

    @property
    def stratification(self):
        """The stripes, with ``null_anisotropy`` (same positions, sizes
        shuffled) and ``significance`` = anisotropy / null_anisotropy (about 1
        without stratification)."""
        out = dict(self._stripes)
        out["null_anisotropy"] = self._null_anisotropy
        out["significance"] = out["anisotropy"] / self._null_anisotropy
        return out

    def plot(self, ax=None):
        """Draw the fraction map; returns the Axes."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        x_edges, y_edges, field = self._field
        image = ax.pcolormesh(x_edges, y_edges, field.T, cmap="viridis", vmin=0, vmax=1)
        ax.figure.colorbar(image, ax=ax, label="area fraction of small particles")
        ax.set_aspect("equal")
        return ax
