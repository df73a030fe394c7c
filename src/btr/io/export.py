"""Export packings for OVITO, ParaView and DEM codes.

* ``xyz``: extended XYZ (``Lattice``, ``pbc``, ``Properties`` with a
  ``radius`` column), read by OVITO and ASE;
* ``lammps``: a LAMMPS text dump, ``ITEM: ATOMS id type x y z radius``, with
  the box bounds and their periodicity flags;
* ``vtk``: VTK XML unstructured grid (``.vtu``) written by the format's
  specification: one vertex cell per particle so that ParaView shows the
  points, point arrays ``radius``, ``id`` and ``type``, and the box as field
  data;
* ``contacts``: the contact network as CSV, one row per contact: particle
  ``i``, partner ``j`` (a particle, or a marker of :mod:`btr.backend.codes`
  for the floor and the walls), ``support`` (1 if the engine recorded the
  contact as one of the supports of the later particle, or of ``i`` for a
  boundary), the centre distance (to the plane for a boundary), the sum of
  radii (the radius for a boundary) and the unit normal from ``i`` to ``j``
  (three components, vertical last; z = 0 in 2D, minimum image in periodic
  boxes). Particle pairs have ``i < j``; contacts are gaps of at most 1e-7
  of the radius sum, as in :class:`~btr.analysis.Contacts`.

Positions are written in three dimensions; a 2D packing gets z = 0. The box
is the container's lateral extent where it has one
(:meth:`~btr.containers.Container.lateral_extent`: [0, width] in x for a
box or periodic box, in 3D [0, depth] in y as well), periodic along the
container's periodic axes; other extents are those of the particles, from
the floor up. The
``type`` of a particle is its radius class (1, 2, ...) when there are at most
eight distinct radii, else 1. Files are written to a temporary name and
renamed, so an interrupted export leaves no partial file.
"""
import os

import numpy as np

from .._atomic import atomic_open
from ..errors import ConfigurationError

MAX_TYPES = 8


def _types(radii):
    distinct = np.unique(radii)
    if distinct.size > MAX_TYPES:
        return np.ones(radii.size, dtype=np.int64)
    return np.searchsorted(distinct, radii).astype(np.int64) + 1


def _box(packing):
    """(lower corner (3,), upper corner (3,), periodic flags (3,)) of the export."""
    positions = np.zeros((packing.n, 3))
    positions[:, : packing.dim] = packing.positions
    radii = packing.radii
    lo = (positions - radii[:, None]).min(axis=0) if packing.n else np.zeros(3)
    hi = (positions + radii[:, None]).max(axis=0) if packing.n else np.ones(3)
    lo[packing.dim - 1] = 0.0  # the floor
    periodic = np.zeros(3, dtype=bool)
    container = packing.container.for_dim(packing.dim)
    extent = container.lateral_extent(packing.dim)
    if extent is not None:
        for axis, (low, high) in enumerate(extent):
            lo[axis], hi[axis] = float(low), float(high)
    periodic[: packing.dim - 1] = container.periods(packing.dim) > 0
    if packing.dim == 2:
        lo[2], hi[2] = -float(radii.max()) if packing.n else -1.0, \
            float(radii.max()) if packing.n else 1.0
    return lo, hi, periodic, positions


def _write_text(path, text):
    with atomic_open(path, "w") as stream:
        stream.write(text)


def _lines(rows, formats):
    """Rows of an array formatted column by column (``%`` formats)."""
    return "\n".join(" ".join(f % value for f, value in zip(formats, row)) for row in rows)


def write_xyz(packing, path):
    """Extended XYZ with the box as ``Lattice`` and ``Origin``."""
    lo, hi, periodic, positions = _box(packing)
    size = hi - lo
    lattice = f"{size[0]:.17g} 0 0 0 {size[1]:.17g} 0 0 0 {size[2]:.17g}"
    pbc = " ".join("T" if flag else "F" for flag in periodic)
    header = (f'Lattice="{lattice}" Origin="{lo[0]:.17g} {lo[1]:.17g} {lo[2]:.17g}" '
              f'Properties=species:S:1:pos:R:3:radius:R:1:id:I:1 pbc="{pbc}"')
    types = _types(packing.radii)
    rows = [(f"T{t}", *p, r, i) for i, (t, p, r) in
            enumerate(zip(types, positions.tolist(), packing.radii.tolist()))]
    body = _lines(rows, ("%s", "%.17g", "%.17g", "%.17g", "%.17g", "%d"))
    _write_text(path, f"{packing.n}\n{header}\n{body}\n")


def write_lammps(packing, path):
    """LAMMPS text dump (one snapshot, timestep 0)."""
    lo, hi, periodic, positions = _box(packing)
    flags = " ".join("pp" if flag else "ff" for flag in periodic)
    types = _types(packing.radii)
    rows = [(i + 1, t, *p, r) for i, (t, p, r) in
            enumerate(zip(types.tolist(), positions.tolist(), packing.radii.tolist()))]
    body = _lines(rows, ("%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g"))
    bounds = "\n".join(f"{lo[k]:.17g} {hi[k]:.17g}" for k in range(3))
    _write_text(path, f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{packing.n}\n"
                      f"ITEM: BOX BOUNDS {flags}\n{bounds}\n"
                      f"ITEM: ATOMS id type x y z radius\n{body}\n")


