"""State of the 3D kernel between calls: the hashed cell grid of all spheres.

The kernel :func:`btr.backend.deposit3d.deposit` stops with a status when its
candidate buffer is too small; :class:`Engine3D` doubles it and calls again.
Because the kernel's random draws are counter-based, such restarts do not
change the result.
"""
import numpy as np

from ..backend import codes, deposit3d
from ..backend.spatial3d import grid_build
from .paths import PathRecorder
from .status import raise_for_status

_INITIAL_BUFFER = 512
# cell side in units of the largest radius: contacts of a sphere lie in the
# 27 cells around its own
CELL_IN_RMAX = 2.0


def _table_size(count):
    """A power of two at least twice ``count`` (and at least 1024)."""
    return 1 << max(int(2 * count - 1).bit_length(), 10)


class Engine3D(PathRecorder):
    """Drive the 3D kernel over arrays owned by the caller.

    Args:
        container: a :class:`~btr.containers.Container` (with a depth if bounded).
        positions: ``(N, 3)`` array (modified in place).
        radii: ``(N,)`` radii of all spheres, existing and new.
        supports: ``(N, 3)`` int64 array (modified in place).
        n_fixed: spheres ``0 .. n_fixed-1`` are already in place.
        rmax: largest radius of all spheres.
        seed: engine seed (uint64) for tie-breaking.
    """

    def __init__(self, container, positions, radii, supports, n_fixed, rmax, seed):
        self.container = container
        self.positions = positions
        self.radii = radii
        self.supports = supports
        self.kind = (codes.PERIODIC if container.periodic else
                     codes.BOX if container.walls(3) else codes.OPEN)  # until the table lands
        self.width = float(container.width) if container.width is not None else 0.0
        self.depth = float(container.depth) if container.depth is not None else 0.0
        self.rmax = float(rmax)
        self.seed = np.uint64(seed)
        side = CELL_IN_RMAX * self.rmax
        self.cell = np.full(3, side)
        self.ncx = self.ncy = 0
        if self.kind == codes.PERIODIC:
            self.ncx = max(1, int(self.width // side))
            self.ncy = max(1, int(self.depth // side))
            self.cell[0] = self.width / self.ncx
            self.cell[1] = self.depth / self.ncy
        total = radii.shape[0]
        self.head = np.full(_table_size(total), -1, dtype=np.int32)
        self.top = np.full(_table_size(total), -1, dtype=np.int32)
        self.links = np.full((total, 2), -1, dtype=np.int32)
        self.counters = np.zeros(3, dtype=np.int64)
        self.xyzr = np.empty((total, 4))
        self.xyzr[:n_fixed, :3] = positions[:n_fixed]
        self.xyzr[:n_fixed, 3] = radii[:n_fixed]
        self.buffer_capacity = _INITIAL_BUFFER
        grid_build(self.positions, n_fixed, self.head, self.links, self.top, self.cell,
                   self.ncx, self.ncy)
        self.n_fixed = n_fixed
        self.record_paths(0)

    def run(self, insert_xy, first_new, stop, max_events):
        """Deposit spheres ``n_fixed .. stop-1``; ``insert_xy[n - first_new]``
        is where sphere ``n`` enters."""
        scratch = deposit3d.scratch_arrays(self.buffer_capacity)
        while self.n_fixed < stop:
            status, particle, extra = deposit3d.deposit(
                self.positions, self.radii, self.supports, self.xyzr, insert_xy, first_new,
                self.n_fixed, stop, self.head, self.links, self.top, self.cell,
                self.ncx, self.ncy, self.kind, self.width, self.depth, self.rmax,
                self.seed, max_events, self.counters, *scratch,
                self.path_xyz, self.path_info, self.path_count)
            self.n_fixed = particle
            if status == codes.OK:
                return
            self._forget_unfinished_path()  # the sphere starts again, or the run stops
            if status == codes.BUFFER_FULL:
                self.buffer_capacity *= 2
                scratch = deposit3d.scratch_arrays(self.buffer_capacity)
            else:
                raise_for_status(status, particle, extra, max_events)

    @property
    def events(self):
        """Total number of events (falls and rolls) so far."""
        return int(self.counters[0])
