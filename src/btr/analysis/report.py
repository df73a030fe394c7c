"""Everything that applies to one packing, as behind ``btr analyze``."""
import math
from types import SimpleNamespace

import numpy as np

from ..errors import ConfigurationError
from .contacts import Contacts
from .heap_shape import HeapShape
from .packing_fraction import PackingFraction
from .segregation import Segregation
from .surface import SurfaceHeight
from .windows import bulk_window

#: default margin of the bulk window from the floor, walls and surface, in
#: largest diameters (see :func:`~btr.analysis.bulk_window`)
BULK_MARGIN_DIAMETERS = 5.0

#: spectral anisotropy this many times that of the shuffled sizes counts as
#: stratification. A heuristic: in our runs 50:50 bidisperse heaps of 4e4 to
#: 1e5 disks gave 1.36 to 1.56, radii uniform in [0.5, 1] gave 1.07 to 1.14.
STRATIFICATION_SIGNIFICANCE = 1.3


def _finite(value):
    return float(value) if value is not None and math.isfinite(value) else None


def flank_regions(shape, rmax):
    """Two square windows inside the heap next to its flanks, at 35 % of the
    height (left, right), or None where a flank was not fitted."""
    regions = {}
    height = shape.height
    side = 0.25 * height
    centre_y = 0.35 * height
    flanks = (("left", shape.angle_left_deg, -1), ("right", shape.angle_right_deg, 1))
    for name, angle, sign in flanks:
        if not math.isfinite(angle) or angle <= 0:
            regions[name] = None
            continue
        run = (height - centre_y - 0.5 * side) / math.tan(math.radians(angle))
        outer = shape.apex_x + sign * (run - 2.0 * rmax)
        inner = outer - sign * side
        x0, x1 = sorted((inner, outer))
        regions[name] = (x0, x1, centre_y - 0.5 * side, centre_y + 0.5 * side)
    return regions


def _bulk(packing, margin_diameters):
    """(PackingFraction, Contacts) computed in the same bulk window."""
    window = bulk_window(packing, margin_diameters)
    return (PackingFraction(window=window).compute(packing),
            Contacts(window=window).compute(packing))


def bulk_summary(packing, margin_diameters=BULK_MARGIN_DIAMETERS):
    """The bulk figures of ``btr info``, for 2D and 3D packings, in the
    window of :func:`~btr.analysis.bulk_window` with ``margin_diameters``.

    Returns:
        dict with ``bulk_window`` (:func:`~btr.analysis.bulk_window`: a
        rectangle in 2D, a box ``(x0, x1, y0, y1, z0, z1)`` in 3D, or None),
        ``packing_fraction_bulk`` (area / volume fraction in it),
        ``mean_contacts`` (particle-particle contacts over all particles),
        ``mean_contacts_bulk`` (contacts including floor and walls of the
        particles centred in the window) and ``mean_support_links_bulk``
        (degree in the recorded support network, same particles). Values
        that are not finite (no bulk window) are None; for an empty packing
        every value is None.
    """
    keys = ("bulk_window", "packing_fraction_bulk", "mean_contacts", "mean_contacts_bulk",
            "mean_support_links_bulk")
    if packing.n == 0:
        return dict.fromkeys(keys)
    fraction, contacts = _bulk(packing, margin_diameters)
    return {"bulk_window": fraction.used_window,
            "packing_fraction_bulk": _finite(fraction.fraction),
            "mean_contacts": _finite(contacts.mean),
            "mean_contacts_bulk": _finite(contacts.mean_bulk),
            "mean_support_links_bulk": _finite(contacts.mean_support_links_bulk)}


def _drum_measures(packing):
    """The drum's free surface, radial segregation and wall layer
    (:mod:`btr.analysis.drum`), where the bed is large enough for them."""
    from .drum import DrumSurface, RadialSegregation, WallLayer

    out = {}
    try:
        surface = DrumSurface().compute(packing)
    except ConfigurationError:
        return out
    out["surface_angle_deg"] = surface.angle
    out["wall_layer"] = WallLayer().compute(packing).count
    if packing.n >= 3:
        segregation = RadialSegregation().compute(packing)
        out["segregation_index"] = segregation.index
        out["segregation_centres_index"] = segregation.centres_index
    return out


