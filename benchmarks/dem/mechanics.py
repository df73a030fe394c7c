"""How far BTR is from mechanics: btr packings handed to LAMMPS
(Hertz-Mindlin, friction 0.5 and 0.1, gravity; :func:`btr.io.lammps.compare`).

Cases (3D): a walled box 20 x 20 of 5000 equal spheres of diameter 1; the
same box with 2000 spheres of eq. (1) radii in (0.5, 1); a heap of 3000
equal spheres from a point source on an open floor. Each runs ``--steps``
timesteps of 5e-4 (default 20 000: time 10) per friction; ``--rolling MU``
adds rolling resistance (LAMMPS ``rolling sds``, see ``contact_model``).

    nice -n 19 python benchmarks/dem/mechanics.py --json results/mechanics.jsonl

Prints one JSON record per case and friction (see ``compare``).
"""
import argparse
import json

import btr
from btr.io.lammps import compare

CASES = {
    "box-equal": lambda: btr.Simulation(btr.Box(20.0), seed=1, dim=3).deposit(
        5000, btr.Monodisperse(0.5)),
    "box-eq1": lambda: btr.Simulation(btr.Box(20.0), seed=1, dim=3).deposit(
        2000, btr.EqualMassPerRadius(0.5, 1.0)),
    "heap-equal": lambda: btr.Simulation(btr.OpenFloor(), seed=1, dim=3).deposit(
        3000, btr.Monodisperse(0.5), btr.PointSource(0.0, 0.0)),
}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--friction", nargs="+", type=float, default=[0.5, 0.1])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--rolling", type=float, default=None,
                        help="rolling resistance coefficient (default: free rolling)")
    parser.add_argument("--json", help="append the records to this file")
    args = parser.parse_args(argv)
    for name in args.cases:
        packing = CASES[name]().packing
        for friction in args.friction:
            record = {"case": name, **compare(packing, steps=args.steps, friction=friction,
                                              rolling=args.rolling)}
            print(json.dumps(record), flush=True)
            if args.json:
                with open(args.json, "a") as stream:
                    stream.write(json.dumps(record) + "\n")


if __name__ == "__main__":
    main()
