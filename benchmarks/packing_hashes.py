"""Hashes of the benchmark packings, to show that a change to the engine
leaves them bitwise identical.

    python benchmarks/packing_hashes.py [--quick] > hashes.txt

Run it on two trees (``PYTHONPATH=OTHER/src python ...``) and diff the
outputs. Each line: case, N, events, sha256 of positions and supports
(first 16 hex digits). The cases cover the containers (open floor, box
with walls, periodic box), 2D and 3D, equal radii (the degenerate crystal)
and eq. (1) radii, and a second deposit onto the first.
"""
import argparse
import hashlib
import time

import numpy as np

import btr


def _cases(quick):
    scale = 10 if quick else 1
    yield "2d heap eq1", 2, btr.OpenFloor(), [(30_000 // scale, btr.EqualMassPerRadius(0.5, 1.0), btr.PointSource(0.0))]
    yield "2d heap equal", 2, btr.OpenFloor(), [(20_000 // scale, btr.Monodisperse(0.5), btr.PointSource(0.0))]
    yield "2d box equal", 2, btr.Box(200.0), [(50_000 // scale, btr.Monodisperse(0.5), None)]
    yield "2d box eq1", 2, btr.Box(300.0), [(30_000 // scale, btr.EqualMassPerRadius(0.5, 1.0), None)]
    yield "2d box eq1 wide", 2, btr.Box(300.0), [(30_000 // scale, btr.EqualMassPerRadius(0.1, 1.0), None)]
    yield "2d periodic eq1+onto", 2, btr.PeriodicBox(100.0), [
        (10_000 // scale, btr.EqualMassPerRadius(0.5, 1.0), None),
        (5_000 // scale, btr.Monodisperse(0.5), btr.PointSource(30.0))]
    yield "3d heap eq1", 3, btr.OpenFloor(), [(30_000 // scale, btr.EqualMassPerRadius(0.5, 1.0), btr.PointSource(0.0))]
    yield "3d periodic equal", 3, btr.PeriodicBox(50.0), [(100_000 // scale, btr.Monodisperse(0.5), None)]
    yield "3d box equal", 3, btr.Box(20.0, 15.0), [(20_000 // scale, btr.Monodisperse(0.5), None)]
    yield "3d box eq1+onto", 3, btr.Box(20.0), [
        (10_000 // scale, btr.EqualMassPerRadius(0.5, 1.0), None),
        (3_000 // scale, btr.Monodisperse(0.5), btr.PointSource(3.0, 17.0))]


def _drum_cases(quick):
    """Drums: the fill and two steps of the default rule (starts in place)."""
    scale = 10 if quick else 1
    yield "2d drum eq1 wide", 2, 20_000 // scale, btr.EqualMassPerRadius(0.1, 1.0)
    yield "3d drum", 3, 10_000 // scale, btr.Uniform(0.5, 1.0)


def _digest(packing):
    return hashlib.sha256(np.ascontiguousarray(packing.positions).tobytes()
                          + np.ascontiguousarray(packing.supports).tobytes()).hexdigest()[:16]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a tenth of the sizes")
    parser.add_argument("--dim", type=int, choices=(2, 3), help="only the cases of this dimension")
    args = parser.parse_args()
    for name, dim, container, steps in _cases(args.quick):
        if args.dim not in (None, dim):
            continue
        sim = btr.Simulation(container, seed=7, dim=dim)
        start = time.perf_counter()
        for n, sizes, source in steps:
            sim.deposit(n, sizes, source)
        elapsed = time.perf_counter() - start
        packing = sim.packing
        events = sim.last_engine.events if sim.last_engine is not None else 0
        print(f"{name:24s} N={packing.n:7d} events={events:10d} {_digest(packing)}  "
              f"({elapsed:.2f} s)", flush=True)
    from btr.applications.drum import RotatingDrum

    for name, dim, n, sizes in _drum_cases(args.quick):
        if args.dim not in (None, dim):
            continue
        start = time.perf_counter()
        drum = RotatingDrum(n, sizes, dim=dim, seed=7)
        events = []
        drum.attach(lambda _drum, record: events.append(record["events"]))
        drum.run(2)
        elapsed = time.perf_counter() - start
        print(f"{name:24s} N={drum.packing.n:7d} events={sum(events):10d} "
              f"{_digest(drum.packing)}  ({elapsed:.2f} s)", flush=True)


if __name__ == "__main__":
    main()
