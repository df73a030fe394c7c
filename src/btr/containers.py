"""Containers: where particles are deposited, described as geometry.

A container is a set of *boundaries* (each an object with an inside side)
and a set of periodic horizontal axes. The last coordinate is vertical; the
floor at height 0 is one of the boundaries.

* :class:`OpenFloor` -- an unbounded floor, for heaps from a point source;
* :class:`Box` -- walls at x = 0 and x = width (and, in 3D, at y = 0 and
  y = depth);
* :class:`PeriodicBox` -- periodic in x with period ``width`` (and, in 3D,
  in y with period ``depth``); positions are stored in [0, width) x [0, depth);
* :class:`Drum` -- a circle (2D) or a cylinder with a horizontal axis along
  y, periodic along it (3D); its wall is a :class:`Cylinder` boundary.

In 3D a box or periodic box without a ``depth`` is square: depth = width.

Everything else in btr asks a container only through this interface
(:meth:`Container.boundaries`, :meth:`Container.periods`,
:meth:`Container.lateral_extent`, :meth:`Container.fit`, ...), and the
kernels get it as a table of numbers (:meth:`Container.kernel_table`, laid
out by :mod:`btr.backend.boundaries`). A new container is one class here
plus, if it brings a new kind of boundary, that kind in the kernels.

Example:
    >>> import btr
    >>> [plane.name for plane in btr.Box(10.0).boundaries(2)]
    ['floor', 'wall x = 0', 'wall x = width']
    >>> btr.PeriodicBox(10.0).periods(3).tolist()
    [10.0, 10.0]
    >>> btr.OpenFloor().lateral_extent(2) is None
    True
"""
import numpy as np

from ._checks import positive_finite
from .backend import table
from .backend import codes
from .errors import ConfigurationError

_AXIS_NAMES = "xyz"


def _row(kind, marker, axis, side, offset, size=0.0, height=0.0):
    """A row of the kernels' boundary table (layout: :mod:`btr.backend.table`)."""
    out = np.zeros(table.ROW_LENGTH)
    out[table.TYPE] = kind
    out[table.MARKER] = marker
    out[table.AXIS] = axis
    out[table.SIDE] = side
    out[table.OFFSET] = offset
    out[table.SIZE] = size
    out[table.HEIGHT] = height
    return out


class Plane:
    """An axis-aligned plane boundary.

    A particle centre ``c`` is inside when ``side * (c[axis] - offset) >= 0``,
    and a particle of radius ``R`` touches the plane when that distance is
    ``R``.

    Args:
        axis: the coordinate the plane is normal to (0: x, 1: y, the last:
            vertical).
        offset: where the plane cuts that axis (length units).
        side: +1 when the inside is ``c[axis] >= offset``, -1 when it is
            ``c[axis] <= offset``.
        marker: the support marker of :mod:`btr.backend.codes` that stands
            for this boundary in ``Packing.supports``.
        name: for messages and pictures.
    """

    kind = table.PLANE

    def __init__(self, axis, offset, side, marker, name):
        self.axis = int(axis)
        self.offset = float(offset)
        self.side = 1.0 if side > 0 else -1.0
        self.marker = int(marker)
        self.name = name

    @property
    def is_floor(self):
        """True for the floor (the plane normal to the vertical axis at 0)."""
        return self.marker == codes.FLOOR

    def distance(self, positions):
        """Signed distance of the centres ``positions`` (N, d) from the plane,
        positive inside, shape (N,)."""
        return self.side * (np.asarray(positions)[:, self.axis] - self.offset)

    def normal(self, dim):
        """The unit normal into the container, shape (dim,)."""
        out = np.zeros(dim)
        out[self.axis] = self.side
        return out

    def normal_at(self, positions):
        """The unit normal into the container at each of ``positions`` (N, d):
        the same for every point of a plane, shape (N, d)."""
        positions = np.asarray(positions)
        return np.broadcast_to(self.normal(positions.shape[1]), positions.shape)

    def row(self):
        """This boundary as a row of the kernels' table."""
        return _row(self.kind, self.marker, self.axis, self.side, self.offset)

    def __repr__(self):
        return (f"Plane(axis={self.axis}, offset={self.offset!r}, side={self.side:+.0f}, "
                f"name={self.name!r})")


