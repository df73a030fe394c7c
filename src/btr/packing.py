"""The :class:`Packing`: particles in deposition order, the bodies they form,
and its file format.

File format (``.npz``, written without pickle, read with ``allow_pickle=False``),
version 2:

=========================  =================  ====================================
array                      shape / dtype      meaning
=========================  =================  ====================================
``positions``              (N, d) float64     centres, vertical axis last, in body
                                              order
``radii``                  (N,) float64       radii
``supports``               (N, d) int64       what each particle rests on: particle
                                              indices, or negative markers
                                              (:mod:`btr.backend.codes`)
``surface``                (N,) bool          still touchable by a further particle;
                                              a 3D file may hold instead
``surface_probe``          () float64         the probe radius of flags not yet
                                              computed (they are computed from
                                              it when first needed)
``bodies``                 (N,) int64         the body of each particle (see
                                              below); only when a body has
                                              several particles
``body_supports``          (B, d, 2) int64    the d contacts that hold each
                                              body; as ``bodies``
``clusters``               (N,) int64         with ``bodies`` (rigid clusters):
                                              the same as ``bodies``
``initial_positions``,     as above, N0 rows  the particles the run started from
``initial_radii``,                            (only when there were any; all
``initial_supports``,                         four or none, and the two body
``initial_surface``,                          arrays when a body of them has
``initial_bodies``,                           several particles;
``initial_body_supports``                     ``initial_surface_probe`` instead
                                              of ``initial_surface``)
``ids`` (optional)         (N,) int64         identity of each particle where an
                                              operation reorders them (the drum)
``meta``                   () str             JSON: format, version, container,
                                              seed, operations
=========================  =================  ====================================

Bodies: ``bodies`` numbers the bodies ``0..B-1`` in deposition order; it
starts at 0 and rises in steps of 0 or 1 along the rows, so the particles of
a body are contiguous and the bodies follow each other in order. A body is
one particle, or a rigid cluster of several.

Body supports: ``body_supports[b, k] = (particle, support)`` is the k-th of
the d contacts that hold body b: ``particle`` a row of body b, ``support``
the particle (of another body) or boundary marker it rests on. Unused slots
are ``(-1, -1)`` (:data:`btr.backend.codes.NONE`); a sphere on the floor has
``((i, -2), (-1, -1), (-1, -1))``. For a one-particle body they are the
entries of its ``supports`` row other than -1, in order, each with the
particle's own index beside it (:func:`body_supports_from_supports`).

Storage: the members are uncompressed (``ZIP_STORED``, as ``np.savez``
writes them), written in place from the arrays, derived ones in blocks
(:mod:`btr.io.npz`), each member's data 64-byte aligned; :func:`load` can
memory-map them (``mmap``), and reads compressed members of older files by
decompressing them. Integer members may be int32 or int64. For a packing of
single particles ``bodies`` (0..N-1) and ``body_supports`` (derived from
``supports``) are not kept in memory (:attr:`Packing.all_single`).

Version-3 files (written since the 10^8-particle runs) leave ``bodies`` and
``body_supports`` out when every body is one particle: they only restate
the row index and ``supports`` (40 of a 2D file's 81 bytes a disk), and the
packing derives them when asked. Version-2 files (which always hold them)
and version-1 files (without them and the initial arrays: every particle
is its own body, and the initial particles are the first
``initial_count`` rows, what :func:`btr.rerun` then starts from) still
load.

Surface flags in 3D cost more than the deposit that makes them (an exact
coverage test of every sphere), and most uses of a file never read them: a
3D packing whose flags were never asked for is saved with ``surface_probe``
(the radius of the probe sphere) instead of ``surface``, and the loaded
packing computes the flags from it on first use. Files with ``surface``
load as before; a 3D file with neither computes them with its smallest
radius as the probe.
"""
import json
import os

import numpy as np

