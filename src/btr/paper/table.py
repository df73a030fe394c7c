"""The validation table: this project's numbers against the literature."""
from ..analysis.report import analyze
from ..containers import OpenFloor, PeriodicBox
from ..engine.simulation import Simulation
from ..sizes import EqualMassPerRadius, Monodisperse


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
    for quantity, expected in (
            ("bulk volume fraction, equal spheres, 3D", "0.582 (Tory et al.)"),
            ("mean contacts per sphere in the bulk, 3D", "6 (2d)"),
            ("small spheres below the top layer vs size ratio, 3D", "jump at 3 + 2 sqrt 3 = 6.46"),
            ("heap angle, 3D", "(measured here only)")):
        rows.append((quantity, expected, "not measured", "needs the 3D engine (tracker issue 3)"))
    return rows


def markdown(rows):
    """The rows as a Markdown table."""
    lines = ["| quantity | expected | measured | run |", "|---|---|---|---|"]
    lines += [f"| {q} | {e} | {m} | {r} |" for q, e, m, r in rows]
    return "\n".join(lines)
