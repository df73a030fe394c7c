"""The one-screen summary of a packing behind ``btr info``."""
import numpy as np

from .report import BULK_MARGIN_DIAMETERS, bulk_summary

#: at most this many distinct radii are reported as radius classes
MAX_RADIUS_CLASSES = 8


def info(packing, margin_diameters=BULK_MARGIN_DIAMETERS):
    """What ``btr info`` prints, as a JSON-ready dict.

    Args:
        packing: a 2D or 3D :class:`~btr.packing.Packing`.
        margin_diameters: margin of the bulk window from the floor, walls and
            surface, in largest diameters (see :func:`~btr.analysis.bulk_window`).

    Returns:
        dict with ``n``, ``dim``, ``container`` (its
        :meth:`~btr.containers.Container.to_dict`), ``seed`` (from the
        metadata, or None), ``radius_min`` / ``radius_max`` (length units;
        None when empty), ``radius_classes`` (number of distinct radii, None
        when more than :data:`MAX_RADIUS_CLASSES`), ``sizes`` (the size law
        of each deposit, from the metadata: e.g. number density ~ R^-3; None
        without deposits); for a non-empty packing
        also ``extent`` (``x`` and, in 3D, ``y``: [lo, hi] reached by the
        particles; ``height``: the top), ``surface_particles`` (None for a 3D
        file without surface flags), ``bulk_margin_diameters`` and the
        entries of :func:`~btr.analysis.bulk_summary`.

    Example:
        >>> import numpy as np, btr
        >>> from btr.analysis import info
        >>> disks = btr.Packing([[1.0, 1.0], [3.0, 1.0]], np.ones(2),
        ...                     np.full((2, 2), -2), {"container": {"kind": "open"}})
        >>> summary = info(disks)
        >>> summary["n"], summary["extent"], summary["bulk_window"]
        (2, {'x': [0.0, 4.0], 'height': 2.0}, None)
    """
    radii = packing.radii
    distinct = np.unique(radii)
    out = {
        "n": packing.n,
        "dim": packing.dim,
        "container": packing.container.to_dict(),
        "seed": packing.meta.get("seed"),
        "radius_min": float(radii.min()) if packing.n else None,
        "radius_max": float(radii.max()) if packing.n else None,
        "radius_classes": int(distinct.size) if distinct.size <= MAX_RADIUS_CLASSES else None,
        "sizes": _size_laws(packing.meta),
    }
    if packing.n:
        lo = packing.positions - radii[:, None]
        hi = packing.positions + radii[:, None]
        out["extent"] = {"x": [float(lo[:, 0].min()), float(hi[:, 0].max())]}
        if packing.dim == 3:
            out["extent"]["y"] = [float(lo[:, 1].min()), float(hi[:, 1].max())]
        out["extent"]["height"] = float(hi[:, -1].max())
        surface = int(packing.surface.sum())
        # a 3D file written before its surface flags were computed has none
        # (a packing always has a touchable particle)
        out["surface_particles"] = surface if surface or packing.dim == 2 else None
        out["bulk_margin_diameters"] = float(margin_diameters)
        out.update(bulk_summary(packing, margin_diameters))
    return out


def _size_laws(meta):
    """The size law of each deposit of the run, one ``; ``-separated line
    (:func:`btr.sizes.describe`), or None."""
    from ..sizes import describe

    records = meta.get("operations")
    if not isinstance(records, list):
        records = [dict(step, name="deposit") for step in meta.get("steps") or []
                   if isinstance(step, dict)]
    laws = [describe(record.get("sizes")) for record in records
            if isinstance(record, dict) and record.get("name") == "deposit"]
    return "; ".join(dict.fromkeys(laws)) or None