from ._atomic import atomic_open
from .backend import codes
from .containers import container_from_dict
from .errors import PackingFileError
from .io.npz import Member, read_npz, read_rows, write_npz

FORMAT_NAME = "btr-packing"
FORMAT_VERSION = 3
#: the versions :func:`load` reads
READABLE_VERSIONS = (1, 2, 3)
#: files of at least this many bytes are memory-mapped by :func:`load` by default
MMAP_THRESHOLD = 1 << 28
#: the arrays of the initial particles in a version-2 file, by attribute
_INITIAL_ARRAYS = ("positions", "radii", "supports", "surface", "bodies", "body_supports")
#: those a version-3 file leaves out when every initial body is one particle
_BODY_ARRAYS = ("bodies", "body_supports")


def body_supports_from_supports(supports, bodies, start=0):
    """The per-body supports that the per-particle ``supports`` imply.

    For each body, the entries of its particles' ``supports`` rows that are
    not :data:`~btr.backend.codes.NONE` and not a particle of the same body,
    in row order, each beside the row it belongs to; the first ``d`` fill
    the body's slots, the rest of the ``d`` slots are ``(NONE, NONE)``. A
    one-particle body ``i`` gets ``(i, s)`` for each entry ``s`` of its row
    that is not NONE, in order.

    Args:
        supports: ``(N, d)`` int64, particle indices or markers.
        bodies: ``(N,)`` int64 body of each particle (contiguous, in order).
        start: derive only for the bodies from row ``start`` on (a row where
            a body begins); support entries still refer to all N rows.

    Returns:
        ``(B - bodies[start], d, 2)`` int64 (``(B, d, 2)`` for ``start = 0``).
    """
    supports = np.asarray(supports, dtype=np.int64)
    bodies = np.asarray(bodies, dtype=np.int64)
    n, dim = supports.shape
    first_body = int(bodies[start]) if start < n else (int(bodies[-1]) + 1 if n else 0)
    n_bodies = (int(bodies[-1]) + 1 if n else 0) - first_body
    out = np.full((n_bodies, dim, 2), codes.NONE, dtype=np.int64)
    if start >= n:
        return out
    rows = np.repeat(np.arange(start, n), dim)
    entries = supports[start:].ravel()
    own = np.zeros(entries.shape, dtype=bool)
    particle = entries >= 0
    own[particle] = bodies[entries[particle]] == bodies[rows[particle]]
    keep = (entries != codes.NONE) & ~own
    rows, entries = rows[keep], entries[keep]
    body = bodies[rows] - first_body
    # rank of each kept entry within its body (rows are sorted, so bodies are)
    rank = np.arange(body.size) - np.searchsorted(body, body, side="left")
    slot = rank < dim
    out[body[slot], rank[slot], 0] = rows[slot]
    out[body[slot], rank[slot], 1] = entries[slot]
    return out


#: rows per block of the checks and of writing derived arrays: bounded
#: temporaries (a few tens of MB) whatever the size of the packing
BLOCK_ROWS = 1 << 16


def blocks(n, size=BLOCK_ROWS):
    """The ``(start, stop)`` row ranges that cover ``0..n-1`` in blocks of
    ``size`` rows (none for ``n = 0``)."""
    return [(start, min(n, start + size)) for start in range(0, n, size)]


def _check_bodies(bodies, n):
    if bodies.shape != (n,):
        raise PackingFileError("bodies must have shape (N,)")
    if n and bodies[0] != 0:
        raise PackingFileError(
            "bodies must start at 0 and rise in steps of 0 or 1 (each body contiguous)")
    for start, stop in blocks(n):
        # each block overlaps the previous by one row: every step is checked once
        step = np.diff(read_rows(bodies, max(start - 1, 0), stop))
        if np.any(step < 0) or np.any(step > 1):
            raise PackingFileError(
                "bodies must start at 0 and rise in steps of 0 or 1 (each body contiguous)")


