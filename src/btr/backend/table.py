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
HEIGHT = 6
ROW_LENGTH = 7

# boundary kinds
PLANE = 0
CYLINDER = 1

# A PLANE row: the plane c[AXIS] = OFFSET, inside where SIDE * (c[AXIS] -
# OFFSET) >= 0. A CYLINDER row (the drum wall): the circle (2D) or the
# cylinder with a horizontal axis (3D, AXIS = 1: along y) of radius SIZE
# whose axis passes through x = OFFSET at height HEIGHT; inside (SIDE = -1)
# a particle of radius r keeps its centre within SIZE - r of the axis.