class Cylinder:
    """The wall of a drum: a circle (2D) or a cylinder with a horizontal axis
    along y (3D), held from inside.

    A particle centre ``c`` is inside when its distance from the axis (in the
    x-vertical plane) is at most ``radius``; a particle of radius ``R``
    touches the wall when its centre is ``radius - R`` from the axis. The
    wall holds a particle as a fixed particle of negative radius would: the
    contact normal points from the wall to the axis.

    Args:
        radius: the drum's inner radius (length units).
        centre_x: x of the axis.
        centre_height: height of the axis (the drum's lowest point is at
            ``centre_height - radius``).
        marker: the support marker (:data:`btr.backend.codes.DRUM_WALL`).
        name: for messages and pictures.
    """

    kind = table.CYLINDER
    side = -1.0
    is_floor = False

    def __init__(self, radius, centre_x, centre_height, marker, name, dim=2):
        #: the axis the cylinder runs along: y in 3D; in 2D the circle's axis
        #: is the (absent) third coordinate. The other in-plane coordinate
        #: is then the vertical: index 3 - axis.
        self.axis = 1 if dim == 3 else 2
        self.radius = float(radius)
        self.centre_x = float(centre_x)
        self.centre_height = float(centre_height)
        self.marker = int(marker)
        self.name = name

    def _radial(self, positions):
        positions = np.asarray(positions, dtype=float)
        dx = positions[:, 0] - self.centre_x
        dz = positions[:, -1] - self.centre_height
        return dx, dz, np.hypot(dx, dz)

    def distance(self, positions):
        """Distance of the centres ``positions`` (N, d) from the wall, positive
        inside, shape (N,)."""
        return self.radius - self._radial(positions)[2]

    def normal_at(self, positions):
        """The unit normal into the drum at each of ``positions`` (N, d): from
        the wall towards the axis, shape (N, d) (a centre on the axis gets the
        upward normal)."""
        positions = np.asarray(positions, dtype=float)
        dx, dz, rho = self._radial(positions)
        out = np.zeros(positions.shape)
        on_axis = rho == 0
        safe = np.where(on_axis, 1.0, rho)
        out[:, 0] = np.where(on_axis, 0.0, -dx / safe)
        out[:, -1] = np.where(on_axis, 1.0, -dz / safe)
        return out

    def row(self):
        """This boundary as a row of the kernels' table."""
        return _row(self.kind, self.marker, self.axis, self.side, self.centre_x, self.radius,
                    self.centre_height)

    def __repr__(self):
        return (f"Cylinder(radius={self.radius!r}, centre_x={self.centre_x!r}, "
                f"centre_height={self.centre_height!r}, name={self.name!r})")


def _floor(dim):
    return Plane(dim - 1, 0.0, 1.0, codes.FLOOR, "floor")


_WALL_MARKERS = ((codes.WALL_X_LOW, codes.WALL_X_HIGH), (codes.WALL_Y_LOW, codes.WALL_Y_HIGH))


