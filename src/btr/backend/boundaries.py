"""The container's boundaries as the kernels see them: a table of numbers.

:meth:`btr.containers.Container.kernel_table` writes one row per boundary
(float64, shape (K, ROW_LENGTH), the floor first); the kernels loop over the
rows and branch on the row's ``TYPE`` only. The periods travel beside it as
a (2,) array (x, y; 0 for an axis that is not periodic).

Columns of a row:

* ``TYPE``: the kind of boundary, :data:`PLANE` for now;
* ``MARKER``: the support marker of :mod:`btr.backend.codes` (exact in
  float64);
* ``AXIS``, ``SIDE``, ``OFFSET``: a plane normal to coordinate ``AXIS`` at
  ``OFFSET``, the inside where ``SIDE * (c[AXIS] - OFFSET) >= 0``;
* ``SIZE``: reserved for curved boundaries (a circle's or cylinder's radius).

A new kind of boundary is a new ``TYPE`` code here and a branch in the
helpers below (where a particle of radius R touches it, and the normal).
"""
from .jit import jit_inline
from .table import AXIS, MARKER, OFFSET, PLANE, ROW_LENGTH, SIDE, SIZE, TYPE  # noqa: F401


@jit_inline
def plane_of(table, row, radius):
    """Where a particle of ``radius`` touches the plane of ``row``:
    ``(axis, coordinate, side)``, the centre's coordinate on ``axis`` and the
    sign of the plane's normal (into the container)."""
    side = table[row, SIDE]
    return int(table[row, AXIS]), table[row, OFFSET] + side * radius, side
