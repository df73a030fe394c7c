"""The paper's Figs. 10 and 11 (the nano-powder, Sec. 5) from real runs.

The paper's system is N = 6·10^6 particles, R uniform in (0.9, 1.1), in a
box L = 8000 wide, blocks of 50 mean diameters, initial clusters of 3, 18
cycles (``--full``). The default is a reduced system with the same shape of
the heap (N / L^2 as in the paper, so that the height stays about L) and the
paper's blocks of 50 mean diameters: N = 6·10^4, L = 800 (8 blocks across
instead of 80), about a minute on one core.
"""
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..analysis.fractal import Relaxation, relaxation_law
from ..applications.powder import Powder
from ..pictures import render
from ..pictures.files import save_figure

#: the paper's system (Sec. 5)
PAPER_N = 6_000_000
PAPER_WIDTH = 8000.0
PAPER_BLOCK = 50.0
#: the paper's fit of Fig. 11, <h> = A - B exp(-n / tau), for PAPER_N and PAPER_WIDTH
PAPER_FIT = (9450.0, 5000.0, 6.0)
#: the default reduced system: the paper's N / L^2 and block side
DEFAULT_WIDTH = 800.0
DEFAULT_N = round(PAPER_N * (DEFAULT_WIDTH / PAPER_WIDTH) ** 2)
DEFAULT_BLOCK = PAPER_BLOCK


def run_powder(n=DEFAULT_N, width=DEFAULT_WIDTH, block=DEFAULT_BLOCK, cycles=18,
               initial_cluster=3, seed=1, snapshots=(), progress=False):
    """A powder run; returns (Powder, {cycle: packing}) with the packings
    after the cycles in ``snapshots``."""
    powder = Powder(n, width, block=block, initial_cluster=initial_cluster, seed=seed)
    kept = {}

    def keep(record, packing):
        if record["cycle"] in snapshots:
            kept[record["cycle"]] = packing

    powder.run(cycles, progress=progress, observer=keep)
    return powder, kept


def paper_heights(cycles, n, width):
    """The paper's fit of Fig. 11 scaled to ``n`` particles in a box ``width``
    wide: at the same packing fraction the height goes as N / L."""
    scale = (n / width) / (PAPER_N / PAPER_WIDTH)
    a, b, tau = PAPER_FIT
    return scale * relaxation_law(cycles, a, b, tau)


def figure10(path, n=DEFAULT_N, width=DEFAULT_WIDTH, block=DEFAULT_BLOCK, cycles=18, seed=1):
    """The powder after the initial deposit of clusters of 3 and after
    ``cycles`` cycles, surface particles filled (paper Fig. 10)."""
    powder, kept = run_powder(n, width, block, cycles, seed=seed, snapshots=(0, cycles))
    figure = Figure(figsize=(12, 6.5))
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, 2)
    top = max(float(np.max(p.positions[:, 1] + p.radii)) for p in kept.values())
    for ax, cycle in zip(axes, (0, cycles)):
        row = powder.table[cycle]
        render(kept[cycle], ax=ax, color_by="none", highlight_surface=True,
               title=f"{'initial deposit (clusters of 3)' if cycle == 0 else f'after {cycle} cycles'}"
                     f": <h> = {row['mean_height']:.4g}, phi = {row['packing_fraction']:.3f}")
        ax.set_xlim(0.0, width)
        ax.set_ylim(0.0, 1.02 * top)
    save_figure(figure, path, 100)
    return {"n": n, "width": width, "block_diameters": block, "cycles": cycles,
            "packing_fraction": {c: powder.table[c]["packing_fraction"] for c in kept},
            "surface_particles": {c: int(kept[c].surface.sum()) for c in kept}}


def figure11(path, n=DEFAULT_N, width=DEFAULT_WIDTH, block=DEFAULT_BLOCK, cycles=18, seed=1):
    """<h> against the cycle number with the fit A - B exp(-n/tau), beside
    the paper's fit scaled to the system (paper Fig. 11)."""
    powder, _ = run_powder(n, width, block, cycles, seed=seed)
    fit = Relaxation(first=1).compute(powder.table)
    figure = Figure(figsize=(7, 5))
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    cycle = np.array([row["cycle"] for row in powder.table], dtype=float)
    height = np.array([row["mean_height"] for row in powder.table])
    ax.plot(cycle, height, "D", ms=5, color="black", label="measured <h>")
    fine = np.linspace(1.0, cycle.max(), 200)
    ax.plot(fine, relaxation_law(fine, fit.amplitude, fit.decrement, fit.tau), "-",
            color="tab:blue",
            label=f"fit {fit.amplitude:.4g} - {fit.decrement:.4g} exp(-n/{fit.tau:.2f})")
    a, b, tau = PAPER_FIT
    ax.plot(fine, paper_heights(fine, n, width), "--", color="tab:red",
            label=f"paper {a:g} - {b:g} exp(-n/{tau:g}), scaled by N/L")
    ax.set_xlabel("cycle n")
    ax.set_ylabel("mean height <h>")
    ax.set_title(f"N = {n}, L = {width:g}, blocks of {block:g} diameters")
    ax.legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, path, 100)
    last = powder.table[-1]
    return {"n": n, "width": width, "block_diameters": block,
            "fit": {"A": fit.amplitude, "B": fit.decrement, "tau": fit.tau,
                    "errors": list(fit.errors)},
            "paper_fit_scaled": {"A": float(paper_heights(math.inf, n, width)),
                                 "tau": tau},
            "final_packing_fraction": last["packing_fraction"],
            "final_packing_fraction_bulk": last["packing_fraction_bulk"],
            "heights": [row["mean_height"] for row in powder.table]}


#: name -> (function, default file name)
FIGURES = {
    "fig10": (figure10, "fig10_powder.png"),
    "fig11": (figure11, "fig11_powder_height.png"),
}

#: the options of ``btr paper --full``
FULL = {"n": PAPER_N, "width": PAPER_WIDTH, "block": PAPER_BLOCK}
