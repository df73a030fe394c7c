"""The layout of the boundary table (no Numba here: the containers module
imports it, and ``import btr.containers`` should stay light). The kernels'
helpers that read the table are in :mod:`btr.backend.boundaries`."""

# row layout
TYPE = 0
MARKER = 1
AXIS = 2
SIDE = 3
OFFSET = 4
SIZE = 5
ROW_LENGTH = 6

# boundary kinds
PLANE = 0
