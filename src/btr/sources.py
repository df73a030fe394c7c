"""Sources: where each new particle enters, above everything, before it falls.

A source turns the radii of the new particles into insertion points in the
user's frame: abscissae of shape ``(n,)`` in 2D, horizontal positions
``(x, y)`` of shape ``(n, 2)`` in 3D.
"""
import abc

import numpy as np

from ._checks import finite
from .containers import fold
from .errors import ConfigurationError


class Source(abc.ABC):
    """Base class of the sources."""

    kind = ""

    @abc.abstractmethod
    def sample(self, radii, container, rng, dim=2):
        """Insertion points of particles with the given ``radii`` (shape
        ``(n,)``): ``(n,)`` abscissae for ``dim == 2``, ``(n, 2)`` for 3."""

    @abc.abstractmethod
    def to_dict(self):
        """JSON-ready description (inverse of :func:`source_from_dict`)."""

    def reference_x(self):
        """A representative abscissa (the engine works relative to it on an open floor)."""
        return 0.0

    def reference_y(self):
        """A representative ordinate (3D; the engine works relative to it on an open floor)."""
        return 0.0

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items() if k != "kind")
        return f"{type(self).__name__}({args})"


class PointSource(Source):
    """Every particle enters at the same point (the paper's heap): abscissa
    ``x`` in 2D, ``(x, y)`` in 3D.

    The point is fitted into the container for a particle of radius R
    (:meth:`~btr.containers.Container.fit`): in a box it is clipped to
    [R, width - R] (and [R, depth - R]), so a source at a wall pours along
    it; in a periodic box it is folded into the cell.
    """

    kind = "point"

    def __init__(self, x=0.0, y=0.0):
        self.x = finite(x, "source x")
        self.y = finite(y, "source y")

    def sample(self, radii, container, rng, dim=2):
        if dim == 2:
            points = np.full(radii.shape, self.x)
        else:
            points = np.empty((radii.shape[0], 2))
            points[:, 0] = self.x
            points[:, 1] = self.y
        return container.fit(points, radii, dim)

    def reference_x(self):
        return self.x

    def reference_y(self):
        return self.y

    def to_dict(self):
        out = {"kind": self.kind, "x": self.x}
        if self.y != 0.0:
            out["y"] = self.y
        return out


def _interval(span, name):
    if span is None:
        return None
    try:
        lo, hi = (finite(v, name) for v in span)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a pair (min, max), got {span!r}") from None
    if not lo < hi:
        raise ConfigurationError(f"{name} must satisfy min < max, got {span!r}")
    return (lo, hi)


def _uniform_over(u, radii, container, extent, dim):
    """Uniform draws ``u`` in [0, 1) (``(n,)`` or ``(n, 2)``) spread over the
    lateral extent of a bounded container: on a walled axis over
    [lo + R, hi - R], on a periodic axis over one period (folded, since
    ``lo + u * period`` may round up to the period's end)."""
    out = np.empty_like(u)
    columns = u.reshape(u.shape[0], dim - 1)
    spread = out.reshape(u.shape[0], dim - 1)
    inset = container.inset(dim)
    periods = container.periods(dim)
    for axis, (lo, hi) in enumerate(extent):
        width = hi - lo
        if inset[axis]:
            spread[:, axis] = lo + radii + columns[:, axis] * (width - 2.0 * radii)
        elif periods[axis] > 0:
            spread[:, axis] = fold(lo + columns[:, axis] * width, periods[axis])
        else:
            spread[:, axis] = lo + columns[:, axis] * width
    return out


class UniformRain(Source):
    """Insertion points uniform over the container.

    In a box a particle of radius R enters uniformly in [R, width - R] (and
    [R, depth - R] in 3D); in a periodic box uniformly over the cell. On an
    open floor the interval ``span = (x_min, x_max)`` must be given; in 3D
    ``span_y`` (default: the same as ``span``) bounds y.
    """

    kind = "rain"
    #: each point is drawn from the generator after the previous one, the
    #: same numbers for the radii in one call or in consecutive chunks
    #: (:class:`btr.engine.operations.Deposit` draws them in chunks)
    draws_in_order = True

    def __init__(self, span=None, span_y=None):
        self.span = _interval(span, "rain span")
        self.span_y = _interval(span_y, "rain span_y")
        if self.span_y is not None and self.span is None:
            raise ConfigurationError("rain span_y needs a span for x as well")

    def sample(self, radii, container, rng, dim=2):
        u = rng.random(radii.shape if dim == 2 else (radii.shape[0], 2))
        extent = container.lateral_extent(dim)
        if extent is not None:
            return _uniform_over(u, radii, container, extent, dim)
        if self.span is None:
            raise ConfigurationError("uniform rain on an open floor needs a span (x_min, x_max)")
        if dim == 2:
            return self.span[0] + u * (self.span[1] - self.span[0])
        span_y = self.span_y or self.span
        lo = np.array([self.span[0], span_y[0]])
        hi = np.array([self.span[1], span_y[1]])
        return lo + u * (hi - lo)

    def reference_x(self):
        return 0.0 if self.span is None else 0.5 * (self.span[0] + self.span[1])

    def reference_y(self):
        span_y = self.span_y or self.span  # as in sample()
        return 0.0 if span_y is None else 0.5 * (span_y[0] + span_y[1])

    def to_dict(self):
        out = {"kind": self.kind, "span": None if self.span is None else list(self.span)}
        if self.span_y is not None:
            out["span_y"] = list(self.span_y)
        return out