def analyze(packing, margin_diameters=BULK_MARGIN_DIAMETERS):
    """A JSON-ready dict of the analyses that apply to ``packing``.

    Always ``n``, ``dim``, ``container``; for a non-empty packing
    ``bulk_margin_diameters`` (the margin of the bulk window),
    ``bulk_window``, ``packing_fraction_bulk``, ``mean_contacts_bulk``,
    ``mean_contacts``, ``mean_height``; on an open floor ``height``,
    ``base_radius``, ``angle_of_repose_deg``. 2D only: the flank angles
    ``angle_of_repose_left_deg`` / ``_right_deg``.

    For mixtures (2D and 3D), ``small_fraction`` (area fraction of the small
    particles in 2D, volume fraction in 3D; :class:`Segregation`) and
    ``stratification``: the stripe analysis of the small-fraction map with
    its shuffled-size null model, per region (``left`` / ``right``: the
    windows of :func:`flank_regions` on an open floor, ``bed``: the whole
    map in a box), with the mean ``significance`` and ``detected``
    (significance >= :data:`STRATIFICATION_SIGNIFICANCE`). In 3D the map is
    the vertical x-z plane: on an open floor the section through the heap
    axis (both flanks at the azimuthally averaged angle of repose, regions
    as ``(x0, x1, z0, z1)``), in a box all particles averaged over y, the
    ``bed`` region starting two largest diameters above the floor (the
    floor's layering puts the sizes at different heights, a horizontal band
    that would count as stripes).
    """
    # the kind only names the container in the output
    out = {"n": packing.n, "dim": packing.dim, "container": packing.container.kind}
    if packing.n == 0:
        return out
    fraction, contacts = _bulk(packing, margin_diameters)
    out["bulk_margin_diameters"] = float(margin_diameters)
    out["bulk_window"] = fraction.used_window
    out["packing_fraction_bulk"] = _finite(fraction.fraction)
    out["mean_contacts_bulk"] = _finite(contacts.mean_bulk)
    out["mean_contacts"] = _finite(contacts.mean)
    out["mean_height"] = SurfaceHeight().compute(packing).mean_height
    if packing.container.rotation_axis() is not None:
        out.update(_drum_measures(packing))
    rmax = float(packing.radii.max())
    shape = None
    if not packing.container.bounded:  # a heap on an unbounded floor
        shape = HeapShape().compute(packing)
        out["height"] = shape.height
        out["base_radius"] = shape.base_radius
        out["angle_of_repose_deg"] = _finite(shape.angle_deg)
        if packing.dim == 2:
            out["angle_of_repose_left_deg"] = _finite(shape.angle_left_deg)
            out["angle_of_repose_right_deg"] = _finite(shape.angle_right_deg)
    if packing.radii.min() < packing.radii.max():
        axis = None
        if shape is not None and packing.dim == 3:
            # the section through the axis: two flanks at the azimuthal mean angle
            axis = shape.heap_axis
            regions = flank_regions(SimpleNamespace(
                height=shape.height, apex_x=shape.apex_x, angle_left_deg=shape.angle_deg,
                angle_right_deg=shape.angle_deg), rmax)
        elif shape is not None:
            regions = flank_regions(shape, rmax)
        elif packing.dim == 3:
            # above the layering at the floor, where the sizes sit at different
            # heights (a horizontal band, not stratification)
            x, z = packing.positions[:, 0], packing.positions[:, 2]
            regions = {"bed": (float(x.min()), float(x.max()) + 1e-9, 4.0 * rmax,
                               max(4.0 * rmax, float(z.max())) + 1e-9)}
        else:
            regions = {"bed": None}
        strat = {}
        for name, region in regions.items():
            if region is None and shape is not None:
                continue
            seg = Segregation(region=region, cell=rmax, axis=axis).compute(packing)
            strat[name] = {k: _finite(v) for k, v in seg.stratification.items()}
            strat[name]["region"] = region
            out.setdefault("small_fraction", seg.small_fraction)
        significance = [s["significance"] for s in strat.values() if s["significance"]]
        strat["significance"] = float(np.mean(significance)) if significance else None
        strat["detected"] = bool(significance) and strat["significance"] >= \
            STRATIFICATION_SIGNIFICANCE
        out["stratification"] = strat
    return out


def plot_report(packing, path):
    """A figure of the analyses (profile and flanks, packing fraction against
    height, contact distribution, small-fraction map) written to ``path``.
    3D: the surface is a height map (boxes) or h(r) (heaps), and the
    small-fraction map lies in the vertical x-z plane (the section through
    the heap axis, or a box averaged over y)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..errors import ConfigurationError
    from ..pictures.files import save_figure

    if packing.n == 0:
        raise ConfigurationError("the packing is empty: there is nothing to draw")
    figure = Figure(figsize=(11, 8))
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 2)
    if not packing.container.bounded:
        HeapShape().compute(packing).plot(axes[0, 0])
    else:
        SurfaceHeight().compute(packing).plot(axes[0, 0])
    PackingFraction().compute(packing).plot(axes[0, 1])
    Contacts().compute(packing).plot(axes[1, 0])
    if packing.radii.min() < packing.radii.max():
        Segregation().compute(packing).plot(axes[1, 1])
    else:
        axes[1, 1].set_axis_off()
    figure.tight_layout()
    save_figure(figure, path, 100)
