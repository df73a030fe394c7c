"""Deposit N clumps of a SALTED shape with btr into the same periodic box
(3000 x 3000, spheres of radius 30) and save the centres.

    PYTHONPATH=src python benchmarks/salted/run_btr.py hexapod 10000 1 OUT.npz

Uses the 3D cluster driver directly (btr.engine.clusters3d.run_clusters3d):
uniformly random rotations (scipy), insertion points uniform in the box.
Prints the wall-clock and CPU time of the deposit (the driver call, after a
warm-up of the compiled kernel on a small run).
"""
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation
from shapes import shape

import btr
from btr.engine.clusters3d import run_clusters3d

WIDTH = 3000.0


def bodies(name, n, seed):
    """Offsets (n M, 3), radii, body_start, insertion points of n rotated clumps."""
    centres, radii = shape(name)
    rotations = Rotation.random(n, random_state=seed).as_matrix()
    offsets = np.einsum("bij,kj->bki", rotations, centres).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    insert = rng.uniform(0.0, WIDTH, size=(n, 2))
    return (np.ascontiguousarray(offsets), np.tile(radii, n),
            np.arange(n + 1, dtype=np.int64) * len(radii), insert)


def deposit(name, n, seed):
    offsets, radii, body_start, insert = bodies(name, n, seed)
    positions = offsets.copy()
    start = time.perf_counter()
    cpu = time.process_time()
    run_clusters3d(btr.PeriodicBox(WIDTH), positions, radii, 0, body_start, insert, seed,
                   10 ** 6)
    return positions, radii, time.perf_counter() - start, time.process_time() - cpu


if __name__ == "__main__":
    name, n, seed, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    deposit(name, 20, seed)  # warm-up: load the compiled kernel
    positions, radii, seconds, cpu = deposit(name, n, seed)
    np.savez(out, positions=positions, radii=radii, seconds=seconds, cpu=cpu, shape=name, n=n)
    print(f"{name} n={n} seed={seed}: {seconds:.3f} s wall, {cpu:.3f} s CPU")
