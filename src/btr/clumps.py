"""Clumps: rigid clusters of particles as sources of bodies (issue 13).

A :class:`Clump` is one shape: particle radii and centres in the clump's
own frame, recentred on its centre of mass (weights r^2 in 2D, r^3 in 3D).
:class:`Clumps` is a size distribution that deposits copies of one or
several shapes, each with a uniform random rotation;
:class:`ExplicitBodies` deposits exactly the bodies it is given (the
fragments of the powder application).

Example:
    >>> import numpy as np, btr
    >>> chain = btr.Clump([0.5, 0.5, 0.5], [[0, 0], [1, 0], [2, 0]])
    >>> sim = btr.Simulation(btr.Box(10.0), seed=2)
    >>> packing = sim.deposit(20, btr.Clumps(chain)).packing
    >>> packing.n, packing.n_bodies
    (60, 20)
    >>> btr.validate(packing).ok
    True
"""
import math
import os
import re

import numpy as np

from .errors import ConfigurationError
from .sizes import BodyBatch, SizeDistribution

#: relative gap (to the radius sum) within which two particles of a clump
#: touch (connect it) or, negative, overlap: hand-written files round
#: coordinates to a few digits
CLUMP_TOLERANCE = 1e-6


def _weights(radii, dim):
    return radii ** dim


def _recentre(radii, offsets):
    dim = offsets.shape[1]
    weights = _weights(radii, dim)
    return offsets - weights @ offsets / weights.sum()


def _pairs_within(centres, radii, factor):
    """Pairs (i < j) whose distance is at most ``factor`` times the radius sum."""
    from scipy.spatial import cKDTree

    tree = cKDTree(centres)
    pairs = tree.query_pairs(2.0 * float(radii.max()) * factor, output_type="ndarray")
    if pairs.size == 0:
        return pairs.reshape(0, 2), np.zeros(0)
    distance = np.linalg.norm(centres[pairs[:, 0]] - centres[pairs[:, 1]], axis=1)
    gap = distance / (radii[pairs[:, 0]] + radii[pairs[:, 1]])
    keep = gap <= factor
    return pairs[keep], gap[keep]


