"""Time the rotating drum: the fill and the steps, against N, and the whole
``btr drum`` command.

    python benchmarks/drum_steps.py --dim 2 --n 10000 100000 1000000 --steps 5
    python benchmarks/drum_steps.py --dim 3 --n 10000 100000 --steps 3 --command

Prints one line per N: the fill's deposit time, the median time of a step
(turn, order, redeposit, lift check) and its spread, the steps per second,
and the extrapolated time of a revolution of 100 steps. Warm the Numba cache
first (the first call of each kernel compiles it; the script runs a small
drum before timing).
"""
import argparse
import statistics
import subprocess
import sys
import time

import btr
from btr.applications.drum import RotatingDrum


def sizes_for(dim):
    return btr.EqualMassPerRadius(0.1, 1.0) if dim == 2 else btr.EqualMassPerRadius(0.5, 1.0)


def time_drum(n, dim, steps, order, seed=1):
    start = time.perf_counter()
    drum = RotatingDrum(n, sizes_for(dim), fill=0.5, dim=dim, order=order, seed=seed)
    fill = time.perf_counter() - start
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        drum.run(1)
        times.append(time.perf_counter() - start)
    return fill, times, drum


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2)
    parser.add_argument("--n", type=int, nargs="+", default=[10_000, 100_000])
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--order", choices=("supports", "height"), default="supports")
    parser.add_argument("--command", action="store_true",
                        help="also time the whole `btr drum` command (one revolution)")
    args = parser.parse_args(argv)
    time_drum(500, args.dim, 2, args.order)  # compile
    print(f"{args.dim}D drum, half full, order {args.order}, radii {sizes_for(args.dim)!r}")
    print(f"{'N':>9} {'radius':>8} {'fill s':>8} {'step s (median)':>16} {'min-max':>15} "
          f"{'events/particle':>15} {'rev. (100 steps) s':>19}")
    for n in args.n:
        fill, times, drum = time_drum(n, args.dim, args.steps, args.order)
        median = statistics.median(times)
        events = statistics.median(record["events"] for record in drum.records) / n
        print(f"{n:>9} {drum.drum.radius:>8.1f} {fill:>8.2f} {median:>16.3f} "
              f"{min(times):>7.3f}-{max(times):<7.3f} {events:>15.1f} {100 * median:>19.0f}",
              flush=True)
        if args.command:
            command = [sys.executable, "-m", "btr.cli", "drum", "-n", str(n), "--dim",
                       str(args.dim), "--order", args.order, "-o", "/tmp/btr_drum_bench.npz",
                       "-q"]
            start = time.perf_counter()
            subprocess.run(command, check=True)
            print(f"{'':>9} whole command `btr drum -n {n} --dim {args.dim}` (fill, 100 "
                  f"steps, save, picture): {time.perf_counter() - start:.1f} s", flush=True)


if __name__ == "__main__":
    main()
