"""Area fraction of disks (2D) or volume fraction of spheres (3D) in a
window and along the height."""
import itertools

import numpy as np

from ._base import Analysis, result
from .geometry import disk_rectangle_area, sphere_box_volume, sphere_slab_volume
from .windows import bulk_window


def _with_periodic_images(packing):
    """The particles and their periodic images (edges and, in 3D, corners)
    that reach into the cell of every periodic horizontal axis.

    Returns:
        ``(positions (M, d), radii (M,))``, the particles themselves first;
        the packing's own arrays when no axis is periodic.
    """
    positions = np.asarray(packing.positions, dtype=float)
    radii = np.asarray(packing.radii, dtype=float)
    periods = packing.container.for_dim(packing.dim).periods(packing.dim)
    if not np.any(periods > 0):
        return positions, radii
    everyone = np.ones(radii.size, dtype=bool)
    # per horizontal axis: which particles need a copy shifted by 0, +1, -1 periods
    shifts = []
    for axis, period in enumerate(periods):
        coordinate = positions[:, axis]
        if period > 0:
            shifts.append({0: everyone, 1: coordinate < radii, -1: coordinate > period - radii})
        else:
            shifts.append({0: everyone})
    out_positions, out_radii = [], []
    for combination in itertools.product(*(axis_shifts.items() for axis_shifts in shifts)):
        mask = everyone.copy()
        for _, axis_mask in combination:
            mask &= axis_mask
        image = positions[mask].copy()
        for axis, (shift, _) in enumerate(combination):
            if shift:
                image[:, axis] += shift * periods[axis]
        out_positions.append(image)
        out_radii.append(radii[mask])
    return np.concatenate(out_positions), np.concatenate(out_radii)


#: disks per chunk of :func:`_disk_areas` (memory: the temporaries of the
#: exact areas, about twenty numbers a disk, are those of one chunk)
_CHUNK = 1 << 16


def _disk_areas(positions, radii, x0, x1, y0, y1):
    """:func:`~btr.analysis.geometry.disk_rectangle_area` of every disk,
    computed chunk by chunk into one ``(N,)`` array: the same values (the
    same element-wise operations), so that their sum is the same to the
    last bit, with the temporaries of a chunk instead of the whole packing."""
    areas = np.empty(radii.shape[0])
    for start in range(0, radii.shape[0], _CHUNK):
        part = slice(start, start + _CHUNK)
        areas[part] = disk_rectangle_area(positions[part], radii[part], x0, x1, y0, y1)
    return areas


def window_fraction(packing, window):
    """The fraction of :class:`PackingFraction` in ``window`` alone, without
    its height profile (what a per-cycle record needs: no sorted copy of the
    heights). The same number to the last bit.

    Args:
        packing: a :class:`~btr.packing.Packing`.
        window: ``(x0, x1, y0, y1)`` (3D: ``(x0, x1, y0, y1, z0, z1)``).

    Returns:
        float: the area (volume) fraction of the particles in the window.

    Example:
        >>> import btr
        >>> from btr.analysis.packing_fraction import window_fraction
        >>> packing = btr.Simulation(btr.Box(20.0), seed=1).deposit(200).packing
        >>> window = (2.0, 18.0, 2.0, 10.0)
        >>> window_fraction(packing, window) == PackingFraction(window).compute(packing).fraction
        True
    """
    if packing.dim == 3:
        return _window_fraction_3d(packing, window)
    positions, radii = _with_periodic_images(packing)
    x0, x1, y0, y1 = window
    area = _disk_areas(positions, radii, x0, x1, y0, y1).sum()
    return float(area / ((x1 - x0) * (y1 - y0)))


def _window_fraction_3d(packing, window):
    """:func:`window_fraction` in 3D: the window's fraction of
    :meth:`PackingFraction._compute_3d` (the spheres that can reach the
    window's height range, in the same order), their volumes computed chunk
    by chunk into one array (the same element-wise operations, so the same
    sum to the last bit), without the profile: a 3D powder cycle's record
    held the temporaries of the volumes of nearly all spheres at once."""
    lateral = tuple(float(v) for v in window[:4])
    z0, z1 = float(window[4]), float(window[5])
    periodic_section = _full_periodic_section(packing, lateral)
    if periodic_section:
        positions = np.asarray(packing.positions, dtype=float)
        radii = np.asarray(packing.radii, dtype=float)
    else:
        positions, radii = _with_periodic_images(packing)
    x0, x1, y0, y1 = lateral
    section = (x1 - x0) * (y1 - y0)
    order = np.argsort(positions[:, 2], kind="stable")
    heights = positions[order, 2]
    largest = float(radii.max())
    first, last = np.searchsorted(heights, [z0 - largest, z1 + largest])
    del heights
    near = order[first:last]
    volumes = np.empty(near.size)
    for start in range(0, near.size, _CHUNK):
        rows = near[start:start + _CHUNK]
        if periodic_section:
            volumes[start:start + rows.size] = sphere_slab_volume(positions[rows, 2],
                                                                  radii[rows], z0, z1)
        else:
            volumes[start:start + rows.size] = sphere_box_volume(positions[rows], radii[rows],
                                                                 *lateral, z0, z1)
    return float(volumes.sum() / (section * (z1 - z0)))


