"""Speed of the 3D rigid-cluster kernel (issue 13).

    PYTHONPATH=src python benchmarks/clusters3d_speed.py hexapods [N] [SEED]
    PYTHONPATH=src python benchmarks/clusters3d_speed.py powder [N] [BLOCK] [SEED]
    PYTHONPATH=src python benchmarks/clusters3d_speed.py fragments [N] [WIDTH] [BLOCK]

``hexapods``: N (default 10^5) hexapods (a sphere and six touching
neighbours along the axes, radius 30) rained into a periodic box 3000 x 3000
with uniformly random rotations, through btr.engine.clusters3d.run_clusters3d.

``powder``: one cycle of the 3D powder on N spheres (default 10^6, radii
uniform in (0.9, 1.1)): a bed rained into a walled box (the single-sphere 3D
engine) is cut into cubic blocks of side BLOCK (default 20), each block into
its connected fragments (btr.applications.powder.fragment_labels), and the
fragments, in random order with random rotations, are dropped again as rigid
bodies into the empty box. Times the drop (the cluster kernel) alone.

``fragments``: the first cycle of a 3D powder (N spheres, default 10^5, as
chains of 3 in a walled box WIDTH wide, default 185; blocks of BLOCK mean
diameters, default 40): the initial deposit, then the fragments dropped
one call at a time (the same packing as one call), each timed; the CPU
time, events and time per event by fragment size, and the fingerprint of
the packing (sha256 of positions and supports, to compare versions). A
call per fragment adds the set-up of the grid of the fixed spheres to
each (about 40 ms here for a single sphere), so the small ones look slow.

Prints wall-clock and CPU seconds (the machine may be shared).
"""
import sys
import time

import numpy as np

import btr
from btr.engine.clusters3d import run_clusters3d


def timed(function, *args):
    wall, cpu = time.perf_counter(), time.process_time()
    out = function(*args)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def hexapods(n, seed):
    sys.path.insert(0, __file__.rsplit("/", 1)[0] + "/salted")
    import run_btr

    run_btr.deposit("hexapod", 20, seed)  # load the compiled kernel
    _, _, wall, cpu = run_btr.deposit("hexapod", n, seed)
    print(f"{n} hexapods (7 spheres each), periodic 3000 x 3000: {wall:.2f} s wall, "
          f"{cpu:.2f} s CPU ({1e6 * cpu / n:.1f} us per clump)")


def cut_fragments(packing, box, block, rng):
    """The fragments of ``packing`` cut into cubic blocks of side ``block``
    (length units) at a random offset, in random order with random
    rotations, as the powder cycle makes them: ``(batch, insert, sizes,
    seconds of the cut)``."""
    from btr.applications.powder import (
        body_batch,
        fitted_positions,
        fragment_labels,
        random_rotations,
    )

    offset = rng.uniform(0.0, block, 3)
    (labels, _), wall, _ = timed(fragment_labels, packing.positions, packing.radii, box,
                                 block, offset)
    n_fragments = int(labels.max()) + 1
    order = rng.permutation(n_fragments)
    rank = np.empty(n_fragments, dtype=np.int64)
    rank[order] = np.arange(n_fragments)
    rows = np.lexsort((np.arange(labels.size), rank[labels]))
    body = rank[labels][rows]
    batch, _ = body_batch(packing.positions[rows], packing.radii[rows], body,
                          random_rotations(n_fragments, 3, rng))
    insert = fitted_positions(batch, box.lateral_extent(3), rng)
    return batch, insert, np.bincount(body), wall


