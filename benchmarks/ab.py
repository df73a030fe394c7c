"""A/B timing of the deposition kernels of two source trees, in alternating
subprocess runs (the machine's noise then hits both alike).

    python benchmarks/ab.py OLD_SRC NEW_SRC [--runs 5] [--case 3d-heap ...]

Each run is a fresh process with ``PYTHONPATH`` set to the tree's ``src``
folder; it times only the deposit (``btr.bench``'s own helpers), after a
warm-up deposit that loads the compiled kernels from Numba's cache. Prints
every time, the medians and the fastest runs, and the ratios new / old (on a
shared machine whose speed jumps between levels, the fastest runs are the
steadier measure). ``--clock cpu`` times
the process's CPU time instead of the wall clock.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

CASES = {
    "2d-heap": "_heap_deposit(100_000, 1, 2)",
    "2d-box": "_box_deposit(1_000_000, 10_000.0, 1, 2)",
    "3d-heap": "_heap_deposit(30_000, 1, 3)",
    "3d-heap-1e5": "_heap_deposit(100_000, 1, 3)",
    "3d-periodic": "_box_deposit(100_000, 25.0, 1, 3)",
}

_CODE = """
import json, time
import btr.bench as b
b.{warm}
cpu = time.process_time()
sim, seconds = b.{call}
cpu = time.process_time() - cpu
print(json.dumps({{"seconds": seconds, "cpu": cpu, "events": sim.last_engine.events}}))
"""


def _run(src, case):
    call = CASES[case]
    warm = call.split("(")[0] + "(200, 1, " + call.rsplit(",", 1)[1] if "heap" in case else \
        call.split("(")[0] + "(200, " + call.split(",", 2)[1] + ", 1, " + call.rsplit(",", 1)[1]
    env = dict(os.environ, PYTHONPATH=src)
    out = subprocess.run([sys.executable, "-c", _CODE.format(warm=warm, call=call)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--case", action="append", choices=sorted(CASES))
    parser.add_argument("--clock", choices=("seconds", "cpu"), default="seconds",
                        help="wall-clock seconds of the deposit, or its CPU time (steadier "
                             "on a loaded machine)")
    args = parser.parse_args()
    for case in args.case or ["3d-heap", "3d-periodic"]:
        times = {"old": [], "new": []}
        events = {}
        for _ in range(args.runs):
            for label, src in (("old", args.old), ("new", args.new)):
                result = _run(src, case)
                times[label].append(result[args.clock])
                events[label] = result["events"]
        old = statistics.median(times["old"])
        new = statistics.median(times["new"])
        fastest_old = min(times["old"])
        fastest_new = min(times["new"])
        print(f"{case}: medians old {old:.3f} s, new {new:.3f} s, new/old {new / old:.3f}; "
              f"fastest old {fastest_old:.3f} s, new {fastest_new:.3f} s, new/old "
              f"{fastest_new / fastest_old:.3f} (events {events['old']} / {events['new']})")
        print("   old: " + " ".join(f"{t:.3f}" for t in times["old"]))
        print("   new: " + " ".join(f"{t:.3f}" for t in times["new"]))


if __name__ == "__main__":
    main()