def _check_body_supports(body_supports, bodies, n, dim):
    """Check ``body_supports`` (B, d, 2) against ``bodies`` (N,), or None for
    the implicit ``0..N-1``; in blocks of bodies."""
    n_bodies = n if bodies is None else (int(bodies[-1]) + 1 if n else 0)
    if body_supports.shape != (n_bodies, dim, 2):
        raise PackingFileError(f"body_supports must have shape (B, d, 2) = ({n_bodies}, {dim}, 2)")
    for start, stop in blocks(n_bodies):
        block = read_rows(body_supports, start, stop)
        particle, support = block[..., 0], block[..., 1]
        unused = particle == codes.NONE
        if np.any(unused != (support == codes.NONE)):
            raise PackingFileError("body_supports: a slot is either (-1, -1) or fully used")
        used = ~unused
        owner = np.broadcast_to(np.arange(start, stop)[:, None], particle.shape)[used]
        holding = particle[used]
        if np.any((holding < 0) | (holding >= n)):
            raise PackingFileError("body_supports: a holding particle is not of its body")
        holder_body = holding if bodies is None else bodies[holding]
        if np.any(holder_body != owner):
            raise PackingFileError("body_supports: a holding particle is not of its body")
        rests = support[used]
        if rests.size and (rests.max() >= n or rests.min() < codes.LOWEST_MARKER):
            raise PackingFileError(
                f"body_supports must rest on particle indices < N or markers "
                f"-1..{codes.LOWEST_MARKER}")
        on_particle = rests[rests >= 0]
        rest_body = on_particle if bodies is None else bodies[on_particle]
        if np.any(rest_body == owner[rests >= 0]):
            raise PackingFileError("body_supports: a body rests on one of its own particles")


def single_body_supports(supports, start=0):
    """:func:`body_supports_from_supports` for rows of one-particle bodies:
    body ``start + k`` is row ``start + k`` of the packing, ``supports`` its
    rows ``(M, d)``.

    Returns:
        ``(M, d, 2)`` int64: for each row its entries other than NONE, in
        order, each beside the row's index; the other slots ``(NONE, NONE)``.
    """
    supports = np.asarray(supports, dtype=np.int64)
    m, dim = supports.shape
    out = np.full((m, dim, 2), codes.NONE, dtype=np.int64)
    used = supports != codes.NONE
    # the slot of each used entry: how many used entries precede it in its row
    slot = np.cumsum(used, axis=1) - 1
    rows, columns = np.nonzero(used)
    slots = slot[rows, columns]
    out[rows, slots, 0] = rows + start
    out[rows, slots, 1] = supports[rows, columns]
    return out


