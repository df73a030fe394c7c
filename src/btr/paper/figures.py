"""The paper's Figs. 1, 6, 8 and 15 from real runs.

Each function runs the engine, draws the figure, writes it (atomically) and
returns a dict of what it measured, so that ``btr paper`` can print it.
"""
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure

from .. import bench
from ..analysis.report import analyze
from ..backend.codes import PATH_FALL, PATH_REST, PATH_ROLL, PATH_START
from ..containers import OpenFloor
from ..engine.simulation import Simulation
from ..pictures import render
from ..pictures.files import save_figure
from ..sizes import Discrete, EqualMassPerRadius, Explicit
from ..sources import InsertionPoints

# six particles whose paths show every event of the rule: a fall to the
# floor, a roll off a particle to the floor, a roll handed on to a second
# partner, a rest in a notch, and a loss of contact at an equator
FIGURE1_RADII = (1.0, 0.8, 0.8, 0.6, 0.6, 0.6)
FIGURE1_X = (-2.4, 1.6, 2.1, 0.5, 1.1, 0.2)


def _disks(ax, centres, radii, **style):
    ax.add_collection(EllipseCollection(
        2 * np.asarray(radii), 2 * np.asarray(radii), np.zeros(len(radii)), units="xy",
        offsets=np.asarray(centres), offset_transform=ax.transData, **style))


def _path_points(path, positions, radii, radius, top):
    """Polyline of a recorded path; rolls are drawn as arcs around the partner."""
    points = []
    for kind, partner, x, y in path:
        if kind == PATH_START:
            points.append((x, top))
            continue
        if kind == PATH_ROLL and points:
            cx, cy = positions[partner]
            rho = radius + radii[partner]
            a0 = math.atan2(points[-1][1] - cy, points[-1][0] - cx)
            a1 = math.atan2(y - cy, x - cx)
            for t in np.linspace(0.0, 1.0, 24)[1:]:
                a = a0 + t * (a1 - a0)
                points.append((cx + rho * math.cos(a), cy + rho * math.sin(a)))
            continue
        points.append((x, y))
    return np.array(points)


def figure1(path):
    """The sketch of the algorithm (paper Fig. 1) from a recorded run of six particles."""
    sim = Simulation(OpenFloor(), seed=0)
    sim.deposit(6, Explicit(FIGURE1_RADII), InsertionPoints(FIGURE1_X), record_paths=1000)
    packing = sim.packing
    positions, radii = packing.positions, packing.radii
    top = float((positions[:, 1] + radii).max()) + 2.5
    figure = Figure(figsize=(12, 6.5))
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 3)
    events = {}
    for k, ax in enumerate(axes.flat):
        _disks(ax, positions[:k], radii[:k], facecolors="0.85", edgecolors="black", linewidths=1)
        trace = _path_points(sim.paths[k], positions, radii, radii[k], top)
        ax.plot(trace[:, 0], trace[:, 1], ":", color="tab:red", lw=1.5)
        _disks(ax, positions[k:k + 1], radii[k:k + 1], facecolors="none",
               edgecolors="tab:red", linewidths=1.5, linestyle="--")
        kinds = [kind for kind, *_ in sim.paths[k]]
        events[k + 1] = {"falls": kinds.count(PATH_FALL), "rolls": kinds.count(PATH_ROLL),
                         "rests_on": [int(s) for s in packing.supports[k]]}
        ax.axhline(0.0, color="black", lw=1)
        ax.set_xlim(-5, 6)
        ax.set_ylim(-0.3, top)
        ax.set_aspect("equal")
        ax.set_title(f"particle {k + 1}: {events[k + 1]['falls']} fall(s), "
                     f"{events[k + 1]['rolls']} roll(s)", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    path_kinds = {PATH_START, PATH_FALL, PATH_ROLL, PATH_REST}
    assert all(step[0] in path_kinds for path_ in sim.paths.values() for step in path_)
    figure.tight_layout()
    save_figure(figure, path, 100)
    return {"particles": events}


def figure6(path, counts=(100, 1400), seed=1):
    """Snapshots of a growing heap with the surface particles filled (paper Fig. 6)."""
    sim = Simulation(OpenFloor(), seed=seed)
    sizes = EqualMassPerRadius(0.5, 1.0)
    figure = Figure(figsize=(12, 5.5))
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(counts))
    surface = {}
    done = 0
    for ax, n in zip(np.atleast_1d(axes), counts):
        sim.deposit(n - done, sizes)
        done = n
        snapshot = sim.packing
        render(snapshot, ax=ax, color_by="none", highlight_surface=True, title=f"N = {n}")
        surface[n] = int(snapshot.surface.sum())
    save_figure(figure, path, 100)
    return {"surface_particles": surface}


def figure8(path, n=100_000, seed=1):
    """A heap of two radii with close-ups and the measured stratification (paper Fig. 8)."""
    packing = Simulation(OpenFloor(), seed=seed).deposit(n, Discrete([0.5, 1.0])).packing
    result = analyze(packing)
    height = result["height"]
    closeups = []
    for name in ("left", "right"):
        part = result["stratification"].get(name)
        if part and part["region"]:
            x0, x1, y0, y1 = part["region"]
            size = min(60.0, x1 - x0)
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            closeups.append((cx - size / 2, cx + size / 2, cy - size / 2, cy + size / 2))
    closeups.append((-30.0, 30.0, height - 60.0, height))
    strat = result["stratification"]
    significance = "n/a" if strat["significance"] is None else f"{strat['significance']:.2f}"
    render(packing, path, color_by="radius", closeups=closeups,
           title=f"N = {n}: stratification significance {significance}"
                 f" ({'detected' if strat['detected'] else 'not detected'})")
    return {"n": n, "angle_of_repose_deg": result["angle_of_repose_deg"],
            "stratification": strat}


def figure15(path, max_n=100_000, box_n=100_000):
    """CPU time against N (paper Fig. 15) from :func:`btr.bench.run_benchmark`."""
    result = bench.run_benchmark(max_n=max_n, box_n=box_n, measure_compile=False)
    bench.write_plot(result, path)
    return {"heap_exponent": result["heap_exponent"],
            "heap": [(r["n"], r["seconds"]) for r in result["heap"]]}


#: name -> (function, default file name)
FIGURES = {
    "fig1": (figure1, "fig1_algorithm.png"),
    "fig6": (figure6, "fig6_growing_heap.png"),
    "fig8": (figure8, "fig8_stratification.png"),
    "fig15": (figure15, "fig15_cpu_time.png"),
}
