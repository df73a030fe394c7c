"""Particle size distributions, and the bodies they make.

Each distribution draws radii from a NumPy ``Generator``; ``rmin`` and
``rmax`` bound what it can draw (the engine sizes its search ranges and its
surface test with them). A deposit asks for *bodies*
(:meth:`SizeDistribution.sample_bodies`, a :class:`BodyBatch`): every
distribution here makes one-particle bodies from the same draws as
:meth:`SizeDistribution.sample`; a distribution of rigid clusters overrides
:meth:`~SizeDistribution.sample_bodies`.
"""
import abc

import numpy as np

from ._checks import finite, positive_finite
from .errors import ConfigurationError


class BodyBatch:
    """New bodies for one deposit: their particles, in body order.

    Args:
        radii: radius of each particle, shape ``(M,)`` (length units).
        offsets: centre of each particle relative to the reference point of
            its body, in the body's frame, shape ``(M, d)`` (length units;
            zero for a one-particle body).
        body: the body of each particle, shape ``(M,)``, numbered ``0..B-1``
            within the batch; non-decreasing in steps of 0 or 1 (the particles
            of a body are contiguous). None: each particle its own body.

    Raises:
        ConfigurationError: the arrays do not fit together.
    """

    def __init__(self, radii, offsets, body=None):
        self.radii = np.asarray(radii, dtype=np.float64)
        self.offsets = np.asarray(offsets, dtype=np.float64)
        # None: one body per particle, 0..M-1, made only when asked for (a
        # deposit of single particles never stores it)
        self._body = None if body is None else np.asarray(body, dtype=np.int64)
        m = self.radii.shape[0] if self.radii.ndim == 1 else -1
        if m < 0 or (self._body is not None and self._body.shape != (m,)) \
                or self.offsets.ndim != 2 or self.offsets.shape[0] != m \
                or self.offsets.shape[1] not in (2, 3):
            raise ConfigurationError(
                "a body batch needs radii (M,), offsets (M, d) and body (M,)")
        if m and self._body is not None and (
                self._body[0] != 0 or np.any(np.diff(self._body) < 0)
                or np.any(np.diff(self._body) > 1)):
            raise ConfigurationError(
                "body indices must start at 0 and rise in steps of 0 or 1")

    @classmethod
    def singles(cls, radii, dim):
        """One-particle bodies of the given ``radii`` (``(n,)``) in ``dim``
        dimensions (the offsets a read-only view of zeros, nothing stored).

        Raises:
            ConfigurationError: ``radii`` is not one-dimensional.
        """
        radii = np.asarray(radii, dtype=np.float64)
        if radii.ndim != 1:
            raise ConfigurationError("the size distribution produced invalid radii")
        return cls(radii, np.broadcast_to(np.zeros(dim), (radii.shape[0], dim)))

    @property
    def body(self):
        """The body of each particle, ``(M,)`` int64."""
        if self._body is None:
            return np.arange(self.n_particles, dtype=np.int64)
        return self._body

    @property
    def n_particles(self):
        """Number of particles ``M``."""
        return int(self.radii.shape[0])

    @property
    def n_bodies(self):
        """Number of bodies ``B``."""
        if self._body is None:
            return self.n_particles
        return int(self._body[-1]) + 1 if self._body.size else 0

    @property
    def dim(self):
        """2 or 3."""
        return int(self.offsets.shape[1])

    @property
    def all_single(self):
        """True when every body is one particle."""
        return self.n_bodies == self.n_particles

    def __repr__(self):
        return f"<BodyBatch bodies={self.n_bodies} particles={self.n_particles}>"


class SizeDistribution(abc.ABC):
    """Base class. Subclasses set ``kind``, ``rmin``, ``rmax``."""

    kind = ""

    @abc.abstractmethod
    def sample(self, n, rng):
        """Radii of ``n`` particles, shape ``(n,)``."""

    def sample_bodies(self, n, rng, dim=2):
        """``n`` bodies as a :class:`BodyBatch`: here one particle each, with
        the radii of :meth:`sample` (the same draws from ``rng``, so a
        deposit of bodies is bitwise the deposit of these radii).

        Args:
            n: number of bodies.
            rng: a NumPy ``Generator``.
            dim: 2 or 3 (the width of the offsets).
        """
        return BodyBatch.singles(self.sample(n, rng), dim)

    def for_dim(self, dim):
        """The distribution a deposit in ``dim`` dimensions draws from (and
        records): itself, except for laws whose meaning depends on the
        dimension (:class:`EqualMassPerRadius`)."""
        return self

    @abc.abstractmethod
    def to_dict(self):
        """JSON-ready description (inverse of :func:`sizes_from_dict`)."""

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items() if k != "kind")
        return f"{type(self).__name__}({args})"