class CrossSectionRain(Source):
    """Insertion points of a drum: the abscissae of points uniform over the
    drum's cross-section (the paper's initialisation, "place the particles
    at random inside of the container"): a particle of radius ``R`` enters
    at the x of a uniform point of the disk of radius ``Rdrum - R`` about the
    axis, so the density of x is proportional to the chord there. In 3D, y
    is uniform over the period.

    Uniform x would give each column the same amount of material, and the
    bed's surface would follow the wall (a U): the columns at the sides
    would fill to the top of the drum long before the middle.
    """

    kind = "cross_section"

    def sample(self, radii, container, rng, dim=2):
        axis = container.rotation_axis()
        if axis is None:
            raise ConfigurationError("cross-section rain is for drums")
        u = rng.random((radii.shape[0], 2 if dim == 2 else 3))
        reach = container.radius - radii
        x = axis[0] + reach * np.sqrt(u[:, 0]) * np.cos(2.0 * np.pi * u[:, 1])
        if dim == 2:
            return x
        depth = float(container.periods(3)[1])
        return np.column_stack([x, fold(u[:, 2] * depth, depth)])

    def to_dict(self):
        return {"kind": self.kind}


class InsertionPoints(Source):
    """Explicit insertion points, one per particle, in deposition order:
    abscissae ``(n,)`` in 2D, ``(n, 2)`` horizontal positions in 3D."""

    kind = "points"

    def __init__(self, x):
        try:
            # a copy: the source must not change when the caller's array does
            x = np.array(x, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError("insertion points must be numbers") from None
        if x.ndim == 2 and x.shape[1] == 1:
            x = x.ravel()
        if x.size == 0 or not np.all(np.isfinite(x)) or x.ndim not in (1, 2) \
                or (x.ndim == 2 and x.shape[1] != 2):
            raise ConfigurationError(
                "insertion points must be a non-empty array of finite numbers, "
                "shape (n,) in 2D or (n, 2) in 3D")
        self.x = x

    def sample(self, radii, container, rng, dim=2):
        if self.x.ndim != dim - 1:
            raise ConfigurationError(
                f"{dim}D deposition needs insertion points of shape "
                f"{'(n,)' if dim == 2 else '(n, 2)'}, got {self.x.shape}")
        if radii.size != self.x.shape[0]:
            raise ConfigurationError(
                f"{self.x.shape[0]} insertion points given for {radii.size} particles")
        fitted = container.fit(self.x, radii, dim)
        walled = np.array(container.inset(dim))
        if walled.any():
            moved = (fitted != self.x).reshape(radii.size, -1)[:, walled]
            bad = np.flatnonzero(np.any(moved, axis=1))
            if bad.size:
                i = int(bad[0])
                raise ConfigurationError(
                    f"insertion point {i} ({self.x[i]}) puts a particle of radius "
                    f"{radii[i]:g} through a wall of the box")
        return fitted

    def reference_x(self):
        return float(np.median(self.x.reshape(self.x.shape[0], -1)[:, 0]))

    def reference_y(self):
        points = self.x.reshape(self.x.shape[0], -1)
        return float(np.median(points[:, 1])) if points.shape[1] > 1 else 0.0

    def to_dict(self):
        return {"kind": self.kind, "x": self.x.tolist()}


def source_from_dict(data):
    """Source from :meth:`Source.to_dict` output."""
    if not isinstance(data, dict):
        raise ConfigurationError("source description must be a mapping")
    kind = data.get("kind")
    try:
        if kind == "point":
            return PointSource(data.get("x", 0.0), data.get("y", 0.0))
        if kind == "rain":
            return UniformRain(data.get("span"), data.get("span_y"))
        if kind == "points":
            return InsertionPoints(data["x"])
        if kind == "cross_section":
            return CrossSectionRain()
    except KeyError as missing:
        raise ConfigurationError(f"source {kind!r} lacks {missing}") from None
    raise ConfigurationError(f"unknown source {kind!r}")