def powder(n, block, seed):
    width = float(round((n / 25.0) ** 0.5))  # a bed about 30 radii high per 10^6
    box = btr.Box(width, width)
    sim = btr.Simulation(box, seed=seed, dim=3)
    _, wall, _ = timed(sim.deposit, n, btr.Uniform(0.9, 1.1))
    packing = sim.packing
    print(f"bed of {n} spheres in a box {width:g} x {width:g}: {wall:.1f} s")
    rng = np.random.default_rng(seed)
    batch, insert, sizes, wall = cut_fragments(packing, box, block, rng)
    n_fragments = sizes.size
    print(f"{n_fragments} fragments (blocks of side {block:g}; sizes: median "
          f"{int(np.median(sizes))}, largest {sizes.max()}), cut in {wall:.1f} s")
    body_start = np.r_[0, np.cumsum(sizes)].astype(np.int64)
    # warm-up on the first few fragments (load the compiled kernel)
    few = body_start[:4]
    run_clusters3d(box, batch.offsets[:few[-1]].copy(), batch.radii[:few[-1]], 0, few,
                   insert[:3], seed, 10 ** 6)
    positions = np.ascontiguousarray(batch.offsets.copy())
    (_, _, events), wall, cpu = timed(run_clusters3d, box, positions, batch.radii, 0,
                                      body_start, insert, seed, 10 ** 6)
    height = positions[:, 2].max()
    print(f"one cycle: {n_fragments} fragments, {n} spheres dropped in {wall:.1f} s wall, "
          f"{cpu:.1f} s CPU, {events} events; bed height {height:.1f}")
    return positions, batch.radii, body_start, box


def fragments(n, width, block_diameters):
    import hashlib

    from btr.applications.powder import Powder

    powder = Powder(n, width, dim=3, block=block_diameters, initial_cluster=3, seed=1)
    powder.run(0)
    packing = powder.simulation.packing
    box = packing.container
    batch, insert, sizes, _ = cut_fragments(packing, box, powder.block_length,
                                            np.random.default_rng(5))
    n_fragments = sizes.size
    starts = np.r_[0, np.cumsum(sizes)].astype(np.int64)
    print(f"{n_fragments} fragments (blocks of {block_diameters:g} diameters): median size "
          f"{int(np.median(sizes))}, largest {sizes.max()}")
    positions = np.ascontiguousarray(batch.offsets.copy())
    few = starts[:4]
    run_clusters3d(box, positions[:few[-1]].copy(), batch.radii[:few[-1]], 0, few, insert[:3],
                   1, 10 ** 6)  # load the compiled kernel
    costs = []
    supports = []
    for b in range(n_fragments):
        (_, support, events), _, cpu = timed(
            run_clusters3d, box, positions[:starts[b + 1]], batch.radii[:starts[b + 1]],
            int(starts[b]), starts[b:b + 2], insert[b:b + 1], 1, 10 ** 6)
        costs.append((sizes[b], cpu, events))
        supports.append(support)
    costs = np.array(costs, dtype=float)
    digest = hashlib.sha256(positions.tobytes() + np.concatenate(supports).tobytes())
    print(f"dropped in {costs[:, 1].sum():.1f} s CPU, {int(costs[:, 2].sum())} events; "
          f"fingerprint {digest.hexdigest()[:16]}")
    for low, high in ((1, 10), (10, 100), (100, 1000), (1000, 5000), (5000, 1 << 62)):
        chosen = (costs[:, 0] >= low) & (costs[:, 0] < high)
        if chosen.any():
            part = costs[chosen]
            print(f"  sizes {low}-{high if high < 1 << 62 else 'up'}: {int(chosen.sum())} "
                  f"fragments, {1e3 * part[:, 1].mean():.1f} ms and {part[:, 2].mean():.0f} "
                  f"events each, {1e3 * part[:, 1].sum() / max(part[:, 2].sum(), 1):.2f} ms "
                  f"per event, {part[:, 1].sum() / costs[:, 1].sum():.0%} of the time")


if __name__ == "__main__":
    mode = sys.argv[1]
    if mode == "hexapods":
        hexapods(int(sys.argv[2]) if len(sys.argv) > 2 else 100_000,
                 int(sys.argv[3]) if len(sys.argv) > 3 else 1)
    elif mode == "fragments":
        fragments(int(sys.argv[2]) if len(sys.argv) > 2 else 100_000,
                  float(sys.argv[3]) if len(sys.argv) > 3 else 185.0,
                  float(sys.argv[4]) if len(sys.argv) > 4 else 40.0)
    else:
        powder(int(sys.argv[2]) if len(sys.argv) > 2 else 1_000_000,
               float(sys.argv[3]) if len(sys.argv) > 3 else 20.0,
               int(sys.argv[4]) if len(sys.argv) > 4 else 1)
