"""The cohesive nano-powder (paper, Sec. 5, Figs. 9-11): rigid clusters cut
into blocks and sedimented again, cycle after cycle.

A run starts from particles, or small rigid clusters of ``k`` particles,
rained into a box with walls (:class:`PowderStart`). One cycle
(:class:`PowderCycle`):

1. cut the packing into square (3D: cubic) blocks of side ``l`` on a grid
   whose origin is shifted by a uniform random offset in ``[0, l)`` along
   every axis; each particle belongs to the block of its centre, so an
   existing cluster that straddles a block edge is cut;
2. split each block into *fragments*: the connected parts of the contact
   graph of its particles (two particles touch when their gap is at most
   :data:`~btr.backend.tolerances.TOL_CONTACT` times their radius sum, the
   engine's tolerance);
3. empty the box and drop the fragments, in a uniformly random order, each
   as a rigid body with a uniformly random rotation (optionally keeping its
   orientation) and its centre of mass at a uniformly random horizontal
   position where the whole fragment fits between the walls.

Both operations draw everything (the grid offset, the order, the rotations,
the positions) from the simulation's random streams
(:meth:`Simulation.seed_sequence <btr.engine.simulation.Simulation.seed_sequence>`)
and record only their parameters, so :func:`btr.rerun` replays a powder run
bit for bit.

Initial clusters of ``k > 1`` particles are straight chains: ``k`` radii
drawn from the size distribution, centres on a line, each touching the
next (paper: "small clusters of 3"; a chain is the simplest shape that
exists for every ``k``; the reference runs of the design notes used chains).
"""
import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .._checks import count, positive_finite
from ..backend.jit import jit
from ..backend.tolerances import TOL_CONTACT
from ..containers import Box
from ..engine.clusters import surface_flags_2d
from ..engine.operations import DEFAULT_MAX_EVENTS, Deposit, Operation, ParticleState
from ..engine.simulation import Simulation
from ..errors import ConfigurationError
from ..neighbors import contact_pairs
from ..packing import Packing
from ..sizes import BodyBatch, Uniform
from ..sources import InsertionPoints

#: default block side, in mean diameters (paper, Sec. 5)
DEFAULT_BLOCK_DIAMETERS = 50.0
#: default radii (paper, Sec. 5)
DEFAULT_SIZES = (0.9, 1.1)
#: particles per chunk of the array operations on all particles (memory)
_CHUNK = 1 << 16


def block_index(positions, block, offset, origin=None):
    """The block of each particle: the cell of its centre on the grid of
    cubes (2D: squares) of side ``block`` whose lines pass through
    ``origin + offset``.

    Args:
        positions: ``(N, d)`` centres.
        block: side of the blocks (length units, > 0).
        offset: ``(d,)`` shift of the grid (length units).
        origin: ``(d,)`` a grid point before the shift (default 0).

    Returns:
        ``(N,)`` int64 block numbers, ``0..K-1`` in the lexicographic order
        of the cells that hold a particle.
    """
    positions = np.asarray(positions, dtype=np.float64)
    shift = np.asarray(offset, dtype=np.float64)
    if origin is not None:
        shift = shift + np.asarray(origin, dtype=np.float64)
    if positions.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    cells = np.floor((positions - shift) / block).astype(np.int64)
    _, index = np.unique(cells, axis=0, return_inverse=True)
    return index.ravel().astype(np.int64)


