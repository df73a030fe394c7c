"""Peak resident memory and CPU seconds, stage by stage, of a powder run:
the initial deposit of chains of 3, then cycles (README, "Memory" of the
powder):

    /usr/bin/time -f "%e s %M KB" python benchmarks/powder_memory.py N WIDTH CYCLES [BLOCK [DIM [norestore]]]

e.g. ``1e6 3266 1 50`` and the paper's ``6e6 8000 1 50`` (2D), ``4e6 800 1 50 3
norestore`` (3D, as ``btr powder`` runs it: no old state kept to restore a
failed cycle); the packing is then saved (stage "save"). A sampling thread
reads /proc/self/statm; each stage logs its peak (the sampler's, or the
process's ``ru_maxrss`` where that rose during the stage) and its CPU seconds
(``time.process_time``; a stage "after f" runs from the return of f to the
next stage). The hash is of the final packing's arrays: the same for the same
arguments before and after a change that must not change the packings.
"""
import sys, threading, time, os, hashlib, resource, tempfile
import numpy as np
import btr
from btr.applications import powder as P
from btr.engine import clusters as C
from btr.backend import cluster2d, cluster3d
from btr.engine import clusters3d as C3

n = int(float(sys.argv[1])); width = float(sys.argv[2]); cycles = int(sys.argv[3])
block = float(sys.argv[4]) if len(sys.argv) > 4 else 50.0
dim = int(sys.argv[5]) if len(sys.argv) > 5 else 2
restore = not (len(sys.argv) > 6 and sys.argv[6] == "norestore")
page = os.sysconf("SC_PAGE_SIZE")
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * page
log = []  # [label, peak, CPU seconds]
cur = ["start", 0, time.process_time(), 0]  # label, peak, CPU at start, ru_maxrss at start
lock = threading.Lock()
stop = False
def sampler():
    while not stop:
        r = rss()
        with lock:
            if r > cur[1]: cur[1] = r
        time.sleep(0.002)
def enter(label):
    with lock:
        r = rss()
        if r > cur[1]: cur[1] = r
        now = time.process_time()
        # the kernel calls and most NumPy calls hold the GIL, so the sampler
        # can miss a peak inside a stage: ru_maxrss at its end does not
        high = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        log.append((cur[0], max(cur[1], high if high > cur[3] else 0), now - cur[2]))
        cur[0] = label; cur[1] = r; cur[2] = now; cur[3] = high
t = threading.Thread(target=sampler, daemon=True); t.start()
def wrap(mod, name):
    f = getattr(mod, name)
    def g(*a, **k):
        enter(name)
        try: return f(*a, **k)
        finally: enter("after " + name)
    setattr(mod, name, g)
for name in ("fragment_labels", "_lean_labels", "body_batch", "fitted_positions", "random_rotations",
             "cycle_record", "chains", "_drop", "surface_flags_2d"):
    wrap(P, name)
for name in ("run_clusters2d", "insertion_points", "deposit_bodies"):
    wrap(C, name)
wrap(cluster2d, "surface_flags")
# 3D: the cluster driver's set-up and its compiled loop (called from Python only)
for name in ("run_clusters3d", "accessible_rows", "_grid", "SingleEngine"):
    wrap(C3, name)
wrap(cluster3d, "run_mixed")
wrap(P, "_SavedState")
import btr.engine.operations as O
import btr.neighbors as NB
wrap(NB, "contact_pairs"); P.contact_pairs = NB.contact_pairs
P.Powder(3000, 120 if dim == 2 else 20, dim=dim, block=10 if dim == 2 else 5, initial_cluster=3,
         seed=5).run(1)
import gc; gc.collect()
log.clear(); cur[0] = 'warm'; cur[1] = 0; cur[2] = time.process_time()
cur[3] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
base = rss()
t0 = time.time()
pw = P.Powder(n, width, dim=dim, block=block, initial_cluster=3, seed=1)
pw.run(cycles, restore=restore)
enter("save")
with tempfile.TemporaryDirectory() as folder:
    pw.packing.save(os.path.join(folder, "powder.npz"))
enter("end")
stop = True; time.sleep(0.01)
pk = pw.simulation.packing
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # of the run, not the hash
# the hash of the arrays one after the other (the same digest as of their
# concatenated bytes, without copies: those were once the whole run's peak)
h = hashlib.sha256()
for array in (pk.positions, pk.supports, pk.bodies, pk.body_supports) + \
        ((pk.surface,) if dim == 2 else ()):
    h.update(np.ascontiguousarray(array))
h = h.hexdigest()[:16]
print(f"N={n} hash={h} time={time.time()-t0:.1f}s base={base/1e6:.0f}MB peak={peak/1e6:.0f}MB "
      f"B/particle={peak/n:.0f} (above base {(peak-base)/n:.0f})")
cpu = {}
for s, v, c in log:
    print(f"  {s:28s} {v/1e6:8.0f} MB  {(v-base)/n:6.0f} B/p above base  {c:8.2f} s CPU")
    cpu[s] = cpu.get(s, 0.0) + c
print("CPU seconds by stage (summed):")
for s, c in sorted(cpu.items(), key=lambda item: -item[1]):
    print(f"  {s:28s} {c:8.2f}")
print("cycle seconds", [round(r["seconds"], 1) for r in pw.table])
