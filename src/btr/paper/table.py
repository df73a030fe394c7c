"""The validation table: this project's numbers against the literature."""
import math
import warnings

import numpy as np

from ..analysis.report import analyze, bulk_summary
from ..backend import codes
from ..containers import OpenFloor, PeriodicBox
from ..engine.simulation import APOLLONIAN_RATIO, ApollonianWarning, Simulation
from ..packing import Packing
from ..sizes import EqualMassPerRadius, Monodisperse

#: size ratios of the Apollonian row (below and above 3 + 2 sqrt 3)
APOLLONIAN_RATIOS = (5.5, 6.3, 6.6, 7.5)


def close_packed_bed(columns=6, rows=8, layers=3, radius=1.0):
    """A periodic stack of ``layers`` hexagonal close-packed layers (ABC) of
    touching spheres: every gap of the top layer is a triangle of touching
    spheres, the geometry of the Apollonian ratio.

    Returns:
        (packing, container): a 3D :class:`~btr.packing.Packing` in a
        :class:`~btr.containers.PeriodicBox` of ``2 r columns`` by
        ``sqrt(3) r rows`` (``rows`` even).
    """
    spacing = 2.0 * radius
    row_height = math.sqrt(3.0) * radius
    container = PeriodicBox(spacing * columns, row_height * rows)
    layer_height = spacing * math.sqrt(2.0 / 3.0)
    period_x, period_y = container.periods(3)
    points = []
    for layer in range(layers):
        # A, B, C sites: the lattice shifted by a third of the cell's diagonal
        shift_x = (layer % 3) * radius
        shift_y = (layer % 3) * row_height / 3.0
        for row in range(rows):
            for column in range(columns):
                x = (column * spacing + (row % 2) * radius + shift_x) % period_x
                y = (row * row_height + shift_y) % period_y
                points.append((x, y, radius + layer * layer_height))
    positions = np.array(points)
    supports = np.full(positions.shape, codes.NONE, dtype=np.int64)
    supports[: rows * columns, 0] = codes.FLOOR
    meta = {"container": container.to_dict(), "dim": 3}
    return Packing(positions, np.full(len(points), radius), supports, meta), container


def apollonian_fractions(ratios=APOLLONIAN_RATIOS, n_small=400, seed=1):
    """For each size ratio, the fraction of small spheres rained onto
    :func:`close_packed_bed` whose centre ends below the centres of its top
    layer (they passed a triangle of touching large spheres)."""
    bed, container = close_packed_bed()
    top = float(bed.positions[:, 2].max())
    out = []
    for ratio in ratios:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ApollonianWarning)
            packing = Simulation(container, seed=seed, packing=bed).deposit(
                n_small, Monodisperse(1.0 / ratio)).packing
        small = packing.positions[bed.n:, 2]
        out.append(float(np.mean(small < top - 1e-9)))
    return out


def validation_rows(scale=1.0):
    """Rows (quantity, expected, measured, run) measured now; ``scale``
    multiplies the particle counts (1: about ten seconds in all)."""
    rows = []
    n_rain = int(40_000 * scale)
    rain = Simulation(PeriodicBox(200.0), seed=1).deposit(n_rain, Monodisperse(1.0)).packing
    result = analyze(rain)
    rows.append(("mean contacts per disk in the bulk, 2D", "4 (2d, every disk rests on 2)",
                 f"{result['mean_contacts_bulk']:.3f}",
                 f"rain of {n_rain} equal disks, periodic box 100 diameters wide"))
    rows.append(("bulk area fraction, equal disks, 2D", "(no reference value here)",
                 f"{result['packing_fraction_bulk']:.4f}", "same run"))
    n_heap = int(20_000 * scale)
    crystal = analyze(Simulation(OpenFloor(), seed=1).deposit(n_heap, Monodisperse(1.0)).packing)
    rows.append(("heap angle, equal disks, 2D", "60 deg (triangular crystal)",
                 f"{crystal['angle_of_repose_deg']:.1f} deg",
                 f"point-source heap of {n_heap} equal disks"))
    heap = analyze(Simulation(OpenFloor(), seed=1).deposit(
        n_heap, EqualMassPerRadius(0.5, 1.0)).packing)
    left, right = heap["angle_of_repose_left_deg"], heap["angle_of_repose_right_deg"]
    rows.append(("heap angle, eq. (1) radii in [0.5, 1], 2D", "(measured here only)",
                 f"{heap['angle_of_repose_deg']:.1f} deg (left {left:.1f}, right {right:.1f})",
                 f"point-source heap of {n_heap} disks"))
    n_rain3 = int(40_000 * scale)
    rain3 = Simulation(PeriodicBox(20.0), seed=1, dim=3).deposit(
        n_rain3, Monodisperse(0.5)).packing
    summary = bulk_summary(rain3)
    run3 = f"rain of {n_rain3} equal spheres, periodic box 20 x 20 diameters"
    rows.append(("bulk volume fraction, equal spheres, 3D", "0.582 (Tory et al.)",
                 f"{summary['packing_fraction_bulk']:.4f}", run3))
    rows.append(("mean contacts per sphere in the bulk, 3D", "6 (2d, every sphere rests on 3)",
                 f"{summary['mean_contacts_bulk']:.3f}", "same run"))
    fractions = apollonian_fractions()
    shown = ", ".join(f"{ratio:g}: {fraction:.2f}"
                      for ratio, fraction in zip(APOLLONIAN_RATIOS, fractions))
    rows.append(("small spheres passing a layer of touching large ones, by size ratio, 3D",
                 f"0 below {APOLLONIAN_RATIO:.2f} = 3 + 2 sqrt 3, > 0 above", shown,
                 "400 small spheres rained onto 3 close-packed layers of large ones"))
    n_heap3 = int(20_000 * scale)
    heap3 = analyze(Simulation(OpenFloor(), seed=1, dim=3).deposit(
        n_heap3, EqualMassPerRadius(0.5, 1.0)).packing)
    rows.append(("heap angle, eq. (1) radii in [0.5, 1], 3D", "(measured here only)",
                 f"{heap3['angle_of_repose_deg']:.1f} deg (azimuthal average)",
                 f"point-source heap of {n_heap3} spheres"))
    return rows


def markdown(rows):
    """The rows as a Markdown table."""
    lines = ["| quantity | expected | measured | run |", "|---|---|---|---|"]
    lines += [f"| {q} | {e} | {m} | {r} |" for q, e, m, r in rows]
    return "\n".join(lines)
