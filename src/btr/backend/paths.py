"""Appending to the recorded paths, for both kernels (see
:mod:`btr.engine.paths` for the arrays)."""
from collections import namedtuple

from .jit import jit_borrowed

#: the recorded paths as the kernels get them: points ``xyz`` (K, d),
#: ``info`` (K, d + 1) int64 and ``count`` (3,) int64 (see
#: :mod:`btr.engine.paths`); recording is on when ``xyz`` has rows
PathBuffer = namedtuple("PathBuffer", "xyz info count")


@jit_borrowed
def record_path(path_xyz, path_info, path_count, particle, kind, partner_a, partner_b,
                x, y, z):
    """Append one entry: the point to ``path_xyz`` (K, d) and ``(particle,
    kind, partner_a, partner_b)`` to ``path_info`` (K, d + 1); in 2D (d = 2)
    ``z`` and ``partner_b`` are not stored. At capacity nothing is written
    and ``path_count[1]`` flags the overflow.

    A function of its own, not inlined: the kernels call it only when they
    record, so it costs their event loops nothing otherwise.
    """
    k = path_count[0]
    if k < path_xyz.shape[0]:
        path_xyz[k, 0] = x
        path_xyz[k, 1] = y
        path_info[k, 0] = particle
        path_info[k, 1] = kind
        path_info[k, 2] = partner_a
        if path_xyz.shape[1] == 3:
            path_xyz[k, 2] = z
            path_info[k, 3] = partner_b
        path_count[0] = k + 1
    else:
        path_count[1] = 1  # overflow
