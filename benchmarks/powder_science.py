"""The nano-powder against the literature (README, "Rigid clusters, clumps
and the nano-powder", validation rows; issue 13):

* ``fractal3d``: the 3D fractal dimension (Topic, Weuster, Poeschel, Wolf,
  NJP 17, 013024 (2015): D = 2.1 +- 0.1). A 3D powder (chains of 3, radii
  uniform in (0.9, 1.1), walled box) runs its cycles; on the last cycles D
  is measured in the bulk window by the pair correlation (the cumulative
  N(r) ~ r^D and the shell density C(r) ~ r^(D-3)) and by box counting,
  over the fit range [rmin, l/2], with the local slopes that show where
  the two differ and why. ``<h>`` is fitted with A - B exp(-n/tau) to say
  whether it is stationary.
* ``relaxation2d``: tau against the block side l in 2D (Schwager, Wolf,
  Poeschel, PRL 100, 218002 (2008): linear in l; the paper: tau = 6 cycles at
  l = 50). For each l and seed a 2D powder in a box ``--box-blocks`` blocks
  wide and about ``--height-blocks`` blocks high runs ``max(12, 0.6 l)``
  cycles; tau from <h>(n) = A - B exp(-n/tau) fitted from cycle 1, per seed
  and for the mean curve of the seeds; then tau = a + b l (weighted least
  squares), tau = c l and tau ~ l^alpha.

* ``paper2d``: why btr's powder at the paper's parameters ends looser than
  the paper's (0.196 against about 0.25). The paper's system scaled down
  (by default 16 times: N = 3.75e5, L = 2000, the paper's N / L^2, so the
  heap has the paper's shape) runs for each block side, initial state and
  seed; <h>(n) of the mean curve is fitted with A - B exp(-n/tau) from
  cycle 1 and A, B scaled to the paper's N / L, beside the paper's
  9450 - 5000 exp(-n/6), with phi(1) and the final fraction. ``--initial``
  takes 1 (single particles), 3 (btr's chains of 3) or ``triangles`` (three
  mutually touching particles: an experiment of this script, not an option
  of btr).

Run (the default is small, about a minute once Numba's cache is warm)::

    python benchmarks/powder_science.py fractal3d
    python benchmarks/powder_science.py fractal3d -n 250000 --width 160 --block 20 \\
        --cycles 14 --json /tmp/f20.json
    python benchmarks/powder_science.py relaxation2d
    python benchmarks/powder_science.py relaxation2d --blocks 10 20 35 50 --seeds 1 2 3 4 \\
        --json /tmp/tau.json
    python benchmarks/powder_science.py plot --fractal /tmp/f20.json --tau /tmp/tau.json \\
        --output docs/powder_science.png
    python benchmarks/powder_science.py paper2d --blocks 25 50 --initial 3 1 triangles

Lengths: block sides in mean diameters (``--block``, as ``btr powder``),
distances and widths in length units (mean radius 1). Times are CPU
seconds (``time.process_time``).
"""
import argparse
import json
import math
import sys
import time

import numpy as np

from btr.analysis.fractal import BoxCountingDimension, CorrelationDimension, Relaxation
from btr.analysis.windows import bulk_window
from btr.applications.powder import Powder

#: 2D final fractions used only to size the boxes (README: 0.365 at l = 10,
#: 0.254 at l = 25, 0.20 at l = 50; phi ~ l^(D - 2) with D about 1.7)
_PHI_2D_AT_10 = 0.37
_D_2D = 1.7