#: relative gap of a contact in the exported network
CONTACT_TOL = 1e-7


def write_contacts(packing, path):
    """The contact network as CSV (see the module docstring)."""
    from ..analysis.contacts import boundary_contacts
    from ..neighbors import contact_pairs

    i, j, distance, radius_sum, normal = contact_pairs(
        packing.positions, packing.radii, packing.container, CONTACT_TOL)
    # j rests on i when i is one of j's recorded supports (supports are earlier)
    support = (packing.supports[j] == i[:, None]).any(axis=1)
    b_particle, b_marker, b_gap, b_normal = boundary_contacts(packing, CONTACT_TOL)
    b_support = (packing.supports[b_particle] == b_marker[:, None]).any(axis=1)
    first = np.concatenate([i, b_particle])
    second = np.concatenate([j, b_marker])
    flags = np.concatenate([support, b_support]).astype(np.int64)
    lengths = np.concatenate([distance, b_gap])
    sums = np.concatenate([radius_sum, packing.radii[b_particle]])
    normals = np.zeros((first.size, 3))
    normals[:, : packing.dim] = np.concatenate([normal, b_normal])
    order = np.lexsort((second, first))
    rows = zip(first[order].tolist(), second[order].tolist(), flags[order].tolist(),
               lengths[order].tolist(), sums[order].tolist(), *normals[order].T.tolist())
    body = "\n".join(",".join(
        (f"{a}", f"{b}", f"{s}", *(f"{v:.17g}" for v in values)))
        for a, b, s, *values in rows)
    _write_text(path, "i,j,support,distance,radius_sum,nx,ny,nz\n"
                + (body + "\n" if body else ""))


def write_vtk(packing, path):
    """VTK XML unstructured grid (.vtu), written by the VTK file-format
    specification: one vertex cell per particle, point arrays ``radius``,
    ``id`` and ``type``, and the box as field data (``box_lower``,
    ``box_upper``, ``periodic``). Binary data is appended raw (UInt64 sizes)."""
    if os.path.splitext(os.fspath(path))[1].lower() != ".vtu":
        raise ConfigurationError("the VTK export writes a .vtu file (XML unstructured grid)")
    lo, hi, periodic, positions = _box(packing)
    n = packing.n
    blocks = []  # (xml of a DataArray without its offset, raw bytes)

    def array(name, values, components=1, vtk_type=None):
        values = np.ascontiguousarray(values)
        vtk_type = vtk_type or {"f8": "Float64", "i8": "Int64", "u1": "UInt8",
                                "i4": "Int32"}[values.dtype.str[1:]]
        tuples = values.size // components
        blocks.append((f'<DataArray type="{vtk_type}" Name="{name}" '
                       f'NumberOfComponents="{components}" NumberOfTuples="{tuples}" '
                       f'format="appended" offset="{{offset}}"/>', values.tobytes()))
        return len(blocks) - 1

    sections = {
        "Points": [array("Points", positions.astype("<f8"), 3)],
        "Cells": [array("connectivity", np.arange(n, dtype="<i8")),
                  array("offsets", np.arange(1, n + 1, dtype="<i8")),
                  array("types", np.ones(n, dtype="u1"))],  # VTK_VERTEX
        "PointData": [array("radius", packing.radii.astype("<f8")),
                      array("id", np.arange(n, dtype="<i8")),
                      array("type", _types(packing.radii).astype("<i4"))],
        "FieldData": [array("box_lower", lo.astype("<f8"), 3),
                      array("box_upper", hi.astype("<f8"), 3),
                      array("periodic", periodic.astype("<i4"), 3)],
    }
    offsets = []
    position = 0
    for _, raw in blocks:
        offsets.append(position)
        position += 8 + len(raw)

    def xml(indices):
        return "\n".join(blocks[i][0].format(offset=offsets[i]) for i in indices)

    header = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64">\n<UnstructuredGrid>\n'
        f'<FieldData>\n{xml(sections["FieldData"])}\n</FieldData>\n'
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{n}">\n'
        f'<PointData Scalars="radius">\n{xml(sections["PointData"])}\n</PointData>\n'
        f'<Points>\n{xml(sections["Points"])}\n</Points>\n'
        f'<Cells>\n{xml(sections["Cells"])}\n</Cells>\n'
        '</Piece>\n</UnstructuredGrid>\n<AppendedData encoding="raw">\n_')

    with atomic_open(path) as stream:
        stream.write(header.encode())
        for _, raw in blocks:
            stream.write(np.uint64(len(raw)).tobytes())
            stream.write(raw)
        stream.write(b"\n</AppendedData>\n</VTKFile>\n")


#: format name -> (writer, usual extension)
FORMATS = {"xyz": (write_xyz, ".xyz"), "lammps": (write_lammps, ".dump"),
           "vtk": (write_vtk, ".vtu"), "contacts": (write_contacts, ".csv")}


def export(packing, path, file_format):
    """Write ``packing`` to ``path`` in ``file_format`` (one of :data:`FORMATS`)."""
    if file_format not in FORMATS:
        raise ConfigurationError(
            f"unknown format {file_format!r}; choose one of {', '.join(FORMATS)}")
    FORMATS[file_format][0](packing, path)