class Packing:
    """A static packing of disks (2D) or spheres (3D), made of bodies.

    Args:
        positions: centres, shape ``(N, d)``, vertical coordinate last.
        radii: shape ``(N,)``.
        supports: shape ``(N, d)``: for each particle the particles (index
            ``>= 0``) or boundaries (negative markers) it rests on.
        meta: JSON-serialisable dict with at least ``container``.
        surface: optional boolean array ``(N,)``: particles a further
            particle could still touch; or a function without arguments
            that returns it, called when the flags are first needed (3D
            packings compute them on demand, see
            :func:`btr.engine.surface3d.touchable`).
        surface_probe: optional probe radius of 3D flags not given: with
            ``surface`` None they are computed on first use by
            :func:`~btr.engine.surface3d.touchable` with this probe, and
            :meth:`save` stores the probe instead of flags it has not
            computed.
        bodies: optional ``(N,)`` int64, the body of each particle (the
            module docstring gives the layout); default: every particle its
            own body, ``0..N-1``.
        body_supports: optional ``(B, d, 2)`` int64, the contacts holding
            each body; default: derived from ``supports``
            (:func:`body_supports_from_supports`).
        initial: optional Packing, the particles the run started from (in
            the same container), kept so that :func:`btr.rerun` can start
            from them after operations have moved particles.
        ids: optional ``(N,)`` int64 distinct identities of the particles, for
            runs that reorder them (the drum stores its particles in the
            order of their last redeposition); default: the row index.

    Raises:
        PackingFileError: the arrays are inconsistent.
    """

    def __init__(self, positions, radii, supports, meta, surface=None, bodies=None,
                 body_supports=None, initial=None, ids=None, surface_probe=None):
        self._positions = np.ascontiguousarray(positions, dtype=np.float64)
        self._radii = np.ascontiguousarray(radii, dtype=np.float64)
        self._supports = np.ascontiguousarray(supports, dtype=np.int64)
        n = self._radii.shape[0]
        if self._positions.ndim != 2 or self._positions.shape[0] != n \
                or self._positions.shape[1] not in (2, 3):
            raise PackingFileError(f"positions must have shape (N, 2) or (N, 3) with N = {n}")
        if self._supports.shape != self._positions.shape:
            raise PackingFileError("supports must have the same shape as positions")
        if self._radii.ndim != 1:
            raise PackingFileError("radii must be a one-dimensional array")
        # in blocks: no temporary of N entries (the arrays may be memory-mapped)
        for start, stop in blocks(n):
            # read, not faulted in, from a mapped file (read_rows)
            block_radii = read_rows(self._radii, start, stop)
            if not (np.all(np.isfinite(block_radii)) and np.all(block_radii > 0)
                    and np.all(np.isfinite(read_rows(self._positions, start, stop)))):
                raise PackingFileError("radii must be finite and positive, positions finite")
            rows = read_rows(self._supports, start, stop)
            if rows.size and (rows.max() >= n or rows.min() < codes.LOWEST_MARKER):
                raise PackingFileError(
                    f"supports must be particle indices < N or markers "
                    f"-1..{codes.LOWEST_MARKER}")
        # None: every particle its own body (the implicit 0..N-1, not stored:
        # 8 bytes a particle that packings of single particles do not need)
        self._bodies = None
        if bodies is not None:
            bodies = np.ascontiguousarray(bodies, dtype=np.int64)
            _check_bodies(bodies, n)
            if not n or int(bodies[-1]) + 1 != n:
                self._bodies = bodies
        # derived on first use when not given: most packings never need them
        self._body_supports = None
        if body_supports is not None:
            self._body_supports = np.ascontiguousarray(body_supports, dtype=np.int64)
            _check_body_supports(self._body_supports, self._bodies, n, self._positions.shape[1])
            if self._body_supports.flags.writeable:
                self._body_supports.flags.writeable = False
        if initial is not None and (not isinstance(initial, Packing)
                                    or initial.dim != self._positions.shape[1]):
            raise PackingFileError("initial must be a Packing of the same dimension")
        self._initial = initial
        self._ids = None
        if ids is not None:
            self._ids = np.ascontiguousarray(ids, dtype=np.int64)
            if self._ids.shape != (n,) or not _distinct(self._ids):
                raise PackingFileError("ids must be N distinct integers")
            self._ids.flags.writeable = False
        self._surface_probe = None
        if surface_probe is not None:
            try:
                probe = float(surface_probe)
            except (TypeError, ValueError):
                raise PackingFileError("surface_probe must be a number") from None
            if not (np.isfinite(probe) and probe > 0) or self._positions.shape[1] != 3:
                raise PackingFileError("surface_probe must be a positive radius (3D only)")
            self._surface_probe = probe
        if surface is None:
            surface = self._touchable if self._surface_probe is not None \
                else np.zeros(n, dtype=bool)
        self._surface = None
        self._surface_source = surface if callable(surface) else None
        if self._surface_source is None:
            self._set_surface(surface)
        for array in (self._positions, self._radii, self._supports, self._bodies):
            if array is not None and array.flags.writeable:
                array.flags.writeable = False
        self._meta = dict(meta)
        self.container = container_from_dict(self._meta.get("container"))

    def _touchable(self):
        # the engine's exact coverage test, imported when first needed
        from .engine.surface3d import touchable

        return touchable(self._positions, self._radii, self.container.for_dim(3),
                         self._surface_probe)

    # read-only views -------------------------------------------------------
    @property
    def positions(self):
        """Centres, ``(N, d)``, read-only."""
        return self._positions

    @property
    def radii(self):
        """Radii, ``(N,)``, read-only."""
        return self._radii

    @property
    def supports(self):
        """Support of each particle, ``(N, d)``; negative entries are markers."""
        return self._supports

    @property
    def bodies(self):
        """The body of each particle, ``(N,)`` int64, read-only: ``0..B-1`` in
        deposition order, each body's particles contiguous. For a packing of
        single particles a new ``arange(N)`` at each call (not stored)."""
        if self._bodies is None:
            bodies = np.arange(self.n, dtype=np.int64)
            bodies.flags.writeable = False
            return bodies
        return self._bodies

    @property
    def all_single(self):
        """True when every body is one particle (``bodies`` is ``0..N-1``)."""
        return self._bodies is None

    @property
    def body_supports(self):
        """The contacts holding each body, ``(B, d, 2)`` int64, read-only:
        ``(particle of the body, particle or marker it rests on)``, unused
        slots ``(-1, -1)``. Derived from :attr:`supports` on first use when
        not given (and then kept)."""
        if self._body_supports is None:
            if self._bodies is None:
                derived = single_body_supports(self._supports)
            else:
                derived = body_supports_from_supports(self._supports, self._bodies)
            derived.flags.writeable = False
            self._body_supports = derived
        return self._body_supports

    @property
    def clusters(self):
        """The cluster of each particle, ``(N,)`` int64: the same as
        :attr:`bodies` (the file's ``clusters`` array)."""
        return self.bodies

    @property
    def n_bodies(self):
        """Number of bodies ``B``."""
        if self._bodies is None:
            return self.n
        return int(self._bodies[-1]) + 1 if self.n else 0

    @property
    def body_starts(self):
        """The first row of each body and, last, N: ``(B + 1,)`` int64 (body b
        is rows ``body_starts[b]:body_starts[b + 1]``)."""
        if self._bodies is None:
            return np.arange(self.n + 1, dtype=np.int64)
        change = np.flatnonzero(np.diff(self._bodies)) + 1
        return np.concatenate([[0], change, [self.n]]).astype(np.int64) if self.n \
            else np.zeros(1, dtype=np.int64)

    @property
    def ids(self):
        """The identity of each particle, ``(N,)`` int64, read-only: stored by
        runs that reorder the particles (the drum), else the row index."""
        if self._ids is None:
            return np.arange(self.n, dtype=np.int64)
        return self._ids

    @property
    def stored_ids(self):
        """The stored identities, or None when the packing has none (the
        particles are in their original order)."""
        return self._ids

    @property
    def initial(self):
        """The particles the run started from (a Packing), or None when it
        started from an empty container or the file predates version 2."""
        return self._initial

    @property
    def surface(self):
        """Particles still touchable at the end of the run, ``(N,)`` bool,
        read-only: by a particle of the smallest radius of the last deposit."""
        if self._surface is None:
            self._set_surface(self._surface_source())
            self._surface_source = None
        return self._surface

    @property
    def surface_computed(self):
        """False while the 3D surface flags are still to be computed (on the
        first read of :attr:`surface`)."""
        return self._surface is not None

    @property
    def surface_probe(self):
        """The probe radius the 3D flags are (or will be) computed with, when
        known, else None."""
        return self._surface_probe

    def _set_surface(self, surface):
        flags = np.ascontiguousarray(surface, dtype=bool)
        if flags.shape != (self.n,):
            raise PackingFileError("surface must have shape (N,)")
        flags.flags.writeable = False
        self._surface = flags

    @property
    def meta(self):
        """Metadata (a copy): container, seed, operations, versions."""
        return json.loads(json.dumps(self._meta))

    @property
    def n(self):
        """Number of particles."""
        return int(self._radii.shape[0])

    @property
    def dim(self):
        """2 for disks, 3 for spheres."""
        return int(self._positions.shape[1])

    def __len__(self):
        return self.n

    def __repr__(self):
        return f"<Packing n={self.n} dim={self.dim} container={self.container!r}>"

    # files ------------------------------------------------------------------
    def save(self, path):
        """Write the packing to ``path`` (``.npz``, format version 3) atomically:
        a partial file never appears under the final name.

        The members are stored uncompressed and written from the arrays in
        place: no second copy of the packing is made, and :func:`load` can
        memory-map the file. The body arrays are written only when they do
        not follow from the rest: a body of several particles, or given
        body supports other than those of the supports."""
        meta = dict(self._meta, format=FORMAT_NAME, format_version=FORMAT_VERSION)
        members = [Member.of("meta", np.array(json.dumps(meta))),
                   Member.of("positions", self._positions), Member.of("radii", self._radii),
                   Member.of("supports", self._supports),
                   *self._surface_members("")]
        if not self._body_arrays_implied():
            bodies = self._bodies if self._bodies is not None else np.arange(self.n)
            members += [Member.of("bodies", bodies),
                        Member.of("body_supports", np.asarray(self.body_supports, np.int64))]
            if not self.all_single:
                # the name for the bodies of rigid clusters
                members.append(Member.of("clusters", bodies))
        if self._ids is not None:
            members.append(Member.of("ids", self._ids))
        if self._initial is not None and self._initial.n:
            implied = self._initial._body_arrays_implied()
            for name in _INITIAL_ARRAYS:
                if name == "surface" or name in _BODY_ARRAYS and implied:
                    continue
                members.append(Member.of(f"initial_{name}", getattr(self._initial, name)))
            members.extend(self._initial._surface_members("initial_"))
        with atomic_open(path) as stream:
            write_npz(stream, members)

    def _body_arrays_implied(self):
        """Whether ``bodies`` and ``body_supports`` follow from the other
        arrays (every body one particle, its body supports those of its
        supports), so that a file need not store them; checked in blocks
        when body supports were given."""
        if not self.all_single:
            return False
        if self._body_supports is None:
            return True
        return all(np.array_equal(self._body_supports[start:stop],
                                  single_body_supports(self._supports[start:stop], start))
                   for start, stop in blocks(self.n))

    def _surface_members(self, prefix):
        """What a file stores of the surface: the flags, or only the probe of
        3D flags nobody has asked for yet (computing them costs more than
        the deposit)."""
        if self._surface is None and self._surface_probe is not None:
            return [Member.of(f"{prefix}surface_probe", np.array(self._surface_probe))]
        return [Member.of(f"{prefix}surface", self.surface)]


