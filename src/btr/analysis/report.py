"""Everything that applies to one packing, as behind ``btr analyze``."""
import math

import numpy as np

from .contacts import Contacts
from .heap_shape import HeapShape
from .packing_fraction import PackingFraction
from .segregation import Segregation
from .surface import SurfaceHeight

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


def analyze(packing):
    """A JSON-ready dict of the analyses that apply to ``packing``."""
    out = {"n": packing.n, "dim": packing.dim, "container": packing.container.kind}
    if packing.n == 0:
        return out
    fraction = PackingFraction().compute(packing)
    contacts = Contacts().compute(packing)
    out["bulk_window"] = fraction.used_window
    out["packing_fraction_bulk"] = _finite(fraction.fraction)
    out["mean_contacts_bulk"] = _finite(contacts.mean_bulk)
    out["mean_contacts"] = _finite(contacts.mean)
    out["mean_height"] = SurfaceHeight().compute(packing).mean_height
    rmax = float(packing.radii.max())
    shape = None
    if packing.container.kind == "open":
        shape = HeapShape().compute(packing)
        out["height"] = shape.height
        out["base_radius"] = shape.base_radius
        out["angle_of_repose_deg"] = _finite(shape.angle_deg)
        out["angle_of_repose_left_deg"] = _finite(shape.angle_left_deg)
        out["angle_of_repose_right_deg"] = _finite(shape.angle_right_deg)
    if packing.radii.min() < packing.radii.max():
        if shape is not None:
            regions = flank_regions(shape, rmax)
        else:
            regions = {"bed": None}
        strat = {}
        for name, region in regions.items():
            if region is None and shape is not None:
                continue
            seg = Segregation(region=region, cell=rmax).compute(packing)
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
    height, contact distribution, small-fraction map) written to ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..errors import ConfigurationError
    from ..pictures.files import save_figure

    if packing.n == 0:
        raise ConfigurationError("the packing is empty: there is nothing to draw")
    figure = Figure(figsize=(11, 8))
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 2)
    if packing.container.kind == "open":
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
