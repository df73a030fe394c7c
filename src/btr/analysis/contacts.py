"""Contact network: from geometry, and from the supports the engine recorded."""
import numpy as np

from ..neighbors import contact_pairs
from ._base import Analysis, result
from .windows import bulk_window


def boundary_contacts(packing, tol=1e-7):
    """Contacts of particles with the boundaries of the container (the floor,
    walls).

    A particle touches a boundary when its gap to the boundary (a plane, or
    a drum's wall) is at most ``tol`` times its radius.

    Returns:
        ``(particle, marker, gap, normal)``: ``(M,)`` particle indices,
        ``(M,)`` support markers of :mod:`btr.backend.codes` (floor, walls),
        ``(M,)`` centre-to-boundary distances and ``(M, d)`` unit vectors from
        the centre towards the boundary, in the order of
        ``container.boundaries(dim)`` (the floor first).
    """
    positions = packing.positions
    radii = packing.radii
    dim = packing.dim
    found = []
    for boundary in packing.container.for_dim(dim).boundaries(dim):
        gap = np.abs(boundary.distance(positions))
        touching = np.flatnonzero(np.abs(gap - radii) <= tol * radii)
        # from the centre towards the boundary: against the normal into the container
        normal = -np.array(boundary.normal_at(positions[touching]), dtype=float)
        found.append((touching, np.full(touching.size, boundary.marker), gap[touching],
                      normal))
    return tuple(np.concatenate(parts) for parts in zip(*found))


class Contacts(Analysis):
    """Contacts per particle (disks in 2D, spheres in 3D).

    Boundary contacts are those with the container's boundaries (the floor
    and any walls, :meth:`~btr.containers.Container.boundaries`).

    Args:
        tol: relative gap tolerance for a geometric contact.
        window: ``(x0, x1, y0, y1)`` of the bulk (3D: ``(x0, x1, y0, y1, z0,
            z1)``); default :func:`bulk_window`. Bulk particles are those
            whose centre lies in the window.
    """

    _config = ("tol", "window")

    def __init__(self, tol=1e-7, window=None):
        self.tol = tol
        self.window = window

    def _compute(self, packing):
        """Count contacts (particles, floor, walls)."""
        positions = packing.positions
        radii = packing.radii
        n = packing.n
        i, j, _, _, _ = contact_pairs(positions, radii, packing.container, self.tol)
        self._pairs = np.stack([i, j], axis=1)
        counts = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
        boundary = np.bincount(boundary_contacts(packing, self.tol)[0], minlength=n)
        self._counts = counts
        self._with_boundaries = counts + boundary
        supports = packing.supports
        links = supports[supports >= 0]
        owners = np.repeat(np.arange(n), supports.shape[1]).reshape(supports.shape)[supports >= 0]
        self._support_degree = np.bincount(links, minlength=n) + np.bincount(owners, minlength=n)
        window = self.window if self.window is not None else bulk_window(packing)
        self._used_window = window
        if window is None:
            self._bulk = np.zeros(n, dtype=bool)
        else:
            # window: (lo, hi) per axis, vertical last; centres inside count
            self._bulk = np.ones(n, dtype=bool)
            for axis in range(packing.dim):
                lo, hi = window[2 * axis], window[2 * axis + 1]
                self._bulk &= (positions[:, axis] >= lo) & (positions[:, axis] <= hi)

    @result
    def pairs(self):
        """Geometric contact pairs ``(M, 2)``."""
        return self._pairs

    @result
    def counts(self):
        """Particle-particle contacts of each particle ``(N,)``."""
        return self._counts

    @result
    def counts_with_boundaries(self):
        """Contacts including the floor and walls ``(N,)``."""
        return self._with_boundaries

    @result
    def mean(self):
        """Mean particle-particle contacts over all particles."""
        return float(self._counts.mean()) if self._counts.size else float("nan")

    @result
    def mean_bulk(self):
        """Mean contacts of the particles centred in the bulk window (NaN if none)."""
        if not self._bulk.any():
            return float("nan")
        return float(self._with_boundaries[self._bulk].mean())

    @result
    def mean_support_links_bulk(self):
        """Mean degree in the recorded support network, bulk particles."""
        if not self._bulk.any():
            return float("nan")
        return float(self._support_degree[self._bulk].mean())

    @result
    def distribution(self):
        """Fraction of particles with k contacts, k = 0, 1, ... ``(K,)``."""
        return np.bincount(self._with_boundaries) / max(1, self._with_boundaries.size)

    def plot(self, ax=None):
        """Bar chart of the coordination distribution; returns the Axes."""
        self._require("plot")
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure().subplots()
        dist = self.distribution
        ax.bar(np.arange(dist.size), dist)
        ax.set_xlabel("contacts per particle")
        ax.set_ylabel("fraction of particles")
        return ax