def _distinct(values):
    """Whether the integers ``values`` (1D) are distinct: with a table of
    flags when they are small and not negative, as the ids of a packing are
    (1 byte a value: a drum's snapshot between two steps of 10^6 disks, where
    a sorted copy and its mask took 17 MB), else by sorting a copy."""
    if values.size == 0:
        return True
    lowest, highest = int(values.min()), int(values.max())
    if lowest >= 0 and highest < 4 * values.size:
        seen = np.zeros(highest + 1, dtype=bool)
        seen[values] = True
        return int(np.count_nonzero(seen)) == values.size
    return np.unique(values).shape[0] == values.size


def load(path, mmap=None):
    """Read a packing written by :meth:`Packing.save`.

    Args:
        path: the ``.npz`` file.
        mmap: True: memory-map the large arrays (read-only, read from the
            file as they are used: a packing larger than the memory can be
            inspected); False: read them into memory; None (default): map
            them when the file is at least :data:`MMAP_THRESHOLD` bytes.
            Members written compressed (files of btr before 0.?, or by
            ``np.savez_compressed``) are always decompressed into memory.

    Raises:
        PackingFileError: the file is missing, unreadable, cut short, not a
            btr packing, or its arrays are inconsistent.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as stream:
            magic = stream.read(2)
            size = stream.seek(0, 2)
    except OSError as error:
        raise PackingFileError(f"cannot read {path}: {error.strerror or error}") from None
    if magic != b"PK":
        raise PackingFileError(f"{path} is not a btr packing file (not an .npz archive)")
    if mmap is None:
        mmap = size >= MMAP_THRESHOLD
    try:
        arrays = read_npz(path, mmap=bool(mmap))
    except OSError as error:
        raise PackingFileError(f"cannot read {path}: {error.strerror or error}") from None
    except Exception as error:  # zlib, cut short, unknown compression, huge shapes...
        raise PackingFileError(
            f"{path} is not a btr packing file ({type(error).__name__}: {error})") \
            from None
    missing = [k for k in ("positions", "radii", "supports", "meta") if k not in arrays]
    if missing:
        raise PackingFileError(f"{path} is not a btr packing file (missing {', '.join(missing)})")
    try:
        meta = json.loads(str(arrays["meta"][()]))
    except (ValueError, TypeError):
        raise PackingFileError(f"{path}: metadata is not valid JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
        raise PackingFileError(f"{path} is not a btr packing file (format tag missing)")
    version = meta.get("format_version")
    if version not in READABLE_VERSIONS:
        raise PackingFileError(f"{path}: unsupported format version {version!r}")
    required = []
    if version == 2 or "clusters" in arrays or "bodies" in arrays or "body_supports" in arrays:
        required = ["bodies", "body_supports"] if version >= 2 else []
    missing = [k for k in required if k not in arrays]
    if missing:
        raise PackingFileError(f"{path}: version {version} file lacks {', '.join(missing)}")
    for key, kinds in (("positions", "f"), ("radii", "f"), ("supports", "iu"),
                       ("bodies", "iu"), ("body_supports", "iu"), ("ids", "iu"),
                       ("clusters", "iu")):
        if key in arrays and arrays[key].dtype.kind not in kinds:
            raise PackingFileError(f"{path}: array {key} has the wrong type {arrays[key].dtype}")
    if "clusters" in arrays and ("bodies" not in arrays
                                 or not _blockwise_equal(arrays["clusters"], arrays["bodies"])):
        raise PackingFileError(f"{path}: clusters and bodies differ")
    if "bodies" in arrays and "clusters" not in arrays:
        _drop_single_bodies(arrays)
    try:
        initial = _initial_from_arrays(arrays, meta) if version >= 2 else None
        surface, probe = _surface_from_arrays(arrays, "")
        return Packing(arrays["positions"], arrays["radii"], arrays["supports"], meta,
                       surface=surface, bodies=arrays.get("bodies"),
                       body_supports=arrays.get("body_supports"), initial=initial,
                       ids=arrays.get("ids"), surface_probe=probe)
    except PackingFileError as error:
        raise PackingFileError(f"{path}: {error}") from None
    except Exception as error:  # a corrupt container description, for instance
        raise PackingFileError(f"{path}: inconsistent metadata ({error})") from None


def _surface_from_arrays(arrays, prefix):
    """``(flags or None, probe or None)`` of a file's (initial) particles:
    the stored flags; else the stored probe of 3D flags computed on first
    use; else, in 3D, the smallest radius as the probe."""
    flags = arrays.get(f"{prefix}surface")
    if flags is not None:
        if prefix and flags.dtype.kind != "b":
            raise PackingFileError(f"array {prefix}surface has the wrong type {flags.dtype}")
        return flags, None
    probe = arrays.get(f"{prefix}surface_probe")
    if probe is not None:
        if probe.shape != () or probe.dtype.kind != "f":
            raise PackingFileError(f"{prefix}surface_probe must be one real number")
        return None, float(probe)
    positions, radii = arrays[f"{prefix}positions"], arrays[f"{prefix}radii"]
    if positions.ndim == 2 and positions.shape[1] == 3 and radii.ndim == 1 and radii.size:
        return None, float(radii.min())
    return None, None


def _drop_single_bodies(arrays):
    """Drop ``bodies`` and ``body_supports`` from the arrays of a file when
    every body is one particle and the body supports are the ones
    ``supports`` implies: the packing then derives them when asked, and a
    memory-mapped file's pages of them are released (checked in blocks,
    before the other arrays are touched)."""
    bodies = arrays["bodies"]
    supports = arrays["supports"]
    n = supports.shape[0]
    if bodies.shape != (n,) or not all(
            np.array_equal(read_rows(bodies, start, stop), np.arange(start, stop))
            for start, stop in blocks(n)):
        return
    del arrays["bodies"]
    body_supports = arrays.get("body_supports")
    if body_supports is None or body_supports.shape != (n,) + supports.shape[1:] + (2,) \
            or supports.dtype.kind not in "iu" or body_supports.dtype.kind not in "iu":
        return
    for start, stop in blocks(n):
        rows = read_rows(supports, start, stop)
        # a particle resting on itself: keep the array, its check names the problem
        if np.any(rows == np.arange(start, stop)[:, None]) or not np.array_equal(
                read_rows(body_supports, start, stop), single_body_supports(rows, start)):
            return
    del arrays["body_supports"]


def _blockwise_equal(a, b):
    """``np.array_equal`` in blocks of rows (no temporary of N entries)."""
    if a.shape != b.shape:
        return False
    return all(np.array_equal(read_rows(a, start, stop), read_rows(b, start, stop))
               for start, stop in blocks(a.shape[0] if a.ndim else 0))


def _initial_from_arrays(arrays, meta):
    """The initial particles of a version-2 file, or None if it has none (a
    packing built in memory from another's metadata may count initial
    particles without holding them: :func:`btr.rerun` then takes the first
    ``initial_count`` rows, as for version 1)."""
    present = [name for name in _INITIAL_ARRAYS if f"initial_{name}" in arrays
               or name == "surface" and "initial_surface_probe" in arrays]
    if not present:
        return None
    # version 3 leaves out the body arrays of single particles (both or none)
    expected = [name for name in _INITIAL_ARRAYS if name not in _BODY_ARRAYS
                or meta.get("format_version", 2) < 3
                or any(f"initial_{body}" in arrays for body in _BODY_ARRAYS)]
    if set(present) != set(expected):
        missing = sorted(set(expected) - set(present))
        raise PackingFileError(
            f"incomplete initial particles (missing {', '.join('initial_' + m for m in missing)})")
    part = {name: arrays[f"initial_{name}"] for name in expected if name != "surface"}
    for name, kinds in (("positions", "f"), ("radii", "f"), ("supports", "iu"),
                        ("bodies", "iu"), ("body_supports", "iu")):
        if name in part and part[name].dtype.kind not in kinds:
            raise PackingFileError(
                f"array initial_{name} has the wrong type {part[name].dtype}")
    if part["radii"].ndim != 1 or meta.get("initial_count") != part["radii"].shape[0]:
        raise PackingFileError(
            f"the metadata counts {meta.get('initial_count')!r} initial particles, the "
            f"file holds {part['radii'].shape[0] if part['radii'].ndim else '?'}")
    if not np.all(np.isfinite(part["positions"])) or not np.all(np.isfinite(part["radii"])):
        raise PackingFileError("initial positions or radii are not finite")
    base_meta = {key: meta[key] for key in ("container", "dim", "seed") if key in meta}
    try:
        surface, probe = _surface_from_arrays(arrays, "initial_")
        return Packing(part["positions"], part["radii"], part["supports"], base_meta,
                       surface=surface, bodies=part.get("bodies"),
                       body_supports=part.get("body_supports"), surface_probe=probe)
    except PackingFileError as error:
        raise PackingFileError(f"initial particles: {error}") from None
