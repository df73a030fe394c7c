"""The table of the SALTED comparison: bulk packing fraction over a window
of heights (exact sphere-slab volumes) and the time per clump.

    python benchmarks/salted/compare.py SALTED_DIR BTR_DIR [z0 z1]

SALTED_DIR holds SALTED's outputs (src/positions/positions<shape>_s<seed>,
x y z R per line) and times.txt (written by run_salted.sh); BTR_DIR holds
<shape>_s<seed>.npz files of run_btr.py. Times are CPU seconds (user time
of SALTED, process time of btr; the median over repeated runs of SALTED). The window is in radii of 30
(default [10, 40]); the box is 3000 x 3000 in both codes.
"""
import glob
import math
import os
import sys

import numpy as np

WIDTH = 3000.0
RADIUS = 30.0


def slab_fraction(z, r, z0, z1, width=WIDTH):
    """Volume fraction of the spheres (centres' heights z, radii r) inside
    the slab [z0, z1] of a width x width box."""
    lo = np.clip(z0 - z, -r, r)
    hi = np.clip(z1 - z, -r, r)
    volume = math.pi * ((r * r * hi - hi ** 3 / 3.0) - (r * r * lo - lo ** 3 / 3.0))
    return volume.sum() / (width * width * (z1 - z0))


def main():
    salted_dir, btr_dir = sys.argv[1], sys.argv[2]
    z0, z1 = (float(v) * RADIUS for v in sys.argv[3:5]) if len(sys.argv) > 4 else (10 * RADIUS, 40 * RADIUS)
    times = {}
    path = os.path.join(salted_dir, "times.txt")
    if os.path.exists(path):
        with open(path) as lines:
            for line in lines:
                fields = line.split()
                # tag, wall-clock [, user CPU] seconds: CPU when recorded
                times.setdefault(fields[0], []).append(float(fields[-1]))
    print(f"window z in [{z0 / RADIUS:g}, {z1 / RADIUS:g}] radii; box {WIDTH:g} x {WIDTH:g}, periodic")
    print(f"{'shape':10s} {'seed':>4s} {'N':>6s} {'phi SALTED':>10s} {'phi btr':>8s} {'diff':>7s} "
          f"{'SALTED ms/clump':>15s} {'btr ms/clump':>12s} {'speed-up':>8s}")
    for npz in sorted(glob.glob(os.path.join(btr_dir, "*.npz"))):
        data = np.load(npz)
        tag = os.path.basename(npz)[:-4]
        name, seed = tag.rsplit("_s", 1)
        n = int(data["n"])
        positions = data["positions"]
        phi_btr = slab_fraction(positions[:, 2], data["radii"], z0, z1)
        salted = os.path.join(salted_dir, "src", "positions", "positions" + tag)
        phi_salted = float("nan")
        if os.path.exists(salted):
            table = np.loadtxt(salted)
            phi_salted = slab_fraction(table[:, 2], table[:, 3], z0, z1)
        ms_btr = 1e3 * float(data["cpu"] if "cpu" in data else data["seconds"]) / n
        ms_salted = 1e3 * float(np.median(times[tag])) / n if tag in times else float("nan")
        print(f"{name:10s} {seed:>4s} {n:6d} {phi_salted:10.4f} {phi_btr:8.4f} "
              f"{phi_btr - phi_salted:+7.4f} {ms_salted:15.3f} {ms_btr:12.3f} "
              f"{ms_salted / ms_btr:8.1f}")


if __name__ == "__main__":
    main()
