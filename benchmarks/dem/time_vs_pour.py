"""BTR against DEM: the time to build a bed of equal spheres in a walled box.

btr: the whole command (wall clock and CPU time) ``btr box --dim 3 -n N --width W --radius 0.5
--no-png`` (warm Numba cache; median of ``--repeats`` runs). LAMMPS: ``fix
pour`` of the same number of spheres of diameter 1 into the same box, with
the contact model of ``btr.io.lammps`` (Hertz-Mindlin, friction 0.5,
E = 1e6, restitution 0.5, timestep 5e-4), run until the kinetic energy
per particle (translational plus rotational) is below ``--threshold``
(:func:`btr.io.lammps.pour`; wall clock and CPU time of the process).
One LAMMPS run per N (minutes each).

    nice -n 19 python benchmarks/dem/time_vs_pour.py 5000 --json out.json

Prints one JSON record per N: btr seconds (runs), LAMMPS steps, seconds,
final kinetic energy, and the ratio.
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def time_btr(n, width, repeats):
    """Wall-clock and CPU seconds (user + system of the child) of the whole
    ``btr box`` command, ``repeats`` runs each."""
    runs, cpu_runs = [], []
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "box.npz")
        command = [sys.executable, "-m", "btr.cli", "box", "--dim", "3", "-n", str(n),
                   "--width", str(width), "--radius", "0.5", "--no-png", "-o", out, "--seed", "1"]
        subprocess.run(command, check=True, capture_output=True)  # warm the cache
        for _ in range(repeats):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            runs.append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu_runs.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return runs, cpu_runs


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("n", type=int, nargs="+")
    parser.add_argument("--width", type=float, default=20.0)
    parser.add_argument("--threshold", type=float, default=1e-5)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-lammps", action="store_true")
    parser.add_argument("--json", help="append the records to this file")
    args = parser.parse_args(argv)
    from btr.io.lammps import pour

    for n in args.n:
        btr_runs, btr_cpu = time_btr(n, args.width, args.repeats)
        record = {"n": n, "width": args.width, "btr_seconds": statistics.median(btr_runs),
                  "btr_cpu_seconds": statistics.median(btr_cpu), "btr_runs": btr_runs,
                  "btr_cpu_runs": btr_cpu}
        if not args.no_lammps:
            result = pour(n, args.width, threshold=args.threshold)
            record.update(lammps_steps=result.steps, lammps_seconds=result.seconds,
                          lammps_cpu_seconds=result.cpu_seconds,
                          lammps_kinetic=result.kinetic, lammps_settled=result.settled,
                          lammps_atoms=result.atoms, threshold=args.threshold,
                          bed_top=float((result.positions[:, 2] + result.radii).max()),
                          ratio=result.seconds / record["btr_seconds"],
                          cpu_ratio=result.cpu_seconds / record["btr_cpu_seconds"])
        print(json.dumps(record), flush=True)
        if args.json:
            with open(args.json, "a") as stream:
                stream.write(json.dumps(record) + "\n")


if __name__ == "__main__":
    main()