class Monodisperse(SizeDistribution):
    """All particles have the same ``radius``."""

    kind = "mono"

    def __init__(self, radius):
        self.radius = positive_finite(radius, "radius")
        self.rmin = self.rmax = self.radius

    def sample(self, n, rng):
        return np.full(n, self.radius)

    def to_dict(self):
        return {"kind": self.kind, "radius": self.radius}


class Discrete(SizeDistribution):
    """A few radii with given number fractions (e.g. the bidisperse heap of
    the paper's Fig. 8).

    Args:
        radii: the radii, each finite and > 0.
        fractions: number fractions, one per radius (normalised); equal if None.
    """

    kind = "discrete"

    def __init__(self, radii, fractions=None):
        radii = [positive_finite(r, "radius") for r in np.atleast_1d(radii).tolist()]
        if not radii:
            raise ConfigurationError("at least one radius is needed")
        if fractions is None:
            fractions = [1.0] * len(radii)
        fractions = [finite(f, "fraction") for f in np.atleast_1d(fractions).tolist()]
        if len(fractions) != len(radii):
            raise ConfigurationError(
                f"{len(radii)} radii but {len(fractions)} fractions")
        if any(f < 0 for f in fractions) or sum(fractions) <= 0:
            raise ConfigurationError("fractions must be >= 0 with a positive sum")
        total = sum(fractions)
        self.radii = radii
        self.fractions = [f / total for f in fractions]
        used = [r for r, f in zip(radii, self.fractions) if f > 0]
        self.rmin = min(used)
        self.rmax = max(used)

    def sample(self, n, rng):
        index = rng.choice(len(self.radii), size=n, p=self.fractions)
        return np.asarray(self.radii)[index]

    def to_dict(self):
        return {"kind": self.kind, "radii": self.radii, "fractions": self.fractions}


class _Interval(SizeDistribution):
    def __init__(self, rmin, rmax):
        self.rmin = positive_finite(rmin, "rmin")
        self.rmax = positive_finite(rmax, "rmax")
        if self.rmin > self.rmax:
            raise ConfigurationError(f"rmin ({self.rmin:g}) exceeds rmax ({self.rmax:g})")

    def to_dict(self):
        return {"kind": self.kind, "rmin": self.rmin, "rmax": self.rmax}


class Eq1(_Interval):
    """The paper's eq. (1): ``R = Rmin Rmax / (Rmax - z (Rmax - Rmin))`` with
    z uniform in [0, 1), in any dimension.

    The number density is proportional to ``R**-2`` on [Rmin, Rmax], so the
    total area (2D mass) of the particles in (R, R + dR) does not depend on R.
    In 3D this is not equal mass (that is :class:`EqualVolumePerRadius`);
    3D runs recorded as ``eq1`` (made with :class:`EqualMassPerRadius`
    before it followed the dimension) replay this law.
    """

    kind = "eq1"
    #: the number density of the radii, for ``btr info``
    law = "number density ~ R^-2 (the paper's eq. (1))"

    def sample(self, n, rng):
        z = rng.random(n)
        radii = self.rmin * self.rmax / (self.rmax - z * (self.rmax - self.rmin))
        # the rounding of the quotient may step one ulp outside [rmin, rmax]
        # (then a box exactly 2 rmax wide would refuse its own spheres)
        return np.clip(radii, self.rmin, self.rmax)


class EqualMassPerRadius(_Interval):
    """Equal mass per radius interval, in the dimension of the deposit: the
    paper's eq. (1) for disks (number density ``R**-2``, :class:`Eq1`) and
    number density ``R**-3`` for spheres (:class:`EqualVolumePerRadius`).

    A deposit records the law it drew (``eq1`` in 2D, ``equal_volume`` in
    3D), so files say which law a run used and replay it bit for bit; a 2D
    deposit is bitwise the deposit of :class:`Eq1`. :meth:`sample`, which
    does not know the dimension, draws eq. (1); :meth:`for_dim` gives the
    law of a dimension.

    Example:
        >>> from btr.sizes import EqualMassPerRadius
        >>> sizes = EqualMassPerRadius(0.5, 1.0)
        >>> sizes.for_dim(2).kind, sizes.for_dim(3).kind
        ('eq1', 'equal_volume')
    """

    kind = "eq1"  # what sample() draws and to_dict() records
    law = Eq1.law

    def for_dim(self, dim):
        if dim == 3:
            return EqualVolumePerRadius(self.rmin, self.rmax)
        return Eq1(self.rmin, self.rmax)

    def sample(self, n, rng):
        return Eq1.sample(self, n, rng)

    def sample_bodies(self, n, rng, dim=2):
        return self.for_dim(dim).sample_bodies(n, rng, dim)