@jit
def _block_components(positions, radii, block, shift, tol, side, corner, shape, labels):
    """The fragments of :func:`fragment_labels` without a pair list: the
    particles sorted into cells of ``side`` (at least the largest contact
    distance) by a counting sort, every pair of neighbouring cells tested
    with the contact test of :func:`btr.neighbors.contact_pairs` (the same
    floating-point operations: ``sqrt(dx^2 + dy^2 (+ dz^2)) <= (r_i + r_j)
    (1 + tol)``), pairs in different blocks skipped, components joined by
    union-find; ``labels`` (N,) receives the fragment of each particle,
    numbered by its first particle. Returns the number of fragments.
    Memory: four int64 arrays of N (cells, order, parents) and one of the
    cells, instead of the pair arrays (about 10 numbers per pair)."""
    n = radii.shape[0]
    dim = positions.shape[1]
    cells = 1
    for axis in range(dim):
        cells *= shape[axis]
    cell_of = np.empty(n, dtype=np.int64)
    cell_start = np.zeros(cells + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        for axis in range(dim):
            c = c * shape[axis] + int((positions[i, axis] - corner[axis]) / side)
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(cells):
        cell_start[c + 1] += cell_start[c]
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell_of[i]
        order[cell_start[c]] = i
        cell_start[c] += 1
    # cell_start[c] is now the end of cell c: shift back to the starts
    for c in range(cells, 0, -1):
        cell_start[c] = cell_start[c - 1]
    cell_start[0] = 0
    parent = cell_of  # reused: the cells are not needed any more
    for i in range(n):
        parent[i] = i
    index = np.empty(3, dtype=np.int64)
    low = np.empty(3, dtype=np.int64)
    high = np.empty(3, dtype=np.int64)
    delta = np.empty(3)
    scale = 1.0 + tol
    for i in range(n):
        for axis in range(3):
            index[axis] = 0
            low[axis] = 0
            high[axis] = 0
        for axis in range(dim):
            index[axis] = int((positions[i, axis] - corner[axis]) / side)
            low[axis] = max(index[axis] - 1, 0)
            high[axis] = min(index[axis] + 1, shape[axis] - 1)
        for a in range(low[0], high[0] + 1):
            for b in range(low[1], high[1] + 1):
                for e in range(low[2], high[2] + 1):
                    if dim == 2:
                        c = a * shape[1] + b
                    else:
                        c = (a * shape[1] + b) * shape[2] + e
                    for slot in range(cell_start[c], cell_start[c + 1]):
                        j = order[slot]
                        if j <= i:
                            continue
                        square = 0.0
                        for axis in range(dim):
                            delta[axis] = positions[j, axis] - positions[i, axis]
                            square += delta[axis] * delta[axis]
                        if math.sqrt(square) > (radii[i] + radii[j]) * scale:
                            continue
                        same = True
                        for axis in range(dim):
                            if math.floor((positions[i, axis] - shift[axis]) / block) != \
                                    math.floor((positions[j, axis] - shift[axis]) / block):
                                same = False
                        if not same:
                            continue
                        # union: the larger root under the smaller, so that a
                        # root is its component's first particle
                        ri = i
                        while parent[ri] != ri:
                            parent[ri] = parent[parent[ri]]
                            ri = parent[ri]
                        rj = j
                        while parent[rj] != rj:
                            parent[rj] = parent[parent[rj]]
                            rj = parent[rj]
                        if ri != rj:
                            if ri < rj:
                                parent[rj] = ri
                            else:
                                parent[ri] = rj
    count_ = 0
    for i in range(n):
        root = i
        while parent[root] != root:
            root = parent[root]
        parent[i] = root
        if root == i:
            labels[i] = count_
            count_ += 1
        else:
            labels[i] = labels[root]
    return count_


def _lean_labels(positions, radii, block, shift, tol):
    """:func:`fragment_labels`'s labels from :func:`_block_components`."""
    n = radii.shape[0]
    dim = positions.shape[1]
    labels = np.empty(n, dtype=np.int64)
    if n == 0:
        return labels
    corner = positions.min(axis=0)
    extent = positions.max(axis=0) - corner
    # cells at least the largest contact distance, at most about N of them
    side = 2.0 * float(radii.max()) * (1.0 + tol) * (1.0 + 1e-9)
    side = max(side, float(np.prod(extent)) ** (1.0 / dim) / n ** (1.0 / dim))
    shape = (extent // side).astype(np.int64) + 1
    while int(np.prod(shape)) > 2 * n + 8:
        side *= 1.25
        shape = (extent // side).astype(np.int64) + 1
    _block_components(np.ascontiguousarray(positions), np.ascontiguousarray(radii),
                      float(block), np.ascontiguousarray(shift, dtype=np.float64), float(tol),
                      side, corner, shape, labels)
    return labels


def fragment_labels(positions, radii, container, block, offset, tol=TOL_CONTACT):
    """Cut a packing into blocks and each block into connected fragments.

    Args:
        positions: ``(N, d)`` centres; radii: ``(N,)``.
        container: the packing's container (for the contact search).
        block: side of the blocks (length units).
        offset: ``(d,)`` shift of the block grid.
        tol: relative gap tolerance of a contact.

    Returns:
        ``(labels (N,) int64, blocks (N,) int64)``: the fragment of each
        particle, numbered ``0..F-1`` in the order of each fragment's first
        particle, and the block of each particle. Every fragment lies in one
        block and is a maximal connected set of the contact graph restricted
        to its block.

    Example:
        >>> import numpy as np, btr
        >>> from btr.applications.powder import fragment_labels
        >>> centres = np.array([[1.0, 1.0], [3.0, 1.0], [9.0, 1.0], [11.0, 1.0]])
        >>> labels, blocks = fragment_labels(centres, np.ones(4), btr.Box(20.0), 10.0,
        ...                                  np.zeros(2))
        >>> labels.tolist(), blocks.tolist()
        ([0, 0, 1, 2], [0, 0, 0, 1])
    """
    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    n = radii.shape[0]
    blocks = block_index(positions, block, offset)
    if n == 0:
        return np.zeros(0, dtype=np.int64), blocks
    if not np.any(container.periods(positions.shape[1]) > 0):
        return _lean_labels(positions, radii, block, offset, tol), blocks
    i, j, *_ = contact_pairs(positions, radii, container, tol)
    keep = blocks[i] == blocks[j]
    i, j = i[keep], j[keep]
    graph = coo_matrix((np.ones(i.size, dtype=np.int8), (i, j)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    # number the fragments by their first particle (independent of SciPy's order)
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    return rank[inverse.ravel()], blocks


def random_rotations(count_, dim, rng):
    """``count_`` uniformly random rotation matrices, ``(count_, d, d)``
    (2D: an angle uniform in [0, 2 pi); 3D: a uniform unit quaternion)."""
    if dim == 2:
        angle = rng.uniform(0.0, 2.0 * math.pi, count_)
        c, s = np.cos(angle), np.sin(angle)
        return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=1)
    q = rng.standard_normal((count_, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    # in chunks (the same element-wise operations): the stacked temporaries
    # of all matrices at once were the initial deposit's largest (chains of 3)
    out = np.empty((count_, 3, 3))
    for start in range(0, count_, _CHUNK):
        w, x, y, z = q[start:start + _CHUNK].T
        out[start:start + _CHUNK] = np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ], axis=1)
    return out


def body_batch(positions, radii, body, rotations=None, in_place=False):
    """The bodies made of the given particles, as a :class:`~btr.sizes.BodyBatch`.

    Args:
        positions: ``(M, d)`` centres, the particles of a body contiguous.
        radii: ``(M,)``.
        body: ``(M,)`` body of each particle, ``0..B-1`` non-decreasing.
        rotations: ``(B, d, d)`` applied to each body about its centre of
            mass, or None.
        in_place: the offsets are written over ``positions`` (a float64
            array the caller gives up; the same values) instead of a new array.

    Returns:
        the batch (offsets from each body's centre of mass, weights r^d:
        area in 2D, volume in 3D) and the centres of mass ``(B, d)``.
    """
    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    body = np.asarray(body, dtype=np.int64)
    dim = positions.shape[1]
    n_bodies = int(body[-1]) + 1 if body.size else 0
    weight = radii ** dim
    total = np.bincount(body, weight, minlength=n_bodies)
    centre = np.stack([np.bincount(body, weight * positions[:, axis], minlength=n_bodies)
                       for axis in range(dim)], axis=1) / total[:, None]
    del weight
    # in chunks: the gathered centres and rotations of all particles at once
    # were the powder cycle's largest temporaries (5 and 9 numbers per particle)
    offsets = positions if in_place else np.empty_like(positions)
    for start in range(0, positions.shape[0], _CHUNK):
        part = slice(start, start + _CHUNK)
        offsets[part] = positions[part] - centre[body[part]]
        if rotations is not None:
            offsets[part] = np.einsum("mij,mj->mi", rotations[body[part]], offsets[part])
    return BodyBatch(radii, offsets, body), centre


def horizontal_extent(batch):
    """Per body and horizontal axis, the lowest and highest reach of its
    particles relative to its reference point: ``(lo (B, d-1), hi (B, d-1))``."""
    dim = batch.dim
    n_bodies = batch.n_bodies
    body = batch.body
    lo = np.full((n_bodies, dim - 1), np.inf)
    hi = np.full((n_bodies, dim - 1), -np.inf)
    for axis in range(dim - 1):
        np.minimum.at(lo[:, axis], body, batch.offsets[:, axis] - batch.radii)
        np.maximum.at(hi[:, axis], body, batch.offsets[:, axis] + batch.radii)
    return lo, hi


def fitted_positions(batch, extent, rng):
    """A uniformly random horizontal position for each body's reference point
    where all of its particles lie between the walls.

    Args:
        batch: the bodies (a :class:`~btr.sizes.BodyBatch`).
        extent: per horizontal axis ``(lo, hi)`` of the box.
        rng: NumPy Generator.

    Returns:
        ``(B,)`` in 2D, ``(B, 2)`` in 3D.

    Raises:
        ConfigurationError: a body is wider than the box.
    """
    lo, hi = horizontal_extent(batch)
    columns = []
    for axis, (wall_lo, wall_hi) in enumerate(extent):
        left = wall_lo - lo[:, axis]
        right = wall_hi - hi[:, axis]
        if np.any(right < left):
            worst = int(np.argmax(hi[:, axis] - lo[:, axis]))
            raise ConfigurationError(
                f"a fragment of {int(np.sum(batch.body == worst))} particles is "
                f"{hi[worst, axis] - lo[worst, axis]:.6g} wide, wider than the box "
                f"({wall_hi - wall_lo:.6g}): use smaller blocks or a wider box")
        columns.append(left + (right - left) * rng.random(left.shape[0]))
    return columns[0] if len(columns) == 1 else np.stack(columns, axis=1)


def _explicit_bodies(batch):
    """A's source of given bodies (kept orientation: the caller rotated them)."""
    from .. import ExplicitBodies

    return ExplicitBodies(batch, rotate=False)


def _drop(simulation, batch, source, max_events, progress, surface=True):
    """Deposit the bodies of ``batch`` at the points of ``source`` (a
    :class:`~btr.sources.InsertionPoints`: the callers let go of their own
    array of the points) into the (current) state of ``simulation`` with the
    engine's cluster deposit.

    Bodies of several particles go straight to
    :func:`btr.engine.clusters.deposit_bodies` with the streams and the
    recentred offsets a :class:`~btr.engine.operations.Deposit` of
    :class:`btr.ExplicitBodies` would use (the same packing; ``batch`` is
    used up: its offsets are recentred in place, then become the centres,
    its arrays the new state's); ``surface=False`` leaves a 2D state's surface flags to the
    caller (:func:`btr.engine.clusters.surface_flags_2d`). Returns the new
    state (also made the simulation's)."""
    from ..engine.clusters import deposit_bodies

    if batch.all_single:  # the single-particle engine, as a Deposit routes them
        Deposit(batch.n_bodies, _explicit_bodies(batch), source, max_events=max_events,
                progress=progress).apply(simulation)
        return simulation.state
    # recentred as btr.ExplicitBodies recentres (the same operations), in
    # place: its copy of the bodies would come on top of ours
    from ..clumps import _weights

    weights = _weights(batch.radii, batch.dim)
    total = np.bincount(batch.body, weights=weights)
    offsets = batch.offsets
    centre = np.stack([np.bincount(batch.body, weights=weights * offsets[:, axis])
                       for axis in range(batch.dim)], axis=1) / total[:, None]
    del weights
    for start in range(0, offsets.shape[0], _CHUNK):
        part = slice(start, start + _CHUNK)
        offsets[part] -= centre[batch.body[part]]
    del centre, total  # not held through the kernel's call
    simulation.paths = {}
    rng = np.random.default_rng(simulation.seed_sequence(0))
    engine_seed = simulation.seed_sequence(1).generate_state(1, dtype=np.uint64)[0]
    # the batch is given up (consume): onto the empty state its arrays are
    # the new state's, not copied (the copies were held through the kernel)
    state = deposit_bodies(simulation, simulation.state, batch, source, rng, engine_seed,
                           max_events, progress, surface=surface, consume=True)
    simulation.replace_state(state)
    simulation.last_engine = None
    return state


def chains(k, n, sizes, rng, dim):
    """``n`` particles as straight chains of ``k`` touching particles (the
    last chain shorter when ``k`` does not divide ``n``), each uniformly
    randomly rotated, as a :class:`~btr.sizes.BodyBatch`."""
    radii = sizes.sample(n, rng)
    body = np.arange(n, dtype=np.int64) // k
    positions = np.zeros((n, dim))
    if n:
        step = radii.copy()
        step[1:] += radii[:-1]
        step[np.arange(n) % k == 0] = 0.0
        along = np.cumsum(step)
        first = np.flatnonzero(np.arange(n) % k == 0)
        along -= np.repeat(along[first], np.diff(np.append(first, n)))
        positions[:, 0] = along
        del step, along, first  # not held through the rotations
    n_bodies = int(body[-1]) + 1 if n else 0
    batch, _ = body_batch(positions, radii, body, random_rotations(n_bodies, dim, rng),
                          in_place=True)
    return batch


class PowderStart(Operation):
    """The powder's initial deposit: ``n`` particles, single (``k = 1``) or
    as straight chains of ``k``, rained at uniform positions into the box.

    Args:
        n: number of particles.
        k: particles per initial cluster (>= 1).
        rmin, rmax: radii uniform in ``(rmin, rmax)``.
        max_events: bound on the events of one body.
        progress: progress bar (not recorded).
    """

    name = "powder_start"
    runtime_options = ("progress",)

    def __init__(self, n, k=3, rmin=DEFAULT_SIZES[0], rmax=DEFAULT_SIZES[1],
                 max_events=DEFAULT_MAX_EVENTS, progress=False):
        self.n = count(n, "particle count")
        self.k = count(k, "initial cluster size", minimum=1)
        self.sizes = Uniform(rmin, rmax)
        self.max_events = count(max_events, "max_events", minimum=1)
        self.progress = bool(progress)

    def to_dict(self):
        return {"name": self.name, "n": self.n, "k": self.k, "rmin": self.sizes.rmin,
                "rmax": self.sizes.rmax, "max_events": self.max_events}

    @classmethod
    def _from_parameters(cls, data, **options):
        return cls(data["n"], data["k"], data["rmin"], data["rmax"],
                   data.get("max_events", DEFAULT_MAX_EVENTS), **options)

    def apply(self, simulation):
        done = PowderStart(self.n, self.k, self.sizes.rmin, self.sizes.rmax, self.max_events)
        if self.k == 1:
            # single particles: the ordinary rain (the same draws as a deposit)
            Deposit(self.n, self.sizes, max_events=self.max_events,
                    progress=self.progress).apply(simulation)
            return done
        rng = np.random.default_rng(simulation.seed_sequence(0))
        batch = chains(self.k, self.n, self.sizes, rng, simulation.dim)
        extent = simulation.container.lateral_extent(simulation.dim)
        source = InsertionPoints(fitted_positions(batch, extent, rng))
        new = _drop(simulation, batch, source, self.max_events, self.progress, surface=False)
        if simulation.dim == 2 and new.surface is None:
            # the flags' scratch once the bodies are gone (the powder's peak
            # memory was here, with the bodies and the kernel's arrays)
            del batch, source
            new.surface = surface_flags_2d(simulation.container, new.positions, new.radii,
                                           new.probe)
        return done


class _SavedState:
    """A :class:`~btr.engine.operations.ParticleState` held compactly, for a
    cycle to restore it when its drop fails: the integer arrays as int32
    where their values fit (supports and body supports are particle indices
    or small negative markers), the bodies as the first row of each body
    (int32 where they fit), the surface flags as bits; given the drop order
    ``rows`` (the state's row of each particle of the batch) and the
    batch's ``radii`` (the state's radii in that order, left unchanged by
    the drop), the radii as ``rows`` in int32 instead of a copy.
    :meth:`restore` gives the same arrays (values, dtypes, shapes).

    Example:
        >>> import numpy as np
        >>> from btr.engine.operations import ParticleState
        >>> state = ParticleState(np.zeros((3, 2)), np.ones(3), np.array([[-1, -2], [0, -1],
        ...                       [0, 1]]), np.array([0, 0, 1]),
        ...                       np.array([[[0, -1], [1, -2]], [[2, 0], [-1, -1]]]),
        ...                       np.zeros(3, dtype=bool))
        >>> back = _SavedState(state).restore()
        >>> back.supports.dtype, np.array_equal(back.bodies, state.bodies)
        (dtype('int64'), True)
    """

    def __init__(self, state, rows=None, radii=None):
        fits = state.n < np.iinfo(np.int32).max
        self.positions = state.positions
        self.radii = state.radii
        self.rows = None
        if rows is not None and radii is not None:
            self.radii = radii
            self.rows = _narrowed(np.asarray(rows, dtype=np.int64), fits)
        self.surface = state.surface
        self.surface_packed = state.surface is not None and state.surface.dtype == np.bool_ \
            and state.surface.ndim == 1
        if self.surface_packed:
            self.surface = np.packbits(state.surface)
        self.probe = state.probe
        self.ids = state.ids
        self.supports = _narrowed(state.supports, fits)
        self.body_supports = None if state.body_supports is None else \
            _narrowed(state.body_supports, fits)
        self.n = state.n
        self.body_starts = None
        if state.bodies is not None:
            # bodies rise in steps of 0 or 1: the rows where a body starts
            self.body_starts = _narrowed(np.flatnonzero(np.diff(state.bodies)) + 1, fits)
        self.has_bodies = state.bodies is not None

    def restore(self):
        """The state as it was (a new :class:`ParticleState`)."""
        bodies = None
        if self.has_bodies:
            bodies = np.zeros(self.n, dtype=np.int64)
            bodies[self.body_starts] = 1
            np.cumsum(bodies, out=bodies)
        radii = self.radii
        if self.rows is not None:
            radii = np.empty(self.n)
            radii[self.rows] = self.radii
        surface = self.surface
        if self.surface_packed:
            surface = np.unpackbits(surface, count=self.n).astype(np.bool_)
        return ParticleState(self.positions, radii, self.supports.astype(np.int64),
                             bodies, None if self.body_supports is None
                             else self.body_supports.astype(np.int64),
                             surface, self.probe, self.ids)


def _narrowed(values, fits):
    """``values`` (int64) as int32 when ``fits``, else as they are."""
    return values.astype(np.int32) if fits else values


class PowderCycle(Operation):
    """One fragmentation cycle: cut the packing into blocks and fragments,
    empty the box, drop the fragments in random order (see the module).

    Args:
        block: side of the blocks (length units).
        rotate: give each fragment a uniformly random rotation (False: keep
            its orientation).
        max_events: bound on the events of one fragment.
        progress: progress bar (not recorded).
        restore: keep the old state (compactly, about 50 bytes a particle,
            held through the drop) to restore it if the drop fails; False: a
            failed drop leaves the simulation empty (not recorded; the
            command line, which stops on the error, and whose checkpoint
            holds the last finished cycle).

    After :meth:`apply`, the returned operation carries (not recorded)
    ``fragment_sizes``, ``(F,)`` particles per fragment in drop order, and
    ``offset``, the grid shift ``(d,)``.
    """

    name = "powder_cycle"
    runtime_options = ("progress", "restore")

    def __init__(self, block, rotate=True, max_events=DEFAULT_MAX_EVENTS, progress=False,
                 restore=True):
        self.block = positive_finite(block, "block side")
        self.rotate = bool(rotate)
        self.max_events = count(max_events, "max_events", minimum=1)
        self.progress = bool(progress)
        self.restore = bool(restore)
        self.fragment_sizes = None
        self.offset = None

    def to_dict(self):
        return {"name": self.name, "block": self.block, "rotate": self.rotate,
                "max_events": self.max_events}

    @classmethod
    def _from_parameters(cls, data, **options):
        return cls(data["block"], data.get("rotate", True),
                   data.get("max_events", DEFAULT_MAX_EVENTS), **options)

    def apply(self, simulation):
        state = simulation.state
        dim = simulation.dim
        if state.n and self.block < 2.0 * float(state.radii.max()):
            raise ConfigurationError(
                f"block side {self.block:g} is smaller than the largest particle "
                f"(diameter {2.0 * float(state.radii.max()):g})")
        rng = np.random.default_rng(simulation.seed_sequence(0))
        offset = rng.uniform(0.0, self.block, dim)
        positions, radii = state.positions, state.radii
        if not self.restore:
            # nothing else of the old state is needed: its supports and bodies
            # go before the fragments are cut (memory)
            simulation.replace_state(ParticleState.empty(dim))
            state = None
        if np.any(simulation.container.periods(dim) > 0):
            labels, _ = fragment_labels(positions, radii, simulation.container, self.block,
                                        offset)
        else:  # the same labels without the blocks and the pair list (memory)
            labels = _lean_labels(positions, radii, self.block, offset, TOL_CONTACT)
        n_fragments = int(labels.max()) + 1 if labels.size else 0
        order = rng.permutation(n_fragments)
        rank = np.empty(n_fragments, dtype=np.int64)
        rank[order] = np.arange(n_fragments)
        # particles by drop order, within a fragment by their index (a stable
        # sort: the order of np.lexsort((arange, key)) without its arrays)
        body = rank[labels]
        del labels
        rows = np.argsort(body, kind="stable")
        body = body[rows]
        rotations = random_rotations(n_fragments, dim, rng) if self.rotate else None
        moved, moved_radii = positions[rows], radii[rows]
        if not self.restore:
            # the gathered copies are all that is left of them
            del positions, radii
            rows = None
        # the offsets over the gathered positions (no second array of them)
        batch, _ = body_batch(moved, moved_radii, body, rotations, in_place=True)
        del moved, moved_radii
        source = InsertionPoints(fitted_positions(batch, simulation.container.lateral_extent(dim),
                                                  rng))
        done = PowderCycle(self.block, self.rotate, self.max_events)
        done.fragment_sizes = np.bincount(body, minlength=n_fragments)
        done.offset = offset
        del body  # the batch's (given up in the drop)
        if n_fragments == 0:
            return done
        # the old state is kept only to restore it if the drop fails: in a
        # compact form (memory: it is held through the cluster kernel's call;
        # its radii are the batch's in the order ``rows``)
        saved = _SavedState(state, rows, batch.radii) if self.restore else None
        del rows
        simulation.replace_state(ParticleState.empty(dim))
        del state
        if self.restore:
            del positions, radii
        try:
            new = _drop(simulation, batch, source, self.max_events, self.progress,
                        surface=False)
        except BaseException:
            if saved is not None:
                simulation.replace_state(saved.restore())
            raise
        if dim == 2 and new.surface is None:
            # the flags' scratch once the old state and the bodies are gone
            del saved, batch, source
            new.surface = surface_flags_2d(simulation.container, new.positions, new.radii,
                                           new.probe)
        return done


def strip_fraction(packing, mean_height):
    """The paper's packing fraction from the mean height: ``N pi <R^2> /
    (L <h>)`` in 2D, ``N (4/3) pi <R^3> / (L D <h>)`` in 3D."""
    extent = packing.container.for_dim(packing.dim).lateral_extent(packing.dim)
    cross = 1.0
    for lo, hi in extent:
        cross *= float(hi - lo)
    radii = packing.radii
    if packing.dim == 2:
        solid = math.pi * float(np.sum(radii ** 2))
    else:
        solid = 4.0 / 3.0 * math.pi * float(np.sum(radii ** 3))
    return solid / (cross * mean_height)


def cycle_record(packing, cycle, fragment_sizes, seconds):
    """The per-cycle record of the powder's table (JSON-ready dict)."""
    from ..analysis import SurfaceHeight
    from ..analysis.packing_fraction import window_fraction
    from ..analysis.report import BULK_MARGIN_DIAMETERS
    from ..analysis.windows import bulk_window

    height = SurfaceHeight().compute(packing).mean_height
    sizes, counts = np.unique(np.asarray(fragment_sizes, dtype=np.int64), return_counts=True)
    bulk = None
    if packing.n:
        # bulk_summary's fraction, without its contact counts (a pair list
        # of the whole packing: the largest array of a cycle's record) and
        # without PackingFraction's height profile (a sorted copy of the heights)
        window = bulk_window(packing, BULK_MARGIN_DIAMETERS)
        fraction = None if window is None else window_fraction(packing, window)
        bulk = float(fraction) if fraction is not None and math.isfinite(fraction) else None
    return {"cycle": int(cycle), "mean_height": float(height),
            "packing_fraction": strip_fraction(packing, height),
            "packing_fraction_bulk": bulk,
            "n_fragments": int(np.size(fragment_sizes)),
            "fragment_sizes": {str(int(s)): int(c) for s, c in zip(sizes, counts)},
            "seconds": float(seconds)}


class Powder:
    """The nano-powder's fragmentation cycles (paper, Sec. 5).

    Args:
        n: number of particles.
        width: distance between the walls (length units).
        depth: 3D: the box's depth along y (default: ``width``).
        dim: 2 or 3.
        sizes: ``(rmin, rmax)``, radii uniform between them.
        block: side of the blocks in mean diameters (``rmin + rmax``).
        initial_cluster: particles per initial cluster (1: single particles).
        rotate: drop each fragment with a random rotation (False: keep it).
        seed: the seed of every random draw.
        max_events: bound on the events of one body.

    Attributes:
        simulation: the :class:`~btr.engine.simulation.Simulation`.
        table: the per-cycle records (cycle 0: the initial deposit), each a
            dict: ``cycle``, ``mean_height`` (strip method), ``packing_fraction``
            (:func:`strip_fraction`), ``packing_fraction_bulk``
            (:func:`btr.analysis.bulk_summary`), ``n_fragments`` and
            ``fragment_sizes`` ({size: count} of the bodies dropped in that
            cycle; cycle 0: the initial clusters), ``seconds``.
    """

    def __init__(self, n, width, depth=None, dim=2, sizes=DEFAULT_SIZES,
                 block=DEFAULT_BLOCK_DIAMETERS, initial_cluster=3, rotate=True, seed=0,
                 max_events=DEFAULT_MAX_EVENTS):
        self.n = count(n, "particle count")
        if dim not in (2, 3):
            raise ConfigurationError(f"dim must be 2 or 3, got {dim!r}")
        self.dim = dim
        self.width = positive_finite(width, "width")
        self.depth = None if depth is None else positive_finite(depth, "depth")
        if dim == 2 and depth is not None:
            raise ConfigurationError("a depth is for 3D boxes only")
        try:
            rmin, rmax = (float(value) for value in sizes)
        except (TypeError, ValueError):
            raise ConfigurationError("sizes must be (rmin, rmax)") from None
        self.sizes = Uniform(rmin, rmax)
        self.block = positive_finite(block, "block side (diameters)")
        if isinstance(initial_cluster, bool) or not isinstance(initial_cluster, (int, np.integer)) \
                or initial_cluster < 1:
            raise ConfigurationError(
                f"initial cluster size must be a whole number >= 1, got {initial_cluster!r}")
        self.initial_cluster = int(initial_cluster)
        self.rotate = bool(rotate)
        self.seed = count(seed, "seed")
        self.max_events = count(max_events, "max_events", minimum=1)
        if self.block_length < 2.0 * self.sizes.rmax:
            raise ConfigurationError(
                f"block side {self.block_length:g} is smaller than the largest particle "
                f"(diameter {2.0 * self.sizes.rmax:g})")
        narrowest = min(self.width, self.depth or self.width)
        # a block's fragment can span its diagonal plus a diameter
        reach = self.block_length * math.sqrt(dim) + 2.0 * self.sizes.rmax
        if reach > narrowest:
            raise ConfigurationError(
                f"fragments of blocks of side {self.block_length:g} can be {reach:.6g} wide, "
                f"wider than the box ({narrowest:g}): use smaller blocks or a wider box")
        chain = self.initial_cluster * 2.0 * self.sizes.rmax
        if self.initial_cluster > 1 and chain > narrowest:
            raise ConfigurationError(
                f"initial clusters of {self.initial_cluster} particles are up to {chain:g} "
                f"long, longer than the box is wide ({narrowest:g})")
        container = Box(self.width, self.depth)
        self.simulation = Simulation(container, seed=self.seed, dim=dim)
        self.table = []
        self._cycles_done = -1
        self._last_sizes = None

    @classmethod
    def continued(cls, packing):
        """The powder run saved in ``packing`` (a file of :attr:`packing`),
        ready to continue its cycles: ``run(k)`` then gives, bit for bit,
        the packing of the run in one go with ``k`` more cycles (its
        operations are kept, so each cycle draws from the streams it would
        have had; the table goes on; its ``seconds`` are new timings).

        Raises:
            ConfigurationError: ``packing`` is not a powder packing, or does
                not fit its own record.
        """
        meta = packing.meta
        record = meta.get("powder")
        if not isinstance(record, dict) or not isinstance(record.get("config"), dict) \
                or not isinstance(record.get("table"), list) or not record["table"]:
            raise ConfigurationError("not a powder packing (no powder record in its metadata)")
        config = record["config"]
        operations = meta.get("operations") or []
        names = [op.get("name") for op in operations if isinstance(op, dict)]
        cycles = len(record["table"]) - 1
        if names != [PowderStart.name] + [PowderCycle.name] * cycles:
            raise ConfigurationError(
                f"the powder record ({cycles} cycles) does not match the file's operations "
                f"({', '.join(map(str, names)) or 'none'})")
        try:
            max_events = int(operations[-1].get("max_events", DEFAULT_MAX_EVENTS))
            powder = cls(config["n"], config["width"], depth=config["depth"],
                         dim=config["dim"], sizes=(config["rmin"], config["rmax"]),
                         block=config["block"], initial_cluster=config["initial_cluster"],
                         rotate=config["rotate"], seed=config["seed"], max_events=max_events)
        except (KeyError, TypeError, ValueError) as error:
            raise ConfigurationError(f"the powder record is incomplete: {error}") from None
        if packing.dim != powder.dim or packing.n != powder.n or \
                packing.container != powder.simulation.container:
            raise ConfigurationError(
                f"the packing ({packing.n} particles, {packing.dim}D, {packing.container!r}) "
                f"is not the one its powder record describes")
        simulation = powder.simulation
        radii = np.array(packing.radii)
        simulation.replace_state(ParticleState(
            np.array(packing.positions), radii, np.array(packing.supports),
            np.array(packing.bodies), np.array(packing.body_supports),
            np.array(packing.surface) if powder.dim == 2 else None,
            float(radii.min()) if radii.size else None))
        # the operations so far: they key the streams of the next cycles
        simulation._operations = [Operation.from_dict(op) for op in operations]
        powder.table = [dict(row) for row in record["table"]]
        powder._cycles_done = cycles
        return powder

    @property
    def block_length(self):
        """Side of the blocks in length units."""
        return self.block * (self.sizes.rmin + self.sizes.rmax)

    @property
    def cycles_done(self):
        """Cycles carried out so far (-1 before the initial deposit)."""
        return self._cycles_done

    @property
    def packing(self):
        """The current :class:`~btr.packing.Packing`; its metadata also holds
        ``powder``: the configuration and the per-cycle table."""
        packing = self.simulation.packing
        meta = dict(packing.meta, powder={"config": self.config(), "table": list(self.table)})
        return Packing(packing.positions, packing.radii, packing.supports, meta,
                       packing.surface, bodies=packing.bodies,
                       body_supports=packing.body_supports)

    def config(self):
        """The configuration as a JSON-ready dict."""
        return {"n": self.n, "width": self.width, "depth": self.depth, "dim": self.dim,
                "rmin": self.sizes.rmin, "rmax": self.sizes.rmax, "block": self.block,
                "block_length": self.block_length, "initial_cluster": self.initial_cluster,
                "rotate": self.rotate, "seed": self.seed}

    def run(self, cycles, progress=False, observer=None, restore=True):
        """The initial deposit (on the first call) and ``cycles`` cycles.

        Args:
            cycles: number of cycles (>= 0); a later call continues.
            progress: a progress bar over the cycles on standard error.
            observer: called as ``observer(record, packing)`` after the
                initial deposit and after every cycle.
            restore: a cycle whose drop fails restores the packing it
                started from (it keeps a compact copy of it through the drop,
                about 50 bytes a particle); False: it leaves the simulation
                empty (for a caller that stops on the error: ``btr powder``).

        Returns:
            self.
        """
        cycles = count(cycles, "cycle count")
        steps = cycles + (1 if self._cycles_done < 0 else 0)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=steps, unit="cycle", desc="powder", leave=False)
        try:
            for _ in range(steps):
                start = time.perf_counter()
                if self._cycles_done < 0:
                    operation = PowderStart(self.n, self.initial_cluster, self.sizes.rmin,
                                            self.sizes.rmax, self.max_events)
                    self.simulation.apply(operation)
                    k = self.initial_cluster
                    sizes = np.full(self.n // k, k, dtype=np.int64)
                    if self.n % k:
                        sizes = np.append(sizes, self.n % k)
                else:
                    self.simulation.apply(PowderCycle(self.block_length, self.rotate,
                                                      self.max_events, restore=restore))
                    sizes = self.simulation.operations[-1].fragment_sizes
                seconds = time.perf_counter() - start
                self._cycles_done += 1
                packing = self.simulation.packing
                record = cycle_record(packing, self._cycles_done, sizes, seconds)
                self.table.append(record)
                if observer is not None:
                    observer(record, packing)
                del packing  # not held through the next cycle (memory)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(phi=f"{record['packing_fraction']:.3f}")
        finally:
            if bar is not None:
                bar.close()
        return self
