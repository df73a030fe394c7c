"""Containers: where particles are deposited.

All containers have a floor at height 0 (the last coordinate is vertical).

* :class:`OpenFloor` -- an unbounded floor, for heaps from a point source;
* :class:`Box` -- walls at x = 0 and x = width (and, in 3D, at y = 0 and
  y = depth);
* :class:`PeriodicBox` -- periodic in x with period ``width`` (and, in 3D,
  in y with period ``depth``); positions are stored in [0, width) x [0, depth).

In 3D a box or periodic box without a ``depth`` is square: depth = width.
"""
from ._checks import positive_finite
from .backend import codes
from .errors import ConfigurationError


class Container:
    """Base class; ``kind`` names the container in files and on the CLI."""

    kind = ""
    code = -1
    width = None
    depth = None

    def to_dict(self):
        """JSON-ready description (inverse of :func:`container_from_dict`)."""
        return {"kind": self.kind}

    def for_dim(self, dim):
        """This container as used for ``dim``-dimensional particles (a 3D box
        without a depth becomes square)."""
        return self

    def check_radius(self, rmax, dim=2):
        """Raise ConfigurationError if particles of radius ``rmax`` do not fit."""

    def __eq__(self, other):
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items() if k != "kind")
        return f"{type(self).__name__}({args})"


class OpenFloor(Container):
    """An unbounded floor at height 0 (the paper's heap on the plane)."""

    kind = "open"
    code = codes.OPEN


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

    def for_dim(self, dim):
        if dim == 3 and self.depth is None:
            return type(self)(self.width, self.width)
        return self

    def _extents(self, dim):
        yield "width", self.width
        if dim == 3:
            yield "depth", self.width if self.depth is None else self.depth


class Box(_Bounded):
    """Vertical walls at x = 0 and x = ``width`` (3D: also at y = 0 and
    y = ``depth``) above the floor.

    Args:
        width: distance between the x walls (length units, > 0).
        depth: distance between the y walls (3D only; default: ``width``).
    """

    kind = "box"
    code = codes.BOX
    _noun = "box"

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
    code = codes.PERIODIC
    _noun = "periodic box"

    def check_radius(self, rmax, dim=2):
        for name, extent in self._extents(dim):
            if extent < 8.0 * rmax:
                raise ConfigurationError(
                    f"periodic box {name} {extent:g} must be at least 8 times the "
                    f"largest radius ({8.0 * rmax:g})")


def container_from_dict(data):
    """Container from :meth:`Container.to_dict` output."""
    if not isinstance(data, dict):
        raise ConfigurationError("container description must be a mapping")
    kind = data.get("kind")
    if kind == "open":
        return OpenFloor()
    if kind == "box":
        return Box(data.get("width"), data.get("depth"))
    if kind == "periodic":
        return PeriodicBox(data.get("width"), data.get("depth"))
    raise ConfigurationError(f"unknown container kind {kind!r}")