def local_slopes(x, y):
    """d log y / d log x between consecutive points, at their geometric
    mid-points: ``(mid (K-1,), slope (K-1,))``."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    return np.sqrt(x[1:] * x[:-1]), np.diff(np.log(y)) / np.diff(np.log(x))


def measure_dimension(packing, rmin, rmax, margin=5.0, bins=16):
    """D of one 3D (or 2D) packing by the pair correlation and by box
    counting over [rmin, rmax] (length units) in its bulk window.

    Returns a JSON-ready dict: ``window``; ``correlation`` (the fit of the
    cumulative N(r)), ``shell`` (the fit of the shell density C(r) ~
    r^(D - d), reported as D), ``box_counting``; the curves and their local
    slopes; the mean number density of the window.
    """
    dim = packing.dim
    window = bulk_window(packing, margin)
    if window is None:
        raise SystemExit("the packing has no bulk window: larger runs are needed")
    correlation = CorrelationDimension(rmin, rmax, bins=bins, window=window).compute(packing)
    boxes = BoxCountingDimension(rmin, rmax, bins=bins, window=window).compute(packing)
    shell_r = correlation.shell_r
    shell_c = correlation.correlation
    keep = shell_c > 0
    slope, _ = np.polyfit(np.log(shell_r[keep]), np.log(shell_c[keep]), 1)
    lengths = np.array(window[1::2]) - np.array(window[0::2])
    positions = packing.positions
    inside = np.all((positions >= np.array(window[0::2])) & (positions <= np.array(window[1::2])),
                    axis=1)
    density = float(inside.sum()) / float(np.prod(lengths))
    mass_mid, mass_slope = local_slopes(correlation.r, correlation.mass)
    box_mid, box_slope = local_slopes(boxes.sides, boxes.boxes)
    return {"window": [float(v) for v in window], "fit_range": [float(rmin), float(rmax)],
            "correlation": correlation.dimension, "shell": float(slope) + dim,
            "box_counting": boxes.dimension, "density": density,
            "r": correlation.r.tolist(), "mass": correlation.mass.tolist(),
            "shell_r": shell_r.tolist(), "shell_c": shell_c.tolist(),
            "sides": boxes.sides.tolist(), "boxes": boxes.boxes.tolist(),
            "mass_local": [mass_mid.tolist(), mass_slope.tolist()],
            "box_local": [box_mid.tolist(), (-box_slope).tolist()]}


def fragment_dimension(packing, rmin, rmax, bins=16, smallest=10):
    """D of the fragments themselves (the bodies of the last cycle: the
    connected parts of the previous packing's blocks): the mean number of
    particles of the same body within r of a particle, N_self(r) ~ r^D,
    fitted over [rmin, rmax]; and the mass-radius law of the bodies, M ~
    Rg^D, over the bodies of at least ``smallest`` particles.

    Returns a JSON-ready dict (``self_correlation``, ``mass_radius``, the
    curves)."""
    from scipy.spatial.distance import pdist

    positions = np.asarray(packing.positions)
    starts = packing.body_starts
    sizes = np.diff(starts)
    radii = np.geomspace(rmin, rmax, bins)
    edges = np.concatenate([[0.0], radii])
    counts = np.zeros(bins)
    masses, gyration = [], []
    for b in np.flatnonzero(sizes >= 2):
        members = positions[starts[b]:starts[b + 1]]
        counts += np.histogram(pdist(members), bins=edges)[0]
        if sizes[b] >= smallest:
            centred = members - members.mean(axis=0)
            masses.append(float(sizes[b]))
            gyration.append(float(np.sqrt(np.mean(np.sum(centred ** 2, axis=1)))))
    mass = 2.0 * np.cumsum(counts) / positions.shape[0]
    keep = mass > 0
    slope, _ = np.polyfit(np.log(radii[keep]), np.log(mass[keep]), 1)
    masses = np.array(masses)
    gyration = np.array(gyration)
    mr_slope, _ = np.polyfit(np.log(gyration), np.log(masses), 1)
    mid, local = local_slopes(radii[keep], mass[keep])
    return {"self_correlation": float(slope), "mass_radius": float(mr_slope),
            "r": radii.tolist(), "self_mass": mass.tolist(),
            "self_local": [mid.tolist(), local.tolist()],
            "bodies": int(sizes.size), "bodies_fitted": int(masses.size),
            "largest": int(sizes.max()), "masses": masses.tolist(),
            "gyration": gyration.tolist()}


def background_dimension(measure):
    """D from the shell density with the mean density of the window taken
    off, C(r) - rho ~ r^(D - d) (the other fragments add a nearly uniform
    density to C(r) that bends the plain fit towards d); over the shells
    where C(r) exceeds twice the mean. Returns (D, shells used)."""
    r = np.array(measure["shell_r"])
    c = np.array(measure["shell_c"])
    rho = measure["density"]
    dim = len(measure["window"]) // 2
    keep = c > 2.0 * rho
    if keep.sum() < 3:
        return float("nan"), int(keep.sum())
    slope, _ = np.polyfit(np.log(r[keep]), np.log(c[keep] - rho), 1)
    return float(slope) + dim, int(keep.sum())


def _relaxation(table, first=1, quiet=False):
    """(A, tau, tau error) of <h>(n) from cycle ``first``, or NaNs when the
    fit fails."""
    try:
        fit = Relaxation(first=first).compute(table)
    except Exception as error:  # a flat or noisy curve: no fit, reported as NaN
        if not quiet:
            print(f"  relaxation fit failed: {error}", file=sys.stderr)
        return float("nan"), float("nan"), float("nan")
    span = float(fit.cycles.max() - fit.cycles.min())
    if not (fit.amplitude > 0 and 0 < fit.tau < 3.0 * span):
        # the noise fitted as a slow drift (tau beyond the run, A < 0): no
        # relaxation time can be read from this curve
        if not quiet:
            print(f"  relaxation fit rejected: A = {fit.amplitude:.4g}, tau = {fit.tau:.4g}",
                  file=sys.stderr)
        return float("nan"), float("nan"), float("nan")
    return fit.amplitude, fit.tau, fit.errors[2]


def run_fractal3d(n, width, block, cycles, seed, measure_last, rmin_diameters, margin,
                  save=None):
    """One 3D powder run and D on its last ``measure_last`` cycles."""
    powder = Powder(n, width, dim=3, block=block, initial_cluster=3, seed=seed)
    diameter = powder.sizes.rmin + powder.sizes.rmax
    rmax = 0.5 * powder.block_length
    # small blocks: l/2 is only a few diameters, the fit starts below it
    rmin = min(rmin_diameters * diameter, 0.5 * rmax)
    measures = []
    clock = [time.process_time()]

    def observe(record, packing):
        seconds = time.process_time() - clock[0]
        line = (f"  cycle {record['cycle']:3d}  <h> {record['mean_height']:9.2f}  "
                f"phi {record['packing_fraction']:.4f}  fragments {record['n_fragments']:6d}  "
                f"cpu {seconds:6.1f} s")
        record["cpu_seconds"] = seconds
        if record["cycle"] > cycles - measure_last:
            result = measure_dimension(packing, rmin, rmax, margin)
            result["cycle"] = record["cycle"]
            measures.append(result)
            line += (f"  D: N(r) {result['correlation']:.3f}  C(r) {result['shell']:.3f}  "
                     f"boxes {result['box_counting']:.3f}")
            if save:
                packing.save(f"{save}_l{block:g}_c{record['cycle']}.npz")
        print(line, flush=True)
        clock[0] = time.process_time()

    print(f"3D powder: N = {n}, box {width:g} x {width:g}, l = {block:g} diameters "
          f"({powder.block_length:g}), {cycles} cycles, seed {seed}; fit {rmin:g}..{rmax:g}",
          flush=True)
    powder.run(cycles, observer=observe)
    amplitude, tau, tau_error = _relaxation(powder.table)
    heights = np.array([row["mean_height"] for row in powder.table])
    last = heights[-min(5, heights.size):]
    return {"n": n, "width": width, "block": block, "block_length": powder.block_length,
            "cycles": cycles, "seed": seed, "table": powder.table, "measures": measures,
            "relaxation": {"A": amplitude, "tau": tau, "tau_error": tau_error},
            "last5_height": [float(last.mean()), float(last.std(ddof=1)) if last.size > 1
                             else 0.0],
            "cpu_per_cycle": float(np.median([row["cpu_seconds"] for row in powder.table[1:]]))
            if len(powder.table) > 1 else float("nan")}


def _summary_fractal(results):
    print()
    print("| N | box | l (diam.) | cycles | <h> last 5 | fit A, tau | fit range | "
          "D, N(r) | D, C(r) | D, boxes | phi | CPU s/cycle |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for run in results:
        ms = run["measures"]
        stats = {}
        for key in ("correlation", "shell", "box_counting"):
            values = np.array([m[key] for m in ms])
            spread = values.std(ddof=1) if values.size > 1 else 0.0
            stats[key] = f"{values.mean():.2f} ± {spread:.2f}"
        relax = run["relaxation"]
        lo, hi = ms[-1]["fit_range"]
        phi = np.mean([row["packing_fraction"] for row in run["table"][-5:]])
        print(f"| {run['n']} | {run['width']:g} | {run['block']:g} | {run['cycles']} | "
              f"{run['last5_height'][0]:.1f} ± {run['last5_height'][1]:.1f} | "
              f"{relax['A']:.1f}, {relax['tau']:.2f} ± {relax['tau_error']:.2f} | "
              f"{lo:g}–{hi:g} | {stats['correlation']} | {stats['shell']} | "
              f"{stats['box_counting']} | {phi:.4f} | {run['cpu_per_cycle']:.1f} |")
    for run in results:
        m = run["measures"][-1]
        print(f"\nlocal slopes, l = {run['block']:g}, cycle {m['cycle']} "
              f"(r or s in mean diameters):")
        diameter = 2.0
        r, s = m["mass_local"]
        b, t = m["box_local"]
        print("  N(r): " + "  ".join(f"{x / diameter:.1f}:{y:.2f}" for x, y in zip(r, s)))
        print("  boxes: " + "  ".join(f"{x / diameter:.1f}:{y:.2f}" for x, y in zip(b, t)))


def fit_tau_law(blocks, taus, errors):
    """tau = a + b l (weighted least squares), tau = c l and tau = k l^alpha.

    Returns a dict with the parameters, their standard errors and chi^2 per
    degree of freedom of the two linear laws."""
    l = np.asarray(blocks, dtype=np.float64)
    t = np.asarray(taus, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    w = 1.0 / e ** 2
    design = np.stack([np.ones_like(l), l], axis=1)
    normal = design.T @ (design * w[:, None])
    cov = np.linalg.inv(normal)
    a, b = cov @ (design.T @ (w * t))
    chi2 = float(np.sum(w * (t - a - b * l) ** 2))
    c = float(np.sum(w * l * t) / np.sum(w * l * l))
    c_error = float(1.0 / math.sqrt(np.sum(w * l * l)))
    chi2_c = float(np.sum(w * (t - c * l) ** 2))
    # power law: weighted fit in logs, relative errors as weights
    wl = (t / e) ** 2
    design_log = np.stack([np.ones_like(l), np.log(l)], axis=1)
    cov_log = np.linalg.inv(design_log.T @ (design_log * wl[:, None]))
    _, alpha = cov_log @ (design_log.T @ (wl * np.log(t)))
    dof = max(1, l.size - 2)
    return {"a": float(a), "a_error": float(math.sqrt(cov[0, 0])), "b": float(b),
            "b_error": float(math.sqrt(cov[1, 1])), "chi2_dof": chi2 / dof,
            "c": c, "c_error": c_error, "chi2_dof_c": chi2_c / max(1, l.size - 1),
            "alpha": float(alpha), "alpha_error": float(math.sqrt(cov_log[1, 1]))}


def relaxation_size(block, box_blocks, height_blocks, rmean=1.0):
    """(N, width) of a 2D box ``box_blocks`` blocks wide holding about
    ``height_blocks`` blocks' height at the expected final fraction."""
    block_length = block * 2.0 * rmean
    width = box_blocks * block_length
    phi = _PHI_2D_AT_10 * (block / 10.0) ** (_D_2D - 2.0)
    area = width * height_blocks * block_length
    n = int(round(phi * area / (math.pi * rmean ** 2 * 1.0033)))
    return n, width


def run_relaxation2d(block, seed, box_blocks, height_blocks, cycles):
    n, width = relaxation_size(block, box_blocks, height_blocks)
    powder = Powder(n, width, dim=2, block=block, initial_cluster=3, seed=seed)
    start = time.process_time()
    powder.run(cycles)
    seconds = time.process_time() - start
    amplitude, tau, tau_error = _relaxation(powder.table)
    heights = [row["mean_height"] for row in powder.table]
    print(f"  l = {block:5g}  seed {seed}  N = {n:7d}  box {width:7g}  cycles {cycles:3d}  "
          f"tau = {tau:6.2f} ± {tau_error:5.2f}  A = {amplitude:8.1f}  "
          f"phi_end = {powder.table[-1]['packing_fraction']:.3f}  cpu {seconds:6.1f} s",
          flush=True)
    return {"block": block, "seed": seed, "n": n, "width": width, "cycles": cycles,
            "heights": heights, "fractions": [row["packing_fraction"] for row in powder.table],
            "tau": tau, "tau_error": tau_error, "A": amplitude, "cpu": seconds}


def summarise_relaxation(runs, bootstrap=200):
    """Per l: per-seed tau (mean, standard error), the fit of the seeds' mean
    curve (each seed's <h> divided by its last value) with its spread (half
    the 16-84 % range) over ``bootstrap`` resamplings of the seeds."""
    rows = []
    for block in sorted({run["block"] for run in runs}):
        mine = [run for run in runs if run["block"] == block]
        taus = np.array([run["tau"] for run in mine])
        good = np.isfinite(taus) & (taus > 0)
        mean = float(taus[good].mean()) if good.any() else float("nan")
        sem = float(taus[good].std(ddof=1) / math.sqrt(good.sum())) if good.sum() > 1 \
            else float("nan")
        length = min(len(run["heights"]) for run in mine)
        curve = np.mean([np.array(run["heights"][:length]) / run["heights"][-1]
                         for run in mine], axis=0)
        _, tau_curve, tau_curve_error = _relaxation((np.arange(length), curve))
        # the spread of the mean curve's tau over resampled seeds (the fit's
        # own error assumes independent points; the cycles of one run are not)
        heights = np.array([np.array(run["heights"][:length]) / run["heights"][-1]
                            for run in mine])
        draws = np.random.default_rng(12345).integers(0, len(mine), (bootstrap, len(mine)))
        resampled = []
        for pick in draws:
            _, tau_b, _ = _relaxation((np.arange(length), heights[pick].mean(axis=0)),
                                      quiet=True)
            resampled.append(tau_b)
        resampled = np.array(resampled)
        finite = np.isfinite(resampled)
        # half the 16-84 % range: the resampled fits of short relaxations have
        # long tails (a resample without the slow seeds gives tau near 0)
        tau_boot = float(np.diff(np.percentile(resampled[finite], [16.0, 84.0]))[0] / 2.0) \
            if finite.sum() > 2 else float("nan")
        rows.append({"block": block, "seeds": len(mine), "n": mine[0]["n"],
                     "width": mine[0]["width"], "cycles": mine[0]["cycles"],
                     "taus": taus.tolist(), "tau_mean": mean, "tau_sem": sem,
                     "tau_curve": tau_curve, "tau_curve_error": tau_curve_error,
                     "tau_boot": tau_boot, "boot_failed": int((~finite).sum()),
                     "phi_end": float(np.mean([np.mean(run["fractions"][-5:]) for run in mine])),
                     "cpu": float(np.median([run["cpu"] for run in mine]))})
    return rows


def _print_relaxation(rows):
    print()
    print("| l (diam.) | N | box | cycles | seeds | tau per seed | tau, mean ± s.e. of seeds | "
          "tau of the mean curve ± bootstrap | phi, last 5 | CPU s per run |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        per_seed = ", ".join(f"{t:.1f}" for t in row["taus"])
        print(f"| {row['block']:g} | {row['n']} | {row['width']:g} | {row['cycles']} | "
              f"{row['seeds']} | {per_seed} | {row['tau_mean']:.2f} ± {row['tau_sem']:.2f} | "
              f"{row['tau_curve']:.2f} ± {row['tau_boot']:.2f} | {row['phi_end']:.3f} | "
              f"{row['cpu']:.0f} |")
    usable = [row for row in rows if math.isfinite(row["tau_boot"]) and row["tau_boot"] > 0
              and math.isfinite(row["tau_curve"])]
    if len(usable) >= 3:
        law = fit_tau_law([r["block"] for r in usable], [r["tau_curve"] for r in usable],
                          [r["tau_boot"] for r in usable])
        print(f"\ntau = a + b l: a = {law['a']:.2f} ± {law['a_error']:.2f}, "
              f"b = {law['b']:.4f} ± {law['b_error']:.4f} per diameter, "
              f"chi2/dof = {law['chi2_dof']:.2f}")
        print(f"tau = c l:     c = {law['c']:.4f} ± {law['c_error']:.4f}, "
              f"chi2/dof = {law['chi2_dof_c']:.2f}")
        print(f"tau ~ l^alpha: alpha = {law['alpha']:.2f} ± {law['alpha_error']:.2f}")
        return law
    return None


def plot(fractal_files, tau_files, output, analysis_files=()):
    """The figure: 3D C(r) over the mean density, box counts and the local
    slopes of both (and of the fragments' own N_self(r) from ``analyse``
    files), 2D tau against l."""
    from matplotlib.figure import Figure

    runs = [run for path in fractal_files for run in json.load(open(path))["runs"]]
    runs.sort(key=lambda run: run["block"])
    tau_runs = [run for path in tau_files for run in json.load(open(path))["runs"]]
    fragments = [(path, row["fragments"]) for path in analysis_files
                 for row in json.load(open(path))["rows"] if "fragments" in row]
    panels = (3 if runs else 0) + (1 if tau_runs else 0)
    figure = Figure(figsize=(4.0 * panels, 3.8), layout="constrained")
    axes = list(np.atleast_1d(figure.subplots(1, panels)))
    diameter = 2.0
    if runs:
        ax_c, ax_b, ax_s = axes[0], axes[1], axes[2]
        for run in runs:
            m = run["measures"][-1]
            r = np.array(m["shell_r"]) / diameter
            line, = ax_c.loglog(r, np.array(m["shell_c"]) / m["density"], "o-", ms=3,
                                label=f"l = {run['block']:g}")
            colour = line.get_color()
            s = np.array(m["sides"]) / diameter
            ax_b.loglog(s, np.array(m["boxes"]) / m["boxes"][0], "s-", ms=3, color=colour,
                        label=f"l = {run['block']:g}: D = {m['box_counting']:.2f}")
            mid, slope = m["mass_local"]
            ax_s.semilogx(np.array(mid) / diameter, slope, "o-", ms=3, color=colour,
                          label=f"N(r), l = {run['block']:g}")
            mid, slope = m["box_local"]
            ax_s.semilogx(np.array(mid) / diameter, slope, "s:", ms=3, color=colour)
        for path, f in fragments:
            mid, slope = f["self_local"]
            ax_s.semilogx(np.array(mid) / diameter, slope, "^--", ms=3, color="0.3",
                          label=f"own fragments, {path.rsplit('/', 1)[-1]}")
        guide = np.geomspace(1.0, 10.0, 10)
        ax_c.loglog(guide, 1.5 * (guide / 2.0) ** -0.9, "k--", lw=0.8, label="r^-0.9 (D = 2.1)")
        ax_b.loglog(guide, (guide / 2.0) ** -2.1, "k--", lw=0.8, label="s^-2.1")
        for ax in (ax_c, ax_b, ax_s):
            ax.set_xlabel("r or s (mean diameters)")
        ax_c.set_ylabel("C(r) / mean density")
        ax_c.set_title("3D pair correlation (bulk window)")
        ax_b.set_ylabel("occupied boxes N(s) / N(s_min)")
        ax_b.set_title("3D box counting")
        ax_s.axhspan(2.0, 2.2, color="0.85", label="literature 2.1 ± 0.1")
        ax_s.set_ylabel("local slope (N(r): o-, boxes: s:)")
        ax_s.set_title("local dimension")
        for ax in (ax_c, ax_b, ax_s):
            ax.legend(fontsize=6)
    if tau_runs:
        ax = axes[-1]
        rows = summarise_relaxation(tau_runs)
        blocks = np.array([row["block"] for row in rows])
        ax.errorbar(blocks, [row["tau_curve"] for row in rows],
                    yerr=[row["tau_boot"] for row in rows], fmt="o", capsize=3,
                    label="2D, mean curve of the seeds ± bootstrap")
        top = 1.6 * max([row["tau_curve"] + row["tau_boot"] for row in rows
                         if math.isfinite(row["tau_curve"]) and math.isfinite(row["tau_boot"])]
                        + [6.0])
        seeds = [(run["block"], run["tau"]) for run in tau_runs
                 if math.isfinite(run["tau"]) and run["tau"] < top]
        if seeds:
            ax.plot(*zip(*seeds), ".", color="0.6", label="single seeds")
        usable = [row for row in rows if math.isfinite(row["tau_boot"]) and row["tau_boot"] > 0
                  and math.isfinite(row["tau_curve"])]
        if len(usable) >= 3:
            law = fit_tau_law([r["block"] for r in usable], [r["tau_curve"] for r in usable],
                              [r["tau_boot"] for r in usable])
            fine = np.linspace(0.0, blocks.max() * 1.05, 50)
            ax.plot(fine, law["a"] + law["b"] * fine, "-",
                    label=f"{law['a']:.2f} + {law['b']:.3f} l")
        ax.plot([50], [6], "k*", ms=9, label="paper, l = 50")
        ax.set_xlabel("block side l (mean diameters)")
        ax.set_ylabel("relaxation time tau (cycles)")
        ax.set_xlim(left=0)
        ax.set_ylim(0, top)
        ax.legend(fontsize=7)
    figure.savefig(output, dpi=110)
    print(f"wrote {output}")


def analyse(paths, block, ranges, margins, rmin_self=2.0):
    """D of saved 3D powder packings over several fit ranges and bulk
    margins, both ways, with the mean density taken off C(r), and of the
    fragments themselves. ``block`` in mean diameters; ``ranges`` a list of
    (rmin, rmax) in mean diameters ("h" for rmax: l/2)."""
    from btr.packing import load

    rows = []
    for path in paths:
        packing = load(path)
        diameter = 2.0 * float(packing.radii.mean())
        half = 0.5 * block
        for margin in margins:
            for lo, hi in ranges:
                hi = half if hi == "h" else float(hi)
                m = measure_dimension(packing, lo * diameter, hi * diameter, margin)
                d_bg, used = background_dimension(m)
                rows.append({"file": path, "margin": margin, "range": [lo, hi],
                             "correlation": m["correlation"], "shell": m["shell"],
                             "background": d_bg, "background_shells": used,
                             "box_counting": m["box_counting"], "density": m["density"],
                             "window": m["window"]})
        fragments = fragment_dimension(packing, rmin_self * diameter, half * diameter)
        rows.append({"file": path, "fragments": fragments})
    print("| file | margin (diam.) | fit range (diam.) | D, N(r) | D, C(r) | "
          "D, C(r) - mean | D, boxes |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        if "fragments" in row:
            continue
        print(f"| {row['file'].rsplit('/', 1)[-1]} | {row['margin']:g} | "
              f"{row['range'][0]:g}–{row['range'][1]:g} | {row['correlation']:.3f} | "
              f"{row['shell']:.3f} | {row['background']:.3f} ({row['background_shells']}) | "
              f"{row['box_counting']:.3f} |")
    print("\n| file | bodies | largest | D, N_self(r) 2..l/2 | D, M ~ Rg^D (M >= 10) | "
          "local slopes of N_self |")
    print("|---|---|---|---|---|---|")
    for row in rows:
        if "fragments" not in row:
            continue
        f = row["fragments"]
        local = "  ".join(f"{x / 2.0:.1f}:{y:.2f}" for x, y in zip(*f["self_local"]))
        print(f"| {row['file'].rsplit('/', 1)[-1]} | {f['bodies']} | {f['largest']} | "
              f"{f['self_correlation']:.3f} | {f['mass_radius']:.3f} ({f['bodies_fitted']}) | "
              f"{local} |")
    return rows


#: the paper's fit of Fig. 11 (A, B, tau) for N = 6e6, L = 8000, and phi = 2364 / <h>
_PAPER_FIT = (9450.0, 5000.0, 6.0)
_PAPER_N, _PAPER_WIDTH = 6_000_000, 8000.0


def triangles(k, n, sizes, rng, dim):
    """Initial bodies of three mutually touching disks (instead of btr's
    straight chains), uniformly rotated: the replacement of
    :func:`btr.applications.powder.chains` for ``paper2d --initial
    triangles`` (2D, k = 3; a shorter last body is a chain)."""
    from btr.applications import powder as powder_module

    if k != 3 or dim != 2:
        raise SystemExit("triangles are bodies of 3 disks in 2D")
    radii = sizes.sample(n, rng)
    body = np.arange(n, dtype=np.int64) // 3
    positions = np.zeros((n, 2))
    full = (n // 3) * 3
    r0, r1, r2 = radii[0:full:3], radii[1:full:3], radii[2:full:3]
    side01, side02, side12 = r0 + r1, r0 + r2, r1 + r2
    positions[1:full:3, 0] = side01
    along = (side01 ** 2 + side02 ** 2 - side12 ** 2) / (2.0 * side01)
    positions[2:full:3, 0] = along
    positions[2:full:3, 1] = np.sqrt(np.maximum(side02 ** 2 - along ** 2, 0.0))
    for j in range(full + 1, n):
        positions[j, 0] = positions[j - 1, 0] + radii[j - 1] + radii[j]
    batch, _ = powder_module.body_batch(positions, radii, body,
                                        powder_module.random_rotations(int(body[-1]) + 1, dim,
                                                                       rng))
    return batch


def run_paper2d(n, width, block, initial, seed, cycles, rotate=True):
    """One 2D powder of the paper's shape; its table of <h> and fractions."""
    from btr.applications import powder as powder_module

    plain = powder_module.chains
    if initial == "triangles":
        powder_module.chains = triangles
    try:
        k = 3 if initial == "triangles" else int(initial)
        powder = Powder(n, width, block=block, initial_cluster=k, rotate=rotate, seed=seed)
        start = time.process_time()
        powder.run(cycles)
    finally:
        powder_module.chains = plain
    table = powder.table
    return {"n": n, "width": width, "block": block, "initial": str(initial), "seed": seed,
            "rotate": rotate, "cycles": cycles, "cpu_seconds": time.process_time() - start,
            "heights": [row["mean_height"] for row in table],
            "fractions": [row["packing_fraction"] for row in table]}


def summarise_paper2d(runs):
    """Per (block, initial, rotate): the mean curve's fit scaled to the
    paper's N / L, phi(1) and the fraction of the last 5 cycles; printed
    as a table beside the paper's row. Returns the rows."""
    groups = {}
    for run in runs:
        groups.setdefault((run["block"], run["initial"], run["rotate"]), []).append(run)
    paper_a, paper_b, paper_tau = _PAPER_FIT
    print()
    print("| l (diam.) | initial | rotated | seeds | A | B | tau | phi(1) | phi, last 5 |")
    print("|---|---|---|---|---|---|---|---|---|")
    print(f"| 50 (the paper) | clusters of 3 | | | {paper_a:.0f} | {paper_b:.0f} | "
          f"{paper_tau:g} | {2364 / (paper_a - paper_b * math.exp(-1 / paper_tau)):.3f} | "
          f"{2364 / paper_a:.3f} (limit) |")
    rows = []
    for (block, initial, rotate), group in sorted(groups.items(), key=lambda kv: str(kv[0])):
        heights = np.mean([run["heights"] for run in group], axis=0)
        fractions = np.mean([run["fractions"] for run in group], axis=0)
        scale_paper = (_PAPER_N / _PAPER_WIDTH) / (group[0]["n"] / group[0]["width"])
        table = [{"cycle": c, "mean_height": float(h)} for c, h in enumerate(heights)]
        amplitude, tau, tau_error = _relaxation(table, quiet=True)
        decrement = float("nan")
        if math.isfinite(tau):  # the fit was accepted: its B
            decrement = float(Relaxation(first=1).compute(table).decrement)
        row = {"block": block, "initial": initial, "rotate": rotate, "seeds": len(group),
               "A": amplitude * scale_paper, "B": decrement * scale_paper,
               "tau": tau, "tau_error": tau_error, "phi_1": float(fractions[1]),
               "phi_last5": float(fractions[-5:].mean())}
        rows.append(row)
        print(f"| {block:g} | {initial} | {'yes' if rotate else 'no'} | {len(group)} | "
              f"{row['A']:.0f} | {row['B']:.0f} | {tau:.2f} ± {tau_error:.2f} | "
              f"{row['phi_1']:.3f} | {row['phi_last5']:.3f} |")
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    f3 = sub.add_parser("fractal3d", help="3D fractal dimension, two ways")
    f3.add_argument("-n", type=float, default=2e4, help="spheres (default 2e4)")
    f3.add_argument("--width", type=float, default=48.0, help="box side (default 48)")
    f3.add_argument("--block", type=float, nargs="+", default=[6.0],
                    help="block sides in mean diameters (default 6)")
    f3.add_argument("--cycles", type=int, default=6, help="cycles (default 6)")
    f3.add_argument("--measure-last", type=int, default=3,
                    help="measure D on the last K cycles (default 3)")
    f3.add_argument("--rmin", type=float, default=2.0,
                    help="fit from this distance in mean diameters (default 2); to l/2")
    f3.add_argument("--margin", type=float, default=5.0,
                    help="bulk margin, largest diameters (default 5)")
    f3.add_argument("--seed", type=int, default=1)
    f3.add_argument("--save", default=None,
                    help="save the measured packings as PREFIX_l<block>_c<cycle>.npz")
    f3.add_argument("--json", default=None, help="write the results to this file")
    r2 = sub.add_parser("relaxation2d", help="tau against l in 2D")
    r2.add_argument("--blocks", type=float, nargs="+", default=[6.0, 10.0, 14.0],
                    help="block sides in mean diameters (default 6 10 14)")
    r2.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    r2.add_argument("--box-blocks", type=float, default=8.0,
                    help="box width in blocks (default 8)")
    r2.add_argument("--height-blocks", type=float, default=8.0,
                    help="expected final height in blocks (default 8)")
    r2.add_argument("--cycles", type=int, default=None,
                    help="cycles (default max(12, 0.6 l))")
    r2.add_argument("--json", default=None, help="write the results to this file")
    pp = sub.add_parser("paper2d", help="the paper's 2D powder scaled down: A, B, tau, phi "
                                        "against the block side and the initial state")
    pp.add_argument("-n", type=float, default=_PAPER_N / 16, help="disks (default 3.75e5)")
    pp.add_argument("--width", type=float, default=None,
                    help="box width (default: the paper's N / L^2, 2000 for 3.75e5)")
    pp.add_argument("--blocks", type=float, nargs="+", default=[25.0, 50.0],
                    help="block sides in mean diameters (default 25 50)")
    pp.add_argument("--initial", nargs="+", default=["3", "1"],
                    choices=["1", "3", "triangles"],
                    help="initial bodies: 1, 3 (chains) or triangles (default 3 1)")
    pp.add_argument("--seeds", type=int, nargs="+", default=[1])
    pp.add_argument("--cycles", type=int, default=24, help="cycles (default 24)")
    pp.add_argument("--no-rotate", action="store_true", help="keep the fragments' orientation")
    pp.add_argument("--json", default=None, help="write the runs to this file (JSON lines)")
    an = sub.add_parser("analyse", help="D of saved 3D packings (fractal3d --save) over "
                                        "fit ranges and margins, and of the fragments")
    an.add_argument("files", nargs="+")
    an.add_argument("--block", type=float, required=True, help="their block side (diameters)")
    an.add_argument("--ranges", nargs="+", default=["1:h", "2:h", "3:h", "2:5", "1:3"],
                    help="fit ranges rmin:rmax in diameters, h = l/2 (default 1:h 2:h 3:h "
                         "2:5 1:3)")
    an.add_argument("--margins", type=float, nargs="+", default=[5.0, 10.0],
                    help="bulk margins, largest diameters (default 5 10)")
    an.add_argument("--json", default=None)
    rp = sub.add_parser("report", help="print the tables of saved results")
    rp.add_argument("--fractal", nargs="*", default=[])
    rp.add_argument("--tau", nargs="*", default=[])
    pl = sub.add_parser("plot", help="log-log C(r) and box counts (3D), tau against l (2D)")
    pl.add_argument("--fractal", nargs="*", default=[])
    pl.add_argument("--tau", nargs="*", default=[])
    pl.add_argument("--analysis", nargs="*", default=[],
                    help="analyse --json files: the fragments' own local slopes")
    pl.add_argument("--output", default="powder_science.png")
    args = parser.parse_args(argv)

    if args.command == "fractal3d":
        results = []
        for block in args.block:
            results.append(run_fractal3d(int(args.n), args.width, block, args.cycles, args.seed,
                                         args.measure_last, args.rmin, args.margin,
                                         args.save))
        _summary_fractal(results)
        if args.json:
            with open(args.json, "w") as handle:
                json.dump({"runs": results}, handle)
    elif args.command == "paper2d":
        n = int(args.n)
        width = args.width or _PAPER_WIDTH * math.sqrt(n / _PAPER_N)
        runs = []
        for block in args.blocks:
            for initial in args.initial:
                for seed in args.seeds:
                    run = run_paper2d(n, width, block, initial, seed, args.cycles,
                                      not args.no_rotate)
                    runs.append(run)
                    print(json.dumps(run), flush=True)
                    if args.json:
                        with open(args.json, "a") as handle:
                            handle.write(json.dumps(run) + "\n")
        summarise_paper2d(runs)
    elif args.command == "relaxation2d":
        runs = []
        for block in args.blocks:
            cycles = args.cycles or max(12, math.ceil(0.6 * block))
            for seed in args.seeds:
                runs.append(run_relaxation2d(block, seed, args.box_blocks, args.height_blocks,
                                             cycles))
        law = _print_relaxation(summarise_relaxation(runs))
        if args.json:
            with open(args.json, "w") as handle:
                json.dump({"runs": runs, "law": law}, handle)
    elif args.command == "analyse":
        ranges = []
        for text in args.ranges:
            lo, hi = text.split(":")
            ranges.append((float(lo), hi if hi == "h" else float(hi)))
        rows = analyse(args.files, args.block, ranges, args.margins)
        if args.json:
            with open(args.json, "w") as handle:
                json.dump({"rows": rows}, handle)
    elif args.command == "report":
        runs = [run for path in args.fractal for run in json.load(open(path))["runs"]]
        if runs:
            _summary_fractal(runs)
        tau_runs = [run for path in args.tau for run in json.load(open(path))["runs"]]
        if tau_runs:
            _print_relaxation(summarise_relaxation(tau_runs))
    else:
        plot(args.fractal, args.tau, args.output, args.analysis)
    return 0


if __name__ == "__main__":
    sys.exit(main())