def connected_components(n, pairs):
    """Component label of each of ``n`` nodes linked by ``pairs`` (k, 2)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as components

    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return components(graph, directed=False)[1]


def check_shape(radii, centres, what="clump"):
    """Raise ConfigurationError if two particles overlap (by more than
    :data:`CLUMP_TOLERANCE`) or the particles are not connected by contacts."""
    pairs, gap = _pairs_within(centres, radii, 1.0 + CLUMP_TOLERANCE)
    bad = np.flatnonzero(gap < 1.0 - CLUMP_TOLERANCE)
    if bad.size:
        i, j = (int(v) for v in pairs[bad[0]])
        raise ConfigurationError(f"{what}: particles {i} and {j} overlap")
    if radii.shape[0] > 1:
        labels = connected_components(radii.shape[0], pairs)
        if labels.max() > 0:
            lone = int(np.flatnonzero(labels != labels[0])[0])
            raise ConfigurationError(
                f"{what} is not connected by contacts (particle {lone} does not touch "
                f"particle 0 through a chain of contacts)")


class Clump:
    """One rigid shape: particles of ``radii`` (m,) at ``centres`` (m, d) in
    the clump's frame (2D: x y, 3D: x y z, vertical last). Stored relative
    to its centre of mass.

    Raises:
        ConfigurationError: bad arrays, overlapping particles, or a clump
            not connected by contacts.
    """

    def __init__(self, radii, centres, name="clump", recentre=True):
        try:
            radii = np.array(radii, dtype=np.float64).reshape(-1)
            centres = np.array(centres, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{name}: radii and centres must be numbers") from None
        if centres.ndim != 2 or centres.shape[0] != radii.shape[0] \
                or centres.shape[1] not in (2, 3) or radii.size == 0:
            raise ConfigurationError(
                f"{name}: needs radii (m,) and centres (m, 2) or (m, 3) with m >= 1")
        if not np.all(np.isfinite(centres)) or not np.all(np.isfinite(radii)) \
                or np.any(radii <= 0):
            raise ConfigurationError(f"{name}: radii must be finite and positive, centres finite")
        check_shape(radii, centres, name)
        self.radii = radii
        # a stored shape is already centred: recentring again would move it by
        # rounding, and a rerun would not be bitwise the run
        self.offsets = _recentre(radii, centres) if recentre else centres
        self.radii.flags.writeable = False
        self.offsets.flags.writeable = False

    @property
    def dim(self):
        """2 or 3."""
        return int(self.offsets.shape[1])

    @property
    def n(self):
        """Number of particles."""
        return int(self.radii.shape[0])

    @classmethod
    def from_file(cls, path, dim=2):
        """Read a clump: one line per particle, ``x y r`` (2D) or ``x y z r``
        (3D), separated by whitespace or commas; ``#`` starts a comment.

        Raises:
            ConfigurationError: unreadable, unparsable, wrong column count,
                overlapping or disconnected particles (one line).
        """
        name = os.fspath(path)
        try:
            with open(name, encoding="utf-8") as stream:
                lines = stream.read().splitlines()
        except (OSError, UnicodeDecodeError) as error:
            raise ConfigurationError(f"cannot read clump file {name}: "
                                     f"{getattr(error, 'strerror', None) or error}") from None
        rows = []
        for number, line in enumerate(lines, start=1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            fields = [field for field in re.split(r"[\s,]+", text) if field]
            if len(fields) != dim + 1:
                raise ConfigurationError(
                    f"clump file {name}, line {number}: {len(fields)} columns, expected "
                    f"{dim + 1} ({'x y r' if dim == 2 else 'x y z r'})")
            try:
                values = [float(field) for field in fields]
            except ValueError:
                raise ConfigurationError(
                    f"clump file {name}, line {number}: not a number") from None
            if not all(math.isfinite(v) for v in values):
                raise ConfigurationError(f"clump file {name}, line {number}: not finite")
            rows.append(values)
        if not rows:
            raise ConfigurationError(f"clump file {name} has no particles")
        data = np.array(rows)
        return cls(data[:, dim], data[:, :dim], name=f"clump file {name}")

    def to_dict(self):
        """JSON-ready: radii and offsets (relative to the centre of mass)."""
        return {"radii": self.radii.tolist(), "offsets": self.offsets.tolist()}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(data["radii"], data["offsets"], recentre=False)
        except (KeyError, TypeError):
            raise ConfigurationError("a clump description needs radii and offsets") from None

    def __repr__(self):
        return f"<Clump n={self.n} dim={self.dim}>"


def random_rotations(n, rng, dim):
    """``n`` uniform random rotation matrices, ``(n, d, d)``."""
    if dim == 2:
        angle = rng.random(n) * (2.0 * math.pi)
        c, s = np.cos(angle), np.sin(angle)
        return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=1)
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def _rotate(offsets, body, rotations):
    return np.einsum("mij,mj->mi", rotations[body], offsets)


class Clumps(SizeDistribution):
    """Bodies that are copies of one or several :class:`Clump` shapes.

    Args:
        shapes: a Clump or a sequence of them (each body picks one
            uniformly at random when there are several).
        rotate: give each body a uniform random rotation (2D: an angle, 3D:
            a uniform rotation); False keeps the shapes' orientation.
    """

    kind = "clumps"

    def __init__(self, shapes, rotate=True):
        if isinstance(shapes, Clump):
            shapes = [shapes]
        shapes = list(shapes)
        if not shapes or not all(isinstance(shape, Clump) for shape in shapes):
            raise ConfigurationError("Clumps needs one or more Clump shapes")
        if len({shape.dim for shape in shapes}) != 1:
            raise ConfigurationError("the clump shapes mix 2D and 3D")
        self.shapes = shapes
        self.rotate = bool(rotate)
        self.rmin = min(float(shape.radii.min()) for shape in shapes)
        self.rmax = max(float(shape.radii.max()) for shape in shapes)

    def sample(self, n, rng):
        """The radii of the particles of ``n`` bodies (2D draws)."""
        return self.sample_bodies(n, rng, self.shapes[0].dim).radii

    def sample_bodies(self, n, rng, dim=2):
        if dim != self.shapes[0].dim:
            raise ConfigurationError(
                f"the clumps are {self.shapes[0].dim}D, the deposit is {dim}D")
        choice = np.zeros(n, dtype=np.int64) if len(self.shapes) == 1 else \
            rng.integers(0, len(self.shapes), n)
        sizes = np.array([shape.n for shape in self.shapes])[choice]
        body = np.repeat(np.arange(n, dtype=np.int64), sizes)
        radii = np.concatenate([self.shapes[c].radii for c in choice]) if n else np.zeros(0)
        offsets = np.concatenate([self.shapes[c].offsets for c in choice]) if n \
            else np.zeros((0, dim))
        if self.rotate and n:
            offsets = _rotate(offsets, body, random_rotations(n, rng, dim))
        return BodyBatch(radii, offsets, body)

    def to_dict(self):
        return {"kind": self.kind, "shapes": [shape.to_dict() for shape in self.shapes],
                "rotate": self.rotate}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`."""
        return cls([Clump.from_dict(shape) for shape in data["shapes"]],
                   rotate=data.get("rotate", True))

    def __repr__(self):
        return f"Clumps({len(self.shapes)} shape(s), rotate={self.rotate})"


