"""State of the 3D kernel between calls: the hashed cell grid of all spheres.

The kernel :func:`btr.backend.deposit3d.deposit` stops with a status when its
candidate buffer is too small; :class:`Engine3D` doubles it and calls again.
Because the kernel's random draws are counter-based, such restarts do not
change the result.
"""
import numpy as np

from ..backend import codes, deposit3d
from ..backend.paths import PathBuffer
from ..backend.spatial3d import Grid, grid_build
from ..errors import DepositionError
from .paths import PathRecorder
from .status import raise_for_status

_INITIAL_BUFFER = 512
# cell side in units of the largest radius: contacts of a sphere lie in the
# 27 cells around its own
CELL_IN_RMAX = 2.0


#: no start heights: every sphere enters from above
_NO_START_HEIGHTS = np.empty(0)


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
        xyzr: ``(N, 4)`` float64 rows ``(x, y, z, r)`` of the fixed spheres to
            use (rows below ``n_fixed`` are set here; the cluster driver shares
            its grid's), or None: a new array.
    """

    def __init__(self, container, positions, radii, supports, n_fixed, rmax, seed, xyzr=None):
        self.container = container
        self.positions = positions
        self.radii = radii
        self.supports = supports
        periods = container.kernel_periods(3)
        self.bounds = deposit3d.Bounds(container.kernel_table(3), float(periods[0]),
                                       float(periods[1]))
        self.rmax = float(rmax)
        self.seed = np.uint64(seed)
        side = CELL_IN_RMAX * self.rmax
        cell = np.full(3, side)
        # a periodic axis has a whole number of cells per period
        cells_per_period = [0, 0]
        for axis, period in enumerate(periods):
            if period > 0:
                cells_per_period[axis] = max(1, int(period // side))
                cell[axis] = period / cells_per_period[axis]
        total = radii.shape[0]
        self.grid = Grid(np.full(_table_size(total), -1, dtype=np.int32),
                         np.full((total, 2), -1, dtype=np.int32),
                         np.full(_table_size(total), -1, dtype=np.int32), cell,
                         cells_per_period[0], cells_per_period[1])
        self.counters = np.zeros(3, dtype=np.int64)
        if xyzr is None:
            xyzr = np.empty((total, 4))
        xyzr[:n_fixed, :3] = positions[:n_fixed]
        xyzr[:n_fixed, 3] = radii[:n_fixed]
        self.spheres = deposit3d.Spheres(positions, radii, supports, xyzr)
        self.buffer_capacity = _INITIAL_BUFFER
        grid = self.grid
        grid_build(self.positions, n_fixed, grid.head, grid.links, grid.top, grid.cell,
                   grid.ncx, grid.ncy)
        self.n_fixed = n_fixed
        self.record_paths(0)

    def run(self, insert_xy, first_new, stop, max_events, insert_z=None):
        """Deposit spheres ``n_fixed .. stop-1``; ``insert_xy[n - first_new]``
        is where sphere ``n`` enters, from above or, with ``insert_z`` (K,
        float64), from the height ``insert_z[n - first_new]``: a start that
        overlaps fixed spheres is raised on its vertical to the first clear
        height, one above the top of a drum enters there
        (:func:`btr.backend.deposit3d.trace`)."""
        insert_z = _NO_START_HEIGHTS if insert_z is None else insert_z
        scratch = deposit3d.scratch_arrays(self.buffer_capacity)
        while self.n_fixed < stop:
            status, particle, extra = deposit3d.deposit(
                self.spheres, self.grid, self.bounds, insert_xy, insert_z, first_new,
                self.n_fixed, stop, self.rmax, self.seed, max_events, self.counters, scratch,
                PathBuffer(self.path_xyz, self.path_info, self.path_count))
            self.n_fixed = particle
            if status == codes.OK:
                return
            self._forget_unfinished_path()  # the sphere starts again, or the run stops
            if status == codes.BUFFER_FULL:
                self.buffer_capacity *= 2
                scratch = deposit3d.scratch_arrays(self.buffer_capacity)
            elif status == codes.OVERLAP and extra <= -2:
                x, y = insert_xy[particle - first_new]
                raise DepositionError(
                    f"particle {particle} cannot enter the drum at x = {x:g}, y = {y:g}: the "
                    f"drum is full there (particle {-2 - extra} reaches the top of the drum)")
            else:
                raise_for_status(status, particle, extra, max_events)

    @property
    def events(self):
        """Total number of events (falls and rolls) so far."""
        return int(self.counters[0])
