"""The :class:`Packing`: particles in deposition order, and its file format.

File format (``.npz``, written without pickle, read with ``allow_pickle=False``):

=============  ==============  ===============================================
array          shape / dtype   meaning
=============  ==============  ===============================================
``positions``  (N, d) float64  centres, vertical axis last, deposition order
``radii``      (N,) float64    radii
``supports``   (N, d) int64    what each particle rests on: particle indices,
                               or negative markers (:mod:`btr.backend.codes`)
``surface``    (N,) bool       still touchable by a further particle
``meta``       () str          JSON: format, version, container, seed, steps
=============  ==============  ===============================================
"""
import io
import json
import os

import numpy as np

from ._atomic import atomic_open
from .backend import codes
from .containers import container_from_dict
from .errors import PackingFileError

FORMAT_NAME = "btr-packing"
FORMAT_VERSION = 1


class Packing:
    """A static packing of disks (2D) or spheres (3D).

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
    """

    def __init__(self, positions, radii, supports, meta, surface=None):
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
        if not (np.all(np.isfinite(self._radii)) and np.all(self._radii > 0)
                and np.all(np.isfinite(self._positions))):
            raise PackingFileError("radii must be finite and positive, positions finite")
        if self._supports.size and (self._supports.max() >= n
                                    or self._supports.min() < codes.LOWEST_MARKER):
            raise PackingFileError(
                f"supports must be particle indices < N or markers -1..{codes.LOWEST_MARKER}")
        if surface is None:
            surface = np.zeros(n, dtype=bool)
        self._surface = None
        self._surface_source = surface if callable(surface) else None
        if self._surface_source is None:
            self._set_surface(surface)
        for array in (self._positions, self._radii, self._supports):
            array.flags.writeable = False
        self._meta = dict(meta)
        self.container = container_from_dict(self._meta.get("container"))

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
    def surface(self):
        """Particles still touchable at the end of the run, ``(N,)`` bool,
        read-only: by a particle of the smallest radius of the last deposit."""
        if self._surface is None:
            self._set_surface(self._surface_source())
            self._surface_source = None
        return self._surface

    def _set_surface(self, surface):
        flags = np.ascontiguousarray(surface, dtype=bool)
        if flags.shape != (self.n,):
            raise PackingFileError("surface must have shape (N,)")
        flags.flags.writeable = False
        self._surface = flags

    @property
    def meta(self):
        """Metadata (a copy): container, seed, steps, versions."""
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
        """Write the packing to ``path`` (``.npz``) atomically: a partial file
        never appears under the final name."""
        meta = dict(self._meta, format=FORMAT_NAME, format_version=FORMAT_VERSION)
        with atomic_open(path) as stream:
            np.savez_compressed(
                stream, positions=self._positions, radii=self._radii,
                supports=self._supports, surface=self.surface,
                meta=np.array(json.dumps(meta)))


def load(path):
    """Read a packing written by :meth:`Packing.save`.

    Raises:
        PackingFileError: the file is missing, unreadable, not a btr packing,
            or its arrays are inconsistent.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as stream:
            raw = stream.read()
    except OSError as error:
        raise PackingFileError(f"cannot read {path}: {error.strerror or error}") from None
    if not raw.startswith(b"PK"):
        raise PackingFileError(f"{path} is not a btr packing file (not an .npz archive)")
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except Exception as error:  # zlib, encryption, unknown compression, huge shapes...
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
    if meta.get("format_version") != FORMAT_VERSION:
        raise PackingFileError(
            f"{path}: unsupported format version {meta.get('format_version')!r}")
    for key, kinds in (("positions", "f"), ("radii", "f"), ("supports", "iu")):
        if arrays[key].dtype.kind not in kinds:
            raise PackingFileError(f"{path}: array {key} has the wrong type {arrays[key].dtype}")
    if not np.all(np.isfinite(arrays["positions"])) or not np.all(np.isfinite(arrays["radii"])):
        raise PackingFileError(f"{path}: positions or radii are not finite")
    try:
        return Packing(arrays["positions"], arrays["radii"], arrays["supports"], meta,
                       surface=arrays.get("surface"))
    except PackingFileError as error:
        raise PackingFileError(f"{path}: {error}") from None
    except Exception as error:  # a corrupt container description, for instance
        raise PackingFileError(f"{path}: inconsistent metadata ({error})") from None