def _lateral_cell(container, dim):
    """``(x0, x1)`` (3D: ``(x0, x1, y0, y1)``) of the container's horizontal
    extent, or None for an unbounded container."""
    extent = container.for_dim(dim).lateral_extent(dim)
    if extent is None:
        return None
    return tuple(float(bound) for axis_range in extent for bound in axis_range)


def _full_periodic_section(packing, lateral):
    """True when ``lateral`` = (x0, x1, y0, y1) is the whole cell of a
    container periodic in both horizontal axes."""
    container = packing.container.for_dim(3)
    if not np.all(container.periods(3) > 0):
        return False
    cell = _lateral_cell(container, 3)
    return all(abs(a - b) <= 1e-12 * max(1.0, abs(b)) for a, b in zip(lateral, cell))


class PackingFraction(Analysis):
    """Fraction of a window covered by the particles: the area fraction of
    disks in 2D (exact disk-rectangle areas), the volume fraction of spheres
    in 3D; periodic images included.

    3D: when the window spans the whole cross-section of a periodic box the
    exact slab volumes of the spheres are summed (spherical caps); otherwise
    each sphere's volume inside the window is the z integral of exact disk-
    rectangle areas (:func:`~btr.analysis.geometry.sphere_box_volume`,
    accurate to far better than 1e-6 of a packing fraction; exact for
    spheres not cut by the window's vertical sides).

    Args:
        window: ``(x0, x1, y0, y1)`` in 2D, ``(x0, x1, y0, y1, z0, z1)`` in
            3D; default :func:`bulk_window`.
        slab: thickness of the horizontal slabs of the height profile
            (default: one largest diameter).
    """

    _config = ("window", "slab")

    def __init__(self, window=None, slab=None):
        self.window = window
        self.slab = slab

    def _compute(self, packing):
        """Fraction in the window and the profile over the window's width
        (3D: its cross-section)."""
        self._used_dim = packing.dim
        if packing.dim == 3:
            return self._compute_3d(packing)
        window = self.window if self.window is not None else bulk_window(packing)
        self._used_window = window
        positions, radii = _with_periodic_images(packing)
        if window is None:
            self._fraction = float("nan")
        else:
            x0, x1, y0, y1 = window
            area = _disk_areas(positions, radii, x0, x1, y0, y1).sum()
            self._fraction = float(area / ((x1 - x0) * (y1 - y0)))
        slab = self.slab or 2.0 * float(packing.radii.max())
        top = float((packing.positions[:, -1] + packing.radii).max())
        edges = np.arange(0.0, top + slab, slab)
        cell = _lateral_cell(packing.container, 2)
        if window is not None:
            x0, x1 = window[0], window[1]
        elif cell is not None:
            x0, x1 = cell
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

    def _compute_3d(self, packing):
        window = self.window if self.window is not None else bulk_window(packing)
        self._used_window = window
        cell = _lateral_cell(packing.container, 3)
        if window is not None:
            lateral = tuple(float(v) for v in window[:4])
        elif cell is not None:
            lateral = cell
        else:
            lo = packing.positions[:, :2] - packing.radii[:, None]
            hi = packing.positions[:, :2] + packing.radii[:, None]
            lateral = (float(lo[:, 0].min()), float(hi[:, 0].max()),
                       float(lo[:, 1].min()), float(hi[:, 1].max()))
        if _full_periodic_section(packing, lateral):
            positions = np.asarray(packing.positions, dtype=float)
            radii = np.asarray(packing.radii, dtype=float)

            def volume(near, z0, z1):
                return sphere_slab_volume(positions[near, 2], radii[near], z0, z1).sum()
        else:
            positions, radii = _with_periodic_images(packing)

            def volume(near, z0, z1):
                return sphere_box_volume(positions[near], radii[near], *lateral, z0, z1).sum()
        x0, x1, y0, y1 = lateral
        section = (x1 - x0) * (y1 - y0)
        order = np.argsort(positions[:, 2], kind="stable")
        heights = positions[order, 2]
        largest = float(radii.max())

        def fraction(z0, z1):
            # spheres sorted by height: read only those that can reach the slab
            first, last = np.searchsorted(heights, [z0 - largest, z1 + largest])
            return volume(order[first:last], z0, z1) / (section * (z1 - z0))

        if window is None:
            self._fraction = float("nan")
        else:
            self._fraction = float(fraction(float(window[4]), float(window[5])))
        slab = self.slab or 2.0 * float(packing.radii.max())
        top = float((packing.positions[:, -1] + packing.radii).max())
        edges = np.arange(0.0, top + slab, slab)
        profile = np.array([fraction(edges[k], edges[k + 1]) for k in range(edges.size - 1)])
        self._profile = (0.5 * (edges[:-1] + edges[1:]), profile)
        return self

    @result
    def fraction(self):
        """Area (2D) or volume (3D) fraction in the window (NaN when there is
        no bulk window)."""
        return self._fraction

    @result
    def used_window(self):
        """The window actually used (``(x0, x1, y0, y1)``, 3D ``(x0, x1, y0,
        y1, z0, z1)``) or None."""
        return self._used_window

    @result
    def profile(self):
        """(slab centre heights, fraction per slab)."""
        return self._profile

    def plot(self, ax=None):
        """Draw the height profile; returns the Axes."""
        self._require("plot")
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        heights, values = self._profile
        ax.plot(values, heights)
        ax.set_xlabel("area fraction" if self._used_dim == 2 else "volume fraction")
        ax.set_ylabel("height")
        return ax
