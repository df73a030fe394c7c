"""Containers: where particles are deposited.

All containers have a floor at height 0 (the last coordinate is vertical).

* :class:`OpenFloor` -- an unbounded floor, for heaps from a point source;
* :class:`Box` -- walls at x = 0 and x = width;
* :class:`PeriodicBox` -- periodic in x with period ``width``; positions are
  stored in [0, width).
"""
from ._checks import positive_finite
from .backend import codes
from .errors import ConfigurationError


class Container:
    """Base class; ``kind`` names the container in files and on the CLI."""

    kind = ""
    code = -1
    width = None

    def to_dict(self):
        """JSON-ready description (inverse of :func:`container_from_dict`)."""
        return {"kind": self.kind}

    def check_radius(self, rmax):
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


class Box(Container):
    """Vertical walls at x = 0 and x = ``width`` above the floor.

    Args:
        width: distance between the walls (length units, > 0).
    """

    kind = "box"
    code = codes.BOX

    def __init__(self, width):
        self.width = positive_finite(width, "box width")

    def to_dict(self):
        return {"kind": self.kind, "width": self.width}

    def check_radius(self, rmax):
        if 2.0 * rmax > self.width:
            raise ConfigurationError(
                f"box width {self.width:g} is narrower than a particle of radius {rmax:g}")


class PeriodicBox(Container):
    """Periodic in x with period ``width``; positions are stored in [0, width).

    The width must be at least 8 Rmax so that the minimum image is unique for
    every contact search.
    """

    kind = "periodic"
    code = codes.PERIODIC

    def __init__(self, width):
        self.width = positive_finite(width, "periodic box width")

    def to_dict(self):
        return {"kind": self.kind, "width": self.width}

    def check_radius(self, rmax):
        if self.width < 8.0 * rmax:
            raise ConfigurationError(
                f"periodic box width {self.width:g} must be at least 8 times the "
                f"largest radius ({8.0 * rmax:g})")


def container_from_dict(data):
    """Container from :meth:`Container.to_dict` output."""
    if not isinstance(data, dict):
        raise ConfigurationError("container description must be a mapping")
    kind = data.get("kind")
    if kind == "open":
        return OpenFloor()
    if kind == "box":
        return Box(data.get("width"))
    if kind == "periodic":
        return PeriodicBox(data.get("width"))
    raise ConfigurationError(f"unknown container kind {kind!r}")
