"""Random scan of deposits of equal spheres (or disks) on jittered insertion grids.

Spheres of radius 0.5 enter on a square grid of spacing 1 (one diameter; in
2D, disks on a row of points), the grid repeated layer after layer and
moved by a uniform jitter of 5e-11, 1e-9 or 0: nearly every event is then
a tie (tops, crests, four or more contacts at once, spheres touching walls
within the contact tolerance), which is where a deposition engine breaks.
Every packing is checked with :func:`btr.validate`; engine errors on this
valid input count as failures.

Usage::

    python stress/scan_insertion_grids.py --container box --seconds 120 --seed 13
    python stress/scan_insertion_grids.py --dim 2 --container periodic --seconds 60

The random stream depends only on ``--seed`` (not on the results), so a scan
repeated on another version of the code runs the same configurations. Each
kind of failure is printed once with everything needed to rerun it
(:func:`configuration` rebuilds it from the numbers printed).
"""
import argparse
import re
import sys
import time
import warnings
from collections import Counter

import numpy as np

import btr

JITTERS = (5e-11, 1e-9, 0.0)  # this order: the scans quoted in the README
RADIUS = 0.5


def draw(rng, container):
    """The numbers of one run: ``(container kind, width, depth, count,
    jitter, jitter seed, engine seed)``."""
    jitter = float(rng.choice(JITTERS))
    if container == "box":
        width = float(rng.choice([4.0, 5.0, 6.0, rng.uniform(3, 12)]))
        depth = float(rng.choice([3.0, rng.uniform(2, 12)]))
    elif container == "periodic":
        width = float(rng.choice([8.0, 9.0, 10.0, rng.uniform(8, 12)]))
        depth = float(rng.choice([8.0, rng.uniform(8, 12)]))
    else:
        width = depth = float(rng.integers(2, 8))
    count = int(rng.integers(20, 600))
    jitter_seed = int(rng.integers(1 << 30))
    engine_seed = int(rng.integers(1 << 30))
    return container, width, depth, count, jitter, jitter_seed, engine_seed


def configuration(container, width, depth, count, jitter, jitter_seed, engine_seed, dim=3):
    """``(simulation, insertion points)`` of one run (see :func:`draw`).

    On an open floor the grid has ``width`` x ``depth`` points from (0.5, 0.5);
    in a box or a periodic box one point per unit of its sides. In 2D the
    depth is not used: one row of points."""
    if container == "box":
        box = btr.Box(width, depth) if dim == 3 else btr.Box(width)
    elif container == "periodic":
        box = btr.PeriodicBox(width, depth) if dim == 3 else btr.PeriodicBox(width)
    else:
        box = btr.OpenFloor()
    if dim == 2:
        row = 0.5 + np.arange(max(1, int(width)), dtype=float)
        points = np.tile(row, count // len(row) + 1)[:count]
        points = points + np.random.default_rng(jitter_seed).uniform(-jitter, jitter, count)
        if container == "box":
            points = np.clip(points, RADIUS, width - RADIUS)
        return btr.Simulation(box, seed=engine_seed, dim=2), points
    columns, rows = max(1, int(width)), max(1, int(depth))
    grid = np.stack(np.meshgrid(0.5 + np.arange(columns), 0.5 + np.arange(rows),
                                indexing="ij"), -1).reshape(-1, 2)
    points = np.tile(grid, (count // len(grid) + 1, 1))[:count]
    points = points + np.random.default_rng(jitter_seed).uniform(-jitter, jitter, (count, 2))
    if container == "box":
        points = np.clip(points, RADIUS, [width - RADIUS, depth - RADIUS])
    return btr.Simulation(box, seed=engine_seed, dim=3), points


def run(numbers, dim=3):
    """Outcome of one run: ``"ok"``, ``"invalid ..."`` or the engine error."""
    sim, points = configuration(*numbers, dim=dim)
    try:
        sim.deposit(len(points), btr.Monodisperse(RADIUS), btr.InsertionPoints(points))
    except btr.BTRError as error:
        return f"{type(error).__name__}: " + re.sub(r"\d+", "#", str(error))
    report = btr.validate(sim.packing)
    if report.ok:
        return "ok"
    return "invalid: " + ", ".join(kind for kind, number in report.counts.items() if number)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--container", choices=("box", "periodic", "open"), default="box")
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dim", type=int, choices=(2, 3), default=3)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")  # the expected warnings of narrow boxes
    rng = np.random.default_rng(args.seed)
    outcomes = Counter()
    first = {}
    deadline = time.monotonic() + args.seconds
    while outcomes.total() == 0 or time.monotonic() < deadline:  # one run at least
        numbers = draw(rng, args.container)
        outcome = run(numbers, args.dim)
        outcomes[outcome] += 1
        first.setdefault(outcome, (outcomes.total(), numbers))
    print(f"{args.container} ({args.dim}D): {outcomes.total()} runs, seed {args.seed}")
    for outcome, number in outcomes.most_common():
        print(f"  {number:7d}  {outcome}")
    failures = [outcome for outcome in outcomes if outcome != "ok"]
    for outcome in failures:
        index, numbers = first[outcome]
        print(f"first '{outcome}': run {index}, configuration{numbers}, dim={args.dim}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
