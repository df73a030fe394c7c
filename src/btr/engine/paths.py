"""The recorded paths of new particles, shared by the 2D and 3D engines.

The kernels append one entry per event to arrays owned by the engine: the
position at the end of the event ``path_xyz[k]`` (d,) and ``path_info[k] =
(particle, kind, partners...)`` (d + 1,), with the ``PATH_*`` kinds of
:mod:`btr.backend.codes` (one partner in 2D, two supports in 3D, -1 where
there is none). ``path_count`` holds the number of entries, an overflow flag
and the number of entries before the particle being deposited (the kernels
set it when a particle starts, so that the engine can drop the entries of a
particle that is deposited again after the engine grew its tables or
buffers).

A particle's path has ``2 + events`` entries: where it enters, one per fall
or roll, and where it rests.
"""
import numpy as np

from ..errors import DepositionError


class PathRecorder:
    """Mixin of the engines: :meth:`record_paths` and :meth:`recorded_paths`.

    The engine must have ``positions`` (N, d).
    """

    def record_paths(self, capacity):
        """Record up to ``capacity`` path entries from now on (0: none)."""
        dim = self.positions.shape[1]
        self.path_xyz = np.zeros((capacity, dim))
        self.path_info = np.zeros((capacity, dim + 1), dtype=np.int64)
        self.path_count = np.zeros(3, dtype=np.int64)

    def _forget_unfinished_path(self):
        """Drop the entries of the particle the kernel stopped on."""
        self.path_count[0] = self.path_count[2]

    def recorded_paths(self):
        """Recorded paths: {particle: list of entries} in event order.

        An entry is ``(kind, partner, x, y)`` in 2D and ``(kind, support_a,
        support_b, x, y, z)`` in 3D (the supports of the roll that ended
        there: particle indices, a wall marker of :mod:`btr.backend.codes`
        for a roll along a wall, -1 for none). Raises
        :class:`DepositionError` if the capacity was too small.
        """
        if self.path_count[1]:
            raise DepositionError("path recording capacity exceeded")
        out = {}
        for k in range(int(self.path_count[0])):
            particle, kind, *partners = (int(v) for v in self.path_info[k])
            out.setdefault(particle, []).append(
                (kind, *partners, *(float(v) for v in self.path_xyz[k])))
        return out
