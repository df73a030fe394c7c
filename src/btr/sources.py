"""Sources: where each new particle enters, above everything, before it falls.

A source turns the radii of the new particles into insertion abscissae
(shape ``(n,)``) in the user's frame.
"""
import abc

import numpy as np

from ._checks import finite
from .containers import Box, PeriodicBox
from .errors import ConfigurationError


class Source(abc.ABC):
    """Base class of the sources."""

    kind = ""

    @abc.abstractmethod
    def sample(self, radii, container, rng):
        """Insertion x of particles with the given ``radii`` (shape ``(n,)``)."""

    @abc.abstractmethod
    def to_dict(self):
        """JSON-ready description (inverse of :func:`source_from_dict`)."""

    def reference_x(self):
        """A representative abscissa (the engine works relative to it on an open floor)."""
        return 0.0

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items() if k != "kind")
        return f"{type(self).__name__}({args})"


class PointSource(Source):
    """Every particle enters at the same abscissa ``x`` (the paper's heap).

    In a :class:`~btr.containers.Box` the point is clipped to [R, width - R]
    for a particle of radius R, so a source at a wall pours along it.
    """

    kind = "point"

    def __init__(self, x=0.0):
        self.x = finite(x, "source x")

    def sample(self, radii, container, rng):
        x = np.full(radii.shape, self.x)
        if isinstance(container, Box):
            x = np.clip(x, radii, container.width - radii)
        elif isinstance(container, PeriodicBox):
            x = np.mod(x, container.width)
        return x

    def reference_x(self):
        return self.x

    def to_dict(self):
        return {"kind": self.kind, "x": self.x}


class UniformRain(Source):
    """Insertion points uniform over the container.

    In a box a particle of radius R enters uniformly in [R, width - R]; in a
    periodic box uniformly in [0, width). On an open floor the interval
    ``span = (x_min, x_max)`` must be given.
    """

    kind = "rain"

    def __init__(self, span=None):
        if span is not None:
            lo, hi = (finite(v, "rain span") for v in span)
            if not lo < hi:
                raise ConfigurationError(f"rain span must satisfy x_min < x_max, got {span!r}")
            span = (lo, hi)
        self.span = span

    def sample(self, radii, container, rng):
        u = rng.random(radii.shape)
        if isinstance(container, Box):
            return radii + u * (container.width - 2.0 * radii)
        if isinstance(container, PeriodicBox):
            return u * container.width
        if self.span is None:
            raise ConfigurationError("uniform rain on an open floor needs a span (x_min, x_max)")
        return self.span[0] + u * (self.span[1] - self.span[0])

    def reference_x(self):
        return 0.0 if self.span is None else 0.5 * (self.span[0] + self.span[1])

    def to_dict(self):
        return {"kind": self.kind, "span": None if self.span is None else list(self.span)}


class InsertionPoints(Source):
    """Explicit insertion abscissae, one per particle, in deposition order."""

    kind = "points"

    def __init__(self, x):
        x = np.asarray(x, dtype=float).ravel()
        if x.size == 0 or not np.all(np.isfinite(x)):
            raise ConfigurationError("insertion points must be a non-empty array of finite numbers")
        self.x = x

    def sample(self, radii, container, rng):
        if radii.size != self.x.size:
            raise ConfigurationError(
                f"{self.x.size} insertion points given for {radii.size} particles")
        x = self.x.copy()
        if isinstance(container, Box):
            bad = (x < radii) | (x > container.width - radii)
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise ConfigurationError(
                    f"insertion point {i} (x={x[i]:g}) puts a particle of radius "
                    f"{radii[i]:g} through a wall of the box [0, {container.width:g}]")
        elif isinstance(container, PeriodicBox):
            x = np.mod(x, container.width)
        return x

    def reference_x(self):
        return float(np.median(self.x))

    def to_dict(self):
        return {"kind": self.kind, "x": self.x.tolist()}


def source_from_dict(data):
    """Source from :meth:`Source.to_dict` output."""
    if not isinstance(data, dict):
        raise ConfigurationError("source description must be a mapping")
    kind = data.get("kind")
    try:
        if kind == "point":
            return PointSource(data.get("x", 0.0))
        if kind == "rain":
            return UniformRain(data.get("span"))
        if kind == "points":
            return InsertionPoints(data["x"])
    except KeyError as missing:
        raise ConfigurationError(f"source {kind!r} lacks {missing}") from None
    raise ConfigurationError(f"unknown source {kind!r}")