class Container:
    """Base class of all containers.

    ``kind`` names the container in files and on the command line; nothing
    outside this module branches on it.
    """

    kind = ""
    #: horizontal sizes of a box (None where the container has none)
    width = None
    depth = None

    def to_dict(self):
        """JSON-ready description (inverse of :func:`container_from_dict`)."""
        return {"kind": self.kind}

    @classmethod
    def from_dict(cls, data):
        """The container described by ``data`` (see :meth:`to_dict`)."""
        return cls()

    def for_dim(self, dim):
        """This container as used for ``dim``-dimensional particles (a 3D box
        without a depth becomes square)."""
        return self

    # geometry -----------------------------------------------------------
    def boundaries(self, dim):
        """All boundaries, the floor first: a tuple of :class:`Plane`."""
        return (_floor(dim),)

    def walls(self, dim):
        """The boundaries other than the floor (the side walls)."""
        return tuple(b for b in self.boundaries(dim) if not b.is_floor)

    def periods(self, dim):
        """The period of each horizontal axis, shape (dim - 1,); 0 for an axis
        that is not periodic."""
        return np.zeros(dim - 1)

    @property
    def periodic(self):
        """True if any horizontal axis is periodic."""
        return bool(np.any(self.periods(3) > 0))

    @property
    def bounded(self):
        """True if the container has a finite horizontal extent (walls or
        periods), False for an open floor."""
        return self.lateral_extent(3) is not None

    def lateral_extent(self, dim):
        """``((lo, hi), ...)`` of the horizontal axes where centres may lie
        (a wall's plane or one period), or None for an unbounded container."""
        return None

    def fit(self, points, radii, dim):
        """``points`` (n,) in 2D or (n, 2) in 3D moved where a particle of
        radius ``radii`` (n,) may enter: kept a radius inside every wall,
        folded into every period. Returns a new array."""
        points = np.array(points, dtype=float)
        columns = points.reshape(points.shape[0], dim - 1)  # a view, also for no points
        for axis, period in enumerate(self.periods(dim)):
            if period > 0:
                columns[:, axis] = fold(columns[:, axis], period)
        for wall in self.walls(dim):
            if wall.side > 0:
                columns[:, wall.axis] = np.maximum(columns[:, wall.axis], wall.offset + radii)
            else:
                columns[:, wall.axis] = np.minimum(columns[:, wall.axis], wall.offset - radii)
        return points

    def inset(self, dim):
        """For each horizontal axis, True if walls bound it (a particle keeps a
        radius from its ends), False if it is periodic or unbounded."""
        out = [False] * (dim - 1)
        for wall in self.walls(dim):
            out[wall.axis] = True
        return tuple(out)

    def check_radius(self, rmax, dim=2):
        """Raise ConfigurationError if particles of radius ``rmax`` do not fit."""

    def rotation_axis(self):
        """``(x, height)`` of the horizontal axis the container turns about (a
        drum), or None for a container that does not turn."""
        return None

    # the kernels' view --------------------------------------------------
    def kernel_table(self, dim):
        """The boundaries as the kernels see them: float64 array (K, ROW_LENGTH)
        laid out as in :mod:`btr.backend.boundaries`, the floor first."""
        return np.array([b.row() for b in self.boundaries(dim)], dtype=np.float64)

    def kernel_periods(self, dim):
        """The periods as the kernels see them: float64 array (2,), (x, y),
        0 for an axis that is not periodic (y is 0 in 2D)."""
        out = np.zeros(2)
        out[:dim - 1] = self.periods(dim)
        return out

    def __eq__(self, other):
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    def __hash__(self):
        return hash((type(self).__name__, tuple(sorted(self.to_dict().items()))))

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items() if k != "kind")
        return f"{type(self).__name__}({args})"


def fold(values, period):
    """``values`` folded into [0, period) (np.mod of a tiny negative value can
    round up to ``period`` itself; that maps to 0)."""
    out = np.mod(values, period)
    out[out >= period] = 0.0
    return out


class OpenFloor(Container):
    """An unbounded floor at height 0 (the paper's heap on the plane)."""

    kind = "open"


class _Bounded(Container):
    """A container with a width (x) and, in 3D, a depth (y)."""

    _noun = ""

    def __init__(self, width, depth=None):
        self.width = positive_finite(width, f"{self._noun} width")
        self.depth = None if depth is None else positive_finite(depth, f"{self._noun} depth")

    def to_dict(self):
        out = {"kind": self.kind, "width": self.width}
        if self.depth is not None:
            out["depth"] = self.depth
        return out

    @classmethod
    def from_dict(cls, data):
        return cls(data.get("width"), data.get("depth"))

    def for_dim(self, dim):
        if dim == 3 and self.depth is None:
            return type(self)(self.width, self.width)
        return self

    def _extents(self, dim):
        """(axis name, extent) of the horizontal axes."""
        yield "width", self.width
        if dim == 3:
            yield "depth", self.width if self.depth is None else self.depth

    def lateral_extent(self, dim):
        return tuple((0.0, float(extent)) for _, extent in self._extents(dim))


class Box(_Bounded):
    """Vertical walls at x = 0 and x = ``width`` (3D: also at y = 0 and
    y = ``depth``) above the floor.

    Args:
        width: distance between the x walls (length units, > 0).
        depth: distance between the y walls (3D only; default: ``width``).
    """

    kind = "box"
    _noun = "box"

    def boundaries(self, dim):
        out = [_floor(dim)]
        for axis, (extent_name, extent) in enumerate(self._extents(dim)):
            low, high = _WALL_MARKERS[axis]
            name = _AXIS_NAMES[axis]
            out.append(Plane(axis, 0.0, 1.0, low, f"wall {name} = 0"))
            out.append(Plane(axis, extent, -1.0, high, f"wall {name} = {extent_name}"))
        return tuple(out)

    def check_radius(self, rmax, dim=2):
        for name, extent in self._extents(dim):
            if 2.0 * rmax > extent:
                raise ConfigurationError(
                    f"box {name} {extent:g} is narrower than a particle of radius {rmax:g}")