class ExplicitBodies(SizeDistribution):
    """Exactly the bodies of ``batch`` (a :class:`~btr.sizes.BodyBatch`), in
    order: a deposit of ``batch.n_bodies`` bodies. Offsets are recentred on
    each body's centre of mass.

    Args:
        batch: the bodies.
        rotate: rotate each body uniformly at random (default: as given).
        recentre: subtract each body's centre of mass from its offsets
            (False: they are relative to it already).
    """

    kind = "bodies"

    def __init__(self, batch, rotate=False, recentre=True):
        if not isinstance(batch, BodyBatch):
            raise ConfigurationError(f"not a body batch: {batch!r}")
        if batch.n_particles == 0:
            raise ConfigurationError("explicit bodies must not be empty")
        if not np.all(np.isfinite(batch.radii)) or np.any(batch.radii <= 0) \
                or not np.all(np.isfinite(batch.offsets)):
            raise ConfigurationError("explicit bodies need finite positive radii and "
                                     "finite offsets")
        body = batch.body
        dim = batch.dim
        offsets = np.array(batch.offsets, dtype=np.float64)
        if recentre:
            weights = _weights(batch.radii, dim)
            total = np.bincount(body, weights=weights)
            centre = np.stack([np.bincount(body, weights=weights * offsets[:, axis])
                               for axis in range(dim)], axis=1) / total[:, None]
            offsets = offsets - centre[body]
        self.batch = BodyBatch(batch.radii.copy(), offsets, body.copy())
        self.rotate = bool(rotate)
        self.rmin = float(batch.radii.min())
        self.rmax = float(batch.radii.max())

    def sample(self, n, rng):
        """The radii of the bodies' particles."""
        return self.sample_bodies(n, rng, self.batch.dim).radii

    def sample_bodies(self, n, rng, dim=2):
        batch = self.batch
        if n != batch.n_bodies:
            raise ConfigurationError(f"{batch.n_bodies} explicit bodies given for {n}")
        if dim != batch.dim:
            raise ConfigurationError(f"the bodies are {batch.dim}D, the deposit is {dim}D")
        offsets = batch.offsets
        if self.rotate:
            offsets = _rotate(offsets, batch.body, random_rotations(n, rng, dim))
        return BodyBatch(batch.radii, offsets, batch.body)

    def to_dict(self):
        return {"kind": self.kind, "radii": self.batch.radii.tolist(),
                "offsets": self.batch.offsets.tolist(), "body": self.batch.body.tolist(),
                "rotate": self.rotate}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`."""
        return cls(BodyBatch(data["radii"], np.array(data["offsets"], dtype=float).reshape(
            len(data["radii"]), -1), data["body"]), rotate=data.get("rotate", False),
            recentre=False)

    def __repr__(self):
        return (f"ExplicitBodies({self.batch.n_bodies} bodies, "
                f"{self.batch.n_particles} particles)")
