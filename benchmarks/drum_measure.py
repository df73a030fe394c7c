"""The drum measurements of the README (2D, 20 000 disks unless said, half
full, seed 1), one JSON line per result:

    python benchmarks/drum_measure.py creep    # one step at zero rotation: what moves
    python benchmarks/drum_measure.py revs     # angle, segregation, wall layer per revolution
    python benchmarks/drum_measure.py angles   # the free surface and the flowing layer
                                               # against the step angle
    python benchmarks/drum_measure.py creep3d  # 3D (spheres): one step at zero rotation
    python benchmarks/drum_measure.py step3d   # 3D: seconds per step of 10^5 spheres
    python benchmarks/drum_measure.py avalanche [N] [STEPS]
                                               # the events of each disk in step STEPS + 1
                                               # (default 10^5 disks, after 30 steps)

"default" is btr's rule (support order, starts in place), "paper" the
paper's (height order, lift by a tenth of the drum radius).
"""
import json, math, sys, time
import numpy as np, btr
from btr.applications.drum import RotatingDrum, drum_for_fill
from btr.analysis.drum import DrumSurface, RadialSegregation, WallLayer, FlowingLayer
EQ1 = btr.EqualMassPerRadius(0.1, 1.0)
def say(**kw):
    print(json.dumps(kw), flush=True)
def creep(n, sizes, order, lift, dim=2):
    """One step at zero rotation: the spheres or disks that move."""
    d = RotatingDrum(n, sizes, fill=0.5, step_angle=0.0, order=order, seed=1, dim=dim)
    if lift != "0":
        d = RotatingDrum(n, sizes, fill=0.5, step_angle=0.0, order=order, seed=1, dim=dim,
                         lift=0.1 * d.drum.radius)
    before = d.packing
    t = time.perf_counter()
    d.run(1)
    step_s = time.perf_counter() - t
    after = d.packing
    where = np.empty(n, int); where[before.ids] = np.arange(n)
    shift = np.linalg.norm(after.positions - before.positions[where[after.ids]], axis=1) / after.radii
    return dict(n=n, order=order, lift=lift, moved=int((shift > 1e-9).sum()),
                moved_01=int((shift > 0.1).sum()), max_shift=float(shift.max()),
                lift_short=d.records[0]["lift_short"], step_s=step_s)
def variant(name, n, sizes, **kw):
    if name == "paper":   # height order, lift R/10
        radius = drum_for_fill(sizes.sample(n, np.random.default_rng(np.random.SeedSequence([1, 0, 0]))), 0.5).radius
        return RotatingDrum(n, sizes, fill=0.5, order="height", lift=0.1 * radius, seed=1, **kw)
    return RotatingDrum(n, sizes, fill=0.5, order="supports", seed=1, **kw)
part = sys.argv[1]
if part == "creep":
    for n in (3000, 20000):
        for sname, sizes in (("equal", btr.Monodisperse(0.5)), ("eq1", EQ1)):
            for order in ("supports", "height"):
                for lift in ("0", "R/10"):
                    d = RotatingDrum(n, sizes, fill=0.5, step_angle=0.0, order=order, seed=1)
                    if lift != "0":
                        d = RotatingDrum(n, sizes, fill=0.5, step_angle=0.0, order=order, seed=1, lift=0.1 * d.drum.radius)
                    before = d.packing
                    d.run(1)
                    after = d.packing
                    where = np.empty(n, int); where[before.ids] = np.arange(n)
                    shift = np.linalg.norm(after.positions - before.positions[where[after.ids]], axis=1) / after.radii
                    say(part="creep", n=n, sizes=sname, order=order, lift=lift, moved=int((shift > 1e-9).sum()),
                        moved_01=int((shift > 0.1).sum()), max_shift=float(shift.max()))
elif part == "creep3d":
    for n in (3000, 20000):
        for sname, sizes in (("equal", btr.Monodisperse(0.5)), ("uniform", btr.Uniform(0.5, 1.0))):
            for order, lift in (("supports", "0"), ("height", "R/10"), ("supports", "R/10"), ("height", "0")):
                say(part="creep3d", sizes=sname, **creep(n, sizes, order, lift, dim=3))