class PeriodicBox(_Bounded):
    """Periodic in x with period ``width`` (3D: also in y with period
    ``depth``); positions are stored in [0, width) x [0, depth).

    Each period must be at least 8 Rmax so that the minimum image is unique
    for every contact search.
    """

    kind = "periodic"
    _noun = "periodic box"

    def periods(self, dim):
        return np.array([float(extent) for _, extent in self._extents(dim)])

    def check_radius(self, rmax, dim=2):
        for name, extent in self._extents(dim):
            if extent < 8.0 * rmax:
                raise ConfigurationError(
                    f"periodic box {name} {extent:g} must be at least 8 times the "
                    f"largest radius ({8.0 * rmax:g})")


class Drum(Container):
    """A drum: a circle of ``radius`` (2D), or a cylinder of ``radius`` with
    its axis along y (3D), periodic along the axis with period ``depth``.

    The axis passes through x = 0 at height ``radius``, so the drum's lowest
    point is at the origin, where a floor would be; there is no floor.
    Positions are stored with x in [-radius, radius] and, in 3D, y in
    [0, depth).

    Args:
        radius: the inner radius (length units, > 0).
        depth: the period along the axis (3D only; default: ``2 * radius``).
    """

    kind = "drum"

    def __init__(self, radius, depth=None):
        self.radius = positive_finite(radius, "drum radius")
        self.depth = None if depth is None else positive_finite(depth, "drum depth")

    def to_dict(self):
        out = {"kind": self.kind, "radius": self.radius}
        if self.depth is not None:
            out["depth"] = self.depth
        return out

    @classmethod
    def from_dict(cls, data):
        return cls(data.get("radius"), data.get("depth"))

    def for_dim(self, dim):
        if dim == 3 and self.depth is None:
            return Drum(self.radius, 2.0 * self.radius)
        return self

    def rotation_axis(self):
        return (0.0, self.radius)

    def wall(self, dim=2):
        """The drum's wall in ``dim`` dimensions, a :class:`Cylinder`."""
        return Cylinder(self.radius, 0.0, self.radius, codes.DRUM_WALL, "drum wall", dim)

    def boundaries(self, dim):
        return (self.wall(dim),)

    def periods(self, dim):
        out = np.zeros(dim - 1)
        if dim == 3:
            out[1] = self.radius * 2.0 if self.depth is None else self.depth
        return out

    def lateral_extent(self, dim):
        out = ((-self.radius, self.radius),)
        if dim == 3:
            out += ((0.0, float(self.periods(3)[1])),)
        return out

    def inset(self, dim):
        return (True,) + ((False,) if dim == 3 else ())

    def fit(self, points, radii, dim):
        """``points`` (n,) in 2D or (n, 2) in 3D moved where a particle of
        radius ``radii`` may enter the drum from above: |x| at most
        ``radius - r``, y folded into the period (3D). Returns a new array."""
        points = np.array(points, dtype=float)
        columns = points.reshape(points.shape[0], dim - 1)
        reach = self.radius - np.asarray(radii, dtype=float)
        columns[:, 0] = np.clip(columns[:, 0], -reach, reach)
        if dim == 3:
            columns[:, 1] = fold(columns[:, 1], float(self.periods(3)[1]))
        return points

    def check_radius(self, rmax, dim=2):
        if 2.0 * rmax > self.radius:
            raise ConfigurationError(
                f"drum radius {self.radius:g} is smaller than the diameter of a particle "
                f"of radius {rmax:g}")
        if dim == 3 and self.periods(3)[1] < 8.0 * rmax:
            raise ConfigurationError(
                f"drum depth {self.periods(3)[1]:g} must be at least 8 times the largest "
                f"radius ({8.0 * rmax:g})")


#: container classes by their ``kind`` (a new container registers here)
KINDS = {cls.kind: cls for cls in (OpenFloor, Box, PeriodicBox, Drum)}


def container_from_dict(data):
    """Container from :meth:`Container.to_dict` output."""
    if not isinstance(data, dict):
        raise ConfigurationError("container description must be a mapping")
    kind = data.get("kind")
    cls = KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ConfigurationError(f"unknown container kind {kind!r}")
    return cls.from_dict(data)