class EqualVolumePerRadius(_Interval):
    """Equal volume (3D mass) per radius interval: the number density is
    proportional to ``R**-3`` on [Rmin, Rmax], ``R = (Rmin**-2 - z (Rmin**-2 -
    Rmax**-2))**-0.5`` with z uniform in [0, 1).

    This is what "equal mass per radius interval" means for spheres (what
    :class:`EqualMassPerRadius` draws in 3D); the paper's eq. (1)
    (:class:`Eq1`, density ``R**-2``) is equal mass only for disks.
    """

    kind = "equal_volume"
    law = "number density ~ R^-3 (equal volume per radius interval)"

    def sample(self, n, rng):
        z = rng.random(n)
        low, high = self.rmin ** -2, self.rmax ** -2
        return np.clip((low - z * (low - high)) ** -0.5, self.rmin, self.rmax)


class Uniform(_Interval):
    """Radii uniform in [rmin, rmax]."""

    kind = "uniform"

    def sample(self, n, rng):
        return np.clip(rng.uniform(self.rmin, self.rmax, n), self.rmin, self.rmax)


class Explicit(SizeDistribution):
    """The given radii, in deposition order."""

    kind = "explicit"

    def __init__(self, radii):
        radii = np.asarray(radii, dtype=float).ravel()
        if radii.size == 0:
            raise ConfigurationError("explicit radii must not be empty")
        if not np.all(np.isfinite(radii)) or np.any(radii <= 0):
            raise ConfigurationError("explicit radii must be finite and positive")
        self.radii = radii
        self.rmin = float(radii.min())
        self.rmax = float(radii.max())

    def sample(self, n, rng):
        if n != self.radii.size:
            raise ConfigurationError(
                f"{self.radii.size} explicit radii given for {n} particles")
        return self.radii.copy()

    def to_dict(self):
        return {"kind": self.kind, "radii": self.radii.tolist()}


def describe(data):
    """One line on the law of a recorded size distribution (a
    :meth:`SizeDistribution.to_dict`), for ``btr info``: its kind, range and
    number density, e.g. ``'equal_volume [0.5, 1]: number density ~ R^-3
    (equal volume per radius interval)'``."""
    if not isinstance(data, dict):
        return "unknown"
    kind = data.get("kind")
    if kind in ("eq1", "equal_volume", "uniform") and all(
            isinstance(data.get(key), (int, float)) for key in ("rmin", "rmax")):
        law = {"eq1": Eq1.law, "equal_volume": EqualVolumePerRadius.law,
               "uniform": "radii uniform"}[kind]
        return f"{kind} [{data.get('rmin'):g}, {data.get('rmax'):g}]: {law}"
    if kind == "mono" and isinstance(data.get("radius"), (int, float)):
        return f"mono: radius {data['radius']:g}"
    if kind == "discrete":
        return f"discrete: radii {data.get('radii')} with number fractions {data.get('fractions')}"
    return str(kind)


def sizes_from_dict(data):
    """Size distribution from :meth:`SizeDistribution.to_dict` output."""
    if not isinstance(data, dict):
        raise ConfigurationError("size distribution description must be a mapping")
    kind = data.get("kind")
    try:
        if kind == "mono":
            return Monodisperse(data["radius"])
        if kind == "discrete":
            return Discrete(data["radii"], data.get("fractions"))
        if kind == "eq1":
            return Eq1(data["rmin"], data["rmax"])
        if kind == "uniform":
            return Uniform(data["rmin"], data["rmax"])
        if kind == "equal_volume":
            return EqualVolumePerRadius(data["rmin"], data["rmax"])
        if kind == "explicit":
            return Explicit(data["radii"])
        if kind in ("clumps", "bodies"):
            from .clumps import Clumps, ExplicitBodies

            return (Clumps if kind == "clumps" else ExplicitBodies).from_dict(data)
    except KeyError as missing:
        raise ConfigurationError(f"size distribution {kind!r} lacks {missing}") from None
    raise ConfigurationError(f"unknown size distribution {kind!r}")