elif part == "step3d":   # as btr bench --drum --dim 3: 10^5 spheres, uniform (0.5, 1), seed 0
    import statistics
    RotatingDrum(300, btr.Uniform(0.5, 1.0), dim=3, seed=0).run(1)   # compile
    t = time.perf_counter()
    d = RotatingDrum(100_000, btr.Uniform(0.5, 1.0), dim=3, seed=0)
    fill_s = time.perf_counter() - t
    times, cpu = [], []   # wall and process CPU seconds (the CPU time is less noisy on a loaded machine)
    for _ in range(int(sys.argv[2]) if len(sys.argv) > 2 else 3):
        t, c = time.perf_counter(), time.process_time()
        d.run(1)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    say(part="step3d", n=100_000, fill_s=fill_s, step_s=times, median_step_s=statistics.median(times),
        cpu_s=cpu, median_cpu_s=statistics.median(cpu),
        flowing=[r["flowing"] for r in d.records], btr=btr.__file__)
elif part == "revs":
    for sname, sizes in (("eq1", EQ1), ("equal", btr.Monodisperse(0.3))):
        for vname in ("default", "paper"):
            d = variant(vname, 20000, sizes)
            g0 = RadialSegregation().compute(d.packing)
            say(part="revs", sizes=sname, variant=vname, rev=0, seg=g0.index, seg_centres=g0.centres_index)
            for rev in range(3 if sname == "eq1" else 1):
                t = time.time()
                d.run(100)
                p = d.packing
                s = DrumSurface().compute(p)
                g = RadialSegregation().compute(p)
                w = WallLayer().compute(p)
                say(part="revs", sizes=sname, variant=vname, rev=rev + 1, step_s=(time.time() - t) / 100,
                    angle=s.angle, seg=g.index, seg_centres=g.centres_index, wall_layer=w.count,
                    wall_highest=w.highest, lift_short=sum(r["lift_short"] for r in d.records[-100:]),
                    flowing=float(np.mean([r["flowing"] for r in d.records[-100:]]) / 20000))
                p.save(f"/tmp/drum_revs_{sname}_{vname}_{rev + 1}.npz")
elif part == "angles":
    for vname in ("default", "paper"):
        for step_angle in (0.9, 1.8, 3.6, 7.2):
            d = variant(vname, 20000, EQ1, step_angle=step_angle)
            d.run(int(round(360 / step_angle)))
            before = d.packing
            d.run(1)
            after = d.packing
            s = DrumSurface().compute(after)
            out = dict(part="angles", variant=vname, step_angle=step_angle, angle=s.angle,
                       seg=RadialSegregation().compute(after).index)
            for th in (0.1, 1.0, 3.0):
                f = FlowingLayer(before, step_angle, th).compute(after)
                out[f"flowing_{th}"] = f.fraction
                out[f"thickness_{th}"] = f.thickness
            say(**out)
elif part == "avalanche":
    # where a flowing step's events go: the step after STEPS steps replayed
    # disk by disk (the same packing: a deposit continued one disk at a time
    # is the deposit), counting each disk's falls and rolls
    import btr.engine.redeposit as redeposit_module
    from btr.applications.drum import rotate
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 100_000
    steps = int(sys.argv[3]) if len(sys.argv) > 3 else 30
    d = RotatingDrum(n, EQ1, fill=0.5, seed=1)
    d.run(steps)
    per_disk = []

    class CountingEngine(redeposit_module.Engine2D):
        def run(self, insert_x, first_new, stop, max_events, insert_y=None):
            before = self.events
            for k in range(self.n_fixed, stop):
                super().run(insert_x, first_new, k + 1, max_events, insert_y)
                per_disk.append(self.events - before)
                before = self.events

    before = d.packing
    plain = redeposit_module.Engine2D
    redeposit_module.Engine2D = CountingEngine
    try:
        d.run(1)
    finally:
        redeposit_module.Engine2D = plain
    after = d.packing
    events = np.array(per_disk)
    where = np.empty(n, int)
    where[before.ids] = np.arange(n)
    axis = d.drum.rotation_axis()
    turned = rotate(before.positions[where[after.ids]], axis, math.radians(d.step_angle))
    travel = np.linalg.norm(after.positions - turned, axis=1)
    long = events > 50
    # a small or young bed may have no long rollers: their figures are null
    some = bool(long.any())
    say(part="avalanche", n=n, after_steps=steps, events_per_disk=float(events.mean()),
        percentiles_50_90_99_100=np.percentile(events, [50, 90, 99, 100]).tolist(),
        long_rollers=int(long.sum()), long_share_of_events=float(events[long].sum() / events.sum()),
        long_mean_events=float(events[long].mean()) if some else None,
        long_mean_travel=float(travel[long].mean()) if some else None,
        long_start_height=float(np.median(turned[long, 1] - axis[1])) if some else None,
        long_end_height=float(np.median(after.positions[long, 1] - axis[1])) if some else None,
        drum_radius=d.drum.radius)
