"""Hand-built 3D packings shared by the 3D analysis and validation tests."""
import math

import numpy as np

from btr.packing import Packing


def packing(positions, radii, container):
    """A 3D Packing with no recorded supports."""
    positions = np.asarray(positions, dtype=float)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), positions.shape[:1])
    n = positions.shape[0]
    return Packing(positions, radii, np.full((n, 3), -1), {"container": container.to_dict()})


def bottom_to_top(positions):
    """Positions in a deposition order: by height, then y, then x."""
    return positions[np.lexsort((positions[:, 0], positions[:, 1], positions[:, 2]))]


def simple_cubic(nx, ny, nz, radius=1.0, offset=None):
    """Touching spheres on a simple cubic lattice, the first layer on the
    floor; ``offset`` (x, y) of the first centre (default: radius, radius)."""
    ox, oy = (radius, radius) if offset is None else offset
    grid = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"),
                    -1).reshape(-1, 3)
    return bottom_to_top(2.0 * radius * grid + [ox, oy, radius])


def fcc(cells, radius=1.0, shift=(0.0, 0.0)):
    """Face-centred cubic, cube axes along x, y, z: every sphere above the
    floor layer rests in the pocket of four spheres below it. Returns
    (positions, lattice constant)."""
    a = 2.0 * math.sqrt(2.0) * radius
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    grid = np.stack(np.meshgrid(*(np.arange(c) for c in cells), indexing="ij"), -1)
    positions = ((grid.reshape(-1, 1, 3) + basis) * a).reshape(-1, 3)
    positions += [shift[0], shift[1], radius]
    return bottom_to_top(positions), a


def random_unit_spheres(count, low, high, seed):
    """Centres of ``count`` non-overlapping unit spheres drawn uniformly in
    the box [low, high] (3 corners each) by rejection, in drawing order."""
    rng = np.random.default_rng(seed)
    kept = []
    while len(kept) < count:
        q = rng.uniform(low, high)
        if all(np.linalg.norm(q - k) > 2.0 for k in kept):
            kept.append(q)
    return np.array(kept)
