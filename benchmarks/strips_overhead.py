"""The cost of the deposit by strips on one strip: the sequential kernel
(``Engine2D.run``) against ``Engine2D.run_strips(..., threads=1)``, which
does the same work through the strips' protocol, in CPU seconds
(``time.process_time``), rounds alternating in one process; every packing
is checked against the first, bit for bit (README, "Parallel deposition
(2D)").

    python benchmarks/strips_overhead.py [N] [ROUNDS] [MODES]

N disks of radius 1 rained into a box 10^4 wide (default 200000), ROUNDS
rounds (default 5), MODES among seq, one, two (default "seq,one"; two:
two strips, whose CPU time counts both threads). On a shared machine the
single runs vary: the median of the per-round ratios is the number to
compare.
"""
import gc
import sys
import time

import numpy as np

from btr import bench
from btr.engine.engine2d import Engine2D


def main():
    n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 200_000
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    modes = sys.argv[3].split(",") if len(sys.argv) > 3 else ["seq", "one"]
    container, radii, insert_x = bench._engine_inputs("box", n, 1, 1e4)

    def run(mode):
        engine = Engine2D(container, np.zeros((n, 2)), radii,
                          np.full((n, 2), -1, dtype=np.int64), 0, float(radii.min()),
                          float(radii.max()), 1)
        x = insert_x.copy()
        gc.collect()
        cpu = time.process_time()
        wall = time.perf_counter()
        if mode == "seq":
            engine.run(x, 0, n, 10 ** 6)
        else:
            engine.run_strips(x, 0, n, 10 ** 6, 1 if mode == "one" else 2)
        return time.process_time() - cpu, time.perf_counter() - wall, engine

    for mode in modes:  # compiled and warm
        run(mode)
    cpu = {mode: [] for mode in modes}
    wall = {mode: [] for mode in modes}
    reference = None
    for _ in range(rounds):
        for mode in modes:
            seconds, wall_seconds, engine = run(mode)
            cpu[mode].append(seconds)
            wall[mode].append(wall_seconds)
            packing = engine.positions.tobytes() + engine.supports.tobytes()
            reference = packing if reference is None else reference
            assert packing == reference, f"{mode}: not the sequential packing"
    for mode in modes:
        print(f"{mode}: CPU s {' '.join(f'{t:.3f}' for t in cpu[mode])}, median "
              f"{np.median(cpu[mode]):.3f}; wall median {np.median(wall[mode]):.3f}")
    if "seq" in modes and "one" in modes:
        ratios = [a / b for a, b in zip(cpu["one"], cpu["seq"])]
        print(f"one strip / sequential, per round: {' '.join(f'{r:.2f}' for r in ratios)}, "
              f"median {np.median(ratios):.3f}")


if __name__ == "__main__":
    main()
