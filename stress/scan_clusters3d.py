"""Random stress scan of the 3D rigid-cluster kernel.

    PYTHONPATH=src python stress/scan_clusters3d.py --seconds S --seed K

Each run draws a random connected body of 1-8 spheres (equal radii 0.5 or
radii in (0.5, 1)), a periodic or walled box a little wider than the
driver's minimum, 20-120 uniformly rotated copies, and insertion points
uniform in the box (30 % of runs: rounded to a lattice one smallest diameter
apart, for exact ties); it deposits them with
btr.engine.clusters3d.run_clusters3d and checks the bed (no overlap between
bodies, nothing through the floor or the walls, every body held by
cluster_is_stable3d). Prints each failure with the seed that rebuilds it
(the run's stream depends on the seed and the run number alone); exits 1 on
any failure.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

import btr
from btr.engine.clusters3d import run_clusters3d

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_engine_clusters3d import check_bed, rotations


def random_shape(rng):
    """Centres (M, 3) about the centre of mass and radii of a random
    connected body (each sphere touches an earlier one, none overlap)."""
    while True:
        m = int(rng.integers(1, 9))
        radii = rng.uniform(0.5, 1.0, m) if rng.random() < 0.5 else np.full(m, 0.5)
        centres = np.zeros((m, 3))
        placed = 1
        for i in range(1, m):
            for _ in range(100):
                j = int(rng.integers(0, i))
                u = rng.normal(size=3)
                u /= np.linalg.norm(u)
                p = centres[j] + u * (radii[i] + radii[j])
                gaps = np.linalg.norm(centres[:i] - p, axis=1) - (radii[:i] + radii[i])
                if np.all(gaps >= -1e-12 * radii[i]):
                    centres[i] = p
                    placed += 1
                    break
        if placed == m:
            w = radii ** 3
            return centres - (w[:, None] * centres).sum(axis=0) / w.sum(), radii


def one_run(seed):
    rng = np.random.default_rng(seed)
    centres, radii = random_shape(rng)
    n = int(rng.integers(20, 120))
    reach = np.linalg.norm(centres, axis=1).max() + radii.max() + 1e-9
    low = 4.0 * reach + 8.0 * radii.max() + 1e-6
    width = float(rng.uniform(low, low + 15.0))
    container = btr.PeriodicBox(width) if rng.random() < 0.5 else btr.Box(width, width)
    offsets = np.einsum("bij,kj->bki", rotations(n, seed), centres).reshape(-1, 3)
    all_radii = np.tile(radii, n)
    body_start = np.arange(n + 1) * len(radii)
    if container.periodic:
        insert = rng.uniform(0.0, width, (n, 2))
    else:
        insert = rng.uniform(reach, width - reach, (n, 2))
    if rng.random() < 0.3:  # a lattice: exact ties
        step = 2.0 * radii.min()
        insert = np.round(insert / step) * step
        if not container.periodic:
            insert = np.clip(insert, reach, width - reach)
        else:
            insert = np.mod(insert, width)
    positions = np.ascontiguousarray(offsets.copy())
    run_clusters3d(container, positions, all_radii, 0, body_start, insert, seed, 10 ** 5)
    check_bed(container, positions, all_radii, body_start, width)
    return container, width, len(radii), n


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    start = time.time()
    runs = failures = 0
    while time.time() - start < args.seconds:
        seed = args.seed * 1_000_000 + runs
        try:
            one_run(seed)
        except Exception as error:  # noqa: BLE001 - every failure is reported
            failures += 1
            print(f"run seed {seed}: {type(error).__name__}: {str(error)[:200]}", flush=True)
        runs += 1
    print(f"{runs} runs, {failures} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
