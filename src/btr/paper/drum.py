"""The paper's Fig. 13: the rotating drum after one revolution, with
close-ups, and the segregation index against revolutions.

The paper's parameters do not fit together: 10^6 disks with eq. (1) radii in
(0.1, 1) cover about 3.1·10^5 area units, 20 times the cross-section of its
drum of radius 70. btr keeps the particles and sizes the drum by its fill
fraction (half full at the rule's bulk fraction 0.81: radius about 490 for
10^6 disks).
"""
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from ..analysis.drum import DrumSurface, RadialSegregation
from ..applications.drum import RotatingDrum
from ..pictures.files import save_figure
from ..sizes import EqualMassPerRadius

#: the fraction of the particles drawn in the overview (the paper: 30 %)
OVERVIEW_FRACTION = 0.3


def _draw(ax, packing, chosen, norm):
    from matplotlib import colormaps

    radii = packing.radii[chosen]
    colors = colormaps["viridis"](0.15 + 0.7 * norm(radii))
    ax.add_collection(EllipseCollection(
        2 * radii, 2 * radii, np.zeros(radii.size), units="xy",
        offsets=packing.positions[chosen], offset_transform=ax.transData,
        facecolors=colors, edgecolors="none"))
    drum = packing.container
    ax.add_patch(Circle((0.0, drum.radius), drum.radius, fill=False, color="0.2", lw=1.0))
    ax.set_aspect("equal")


def figure13(path, n=20_000, revolutions=3, steps_per_revolution=100, order="supports",
             seed=13):
    """Run the drum and draw Fig. 13.

    Args:
        path: where to write the picture.
        n: number of disks (the paper: 10^6; ``btr paper fig13 --full``).
        revolutions: revolutions to turn (the picture shows the last state;
            the segregation index is measured after each).
        steps_per_revolution: the paper's 100.
        order: the redeposition order (:mod:`btr.applications.drum`).
        seed: random seed.

    Returns:
        what was measured: the drum radius, the surface angle and the
        segregation indices after each revolution.
    """
    drum = RotatingDrum(n, EqualMassPerRadius(0.1, 1.0), fill=0.5,
                        step_angle=360.0 / steps_per_revolution, order=order, seed=seed)
    indices = [RadialSegregation().compute(drum.packing).index]
    for _ in range(revolutions):
        drum.run(steps_per_revolution)
        indices.append(RadialSegregation().compute(drum.packing).index)
    packing = drum.packing
    surface = DrumSurface().compute(packing)
    radius = packing.container.radius

    from matplotlib.colors import Normalize

    norm = Normalize(0.1, 1.0)
    figure = Figure(figsize=(12, 5.2), dpi=150)
    FigureCanvasAgg(figure)
    grid = figure.add_gridspec(2, 3, width_ratios=(2.2, 1, 1.2))
    overview = figure.add_subplot(grid[:, 0])
    rng = np.random.default_rng(0)
    chosen = np.flatnonzero(rng.random(packing.n) < OVERVIEW_FRACTION)
    _draw(overview, packing, chosen, norm)
    overview.set_xlim(-1.02 * radius, 1.02 * radius)
    overview.set_ylim(-0.02 * radius, 2.02 * radius)
    overview.set_title(f"{packing.n} disks, R = {radius:.0f}, after {drum.step} steps "
                       f"({OVERVIEW_FRACTION:.0%} drawn)")
    # close-ups: the middle of the free surface and the core of the bed
    weights = packing.radii ** 2
    core = np.average(packing.positions, axis=0, weights=weights)
    slope, offset = surface.line
    middle_x = float(np.mean(surface.x))
    size = 0.12 * radius
    for row, (cx, cy, title) in enumerate((
            (middle_x, slope * middle_x + offset, "free surface"),
            (core[0], core[1], "core (bed's centre of mass)"))):
        ax = figure.add_subplot(grid[row, 1])
        window = (cx - size, cx + size, cy - size, cy + size)
        inside = np.flatnonzero((np.abs(packing.positions[:, 0] - cx) < size + 1)
                                & (np.abs(packing.positions[:, 1] - cy) < size + 1))
        _draw(ax, packing, inside, norm)
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        overview.add_patch(Rectangle((window[0], window[2]), 2 * size, 2 * size, fill=False,
                                     color="crimson", lw=1.0))
    ax = figure.add_subplot(grid[:, 2])
    ax.plot(np.arange(len(indices)), indices, "o-")
    ax.set_xlabel("revolutions")
    ax.set_ylabel("segregation index (large - small third, / R)")
    ax.set_title(f"surface angle {surface.angle:.1f}°, order '{order}'", fontsize=9)
    figure.tight_layout()
    save_figure(figure, path)
    return {"n": packing.n, "drum_radius": radius, "steps": drum.step,
            "surface_angle_deg": surface.angle, "segregation_index": indices,
            "order": order}
