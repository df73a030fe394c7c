"""Speed benchmark of the engines (the paper's Fig. 15, on this machine).

The CPU time to build a 2D heap of N particles from a point source grows as
N^{3/2} in the paper (in 3D the surface, hence the work per particle, grows
as N^{2/3}: N^{5/3} in all). :func:`run_benchmark` times such heaps on a
1-3-10 (half-decade) grid of N, fits the exponent, times a uniform rain into
a walled box (2D) or a periodic box (3D; plus the reference case of 10^5
equal spheres in a periodic box 50 diameters wide), measures the peak memory
of one run of each kind with :mod:`tracemalloc`, and (optionally) the Numba
compile time of a cold start. :func:`format_table` and :func:`write_plot`
present the result.

All times are wall-clock seconds measured with :func:`time.perf_counter`
around :meth:`btr.Simulation.deposit` alone (building the Simulation is not
timed); Numba compilation (or cache loading) is done by a warm-up deposit
before any timing.
"""
import gc
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np

from . import __version__
from ._checks import count, positive_finite
from .containers import Box, OpenFloor, PeriodicBox
from .engine.simulation import Simulation
from .errors import ConfigurationError
from .pictures.files import save_figure
from .sizes import Eq1, Monodisperse
from .sources import PointSource

#: sizes of the heap benchmark: eq. (1) radii between these (length units), in 2D and 3D
HEAP_RADII = (0.5, 1.0)
#: radius of the box-rain particles (length units)
BOX_RADIUS = 1.0
#: mantissas of the half-decade grid of N
GRID_MANTISSAS = (1, 3)
#: the heap exponent is fitted over N >= this
EXPONENT_MIN_N = 10_000

#: 3D: radius of the rained spheres (diameter 1: widths are in diameters)
BOX_RADIUS_3D = 0.5
#: 3D: default width of the periodic box of the rain (diameters)
BOX_WIDTH_3D = 100.0
#: 3D: the reference case (N, periodic box width) timed by SALTED at 188 us/sphere
REFERENCE_3D = (100_000, 50.0)
#: heap time grows as N^this in the paper's argument (2D: n^{1/2} per particle)
REFERENCE_EXPONENT = {2: 1.5, 3: 5.0 / 3.0}

#: the 3D issue's targets: key -> (description, limit, unit)
TARGETS_3D = {
    "reference_us_per_sphere": ("1e5 spheres, periodic box 50 wide", 6.0, "us/sphere"),
    "box_1e6_seconds": ("1e6 spheres, periodic box 100 x 100", 30.0, "s"),
    "heap_1e6_seconds": ("3D heap of 1e6 spheres", 120.0, "s"),
    "heap_memory_1e6": ("heap memory at 1e6 spheres", 150.0, "bytes/sphere"),
    "box_memory_1e6": ("box memory at 1e6 spheres", 150.0, "bytes/sphere"),
}

#: the 2D issue's targets: key -> (description, limit, unit)
TARGETS = {
    "heap_1e5_seconds": ("heap of 1e5 particles", 4.0, "s"),
    "heap_1e6_seconds": ("heap of 1e6 particles", 100.0, "s"),
    "box_1e6_seconds": ("box rain, 1e6 particles, width 1e4", 2.0, "s"),
    "heap_memory_1e6": ("heap memory at 1e6 particles", 100.0, "bytes/particle"),
    "box_memory_1e6": ("box memory at 1e6 particles", 100.0, "bytes/particle"),
}

# the cold-start command: a tiny deposit of each kind (compiles every kernel)
_COMPILE_CODE = {
    2: ("import btr\n"
        "btr.Simulation(btr.OpenFloor(), seed=1).deposit("
        f"100, btr.Eq1{HEAP_RADII!r}, btr.PointSource(0.0))\n"
        f"btr.Simulation(btr.Box(20.0), seed=1).deposit(100, btr.Monodisperse({BOX_RADIUS!r}))\n"),
    3: ("import btr\n"
        "btr.Simulation(btr.OpenFloor(), seed=1, dim=3).deposit("
        f"100, btr.Eq1{HEAP_RADII!r}, btr.PointSource(0.0))\n"
        "btr.Simulation(btr.PeriodicBox(10.0), seed=1, dim=3).deposit("
        f"100, btr.Monodisperse({BOX_RADIUS_3D!r}))\n"),
}


# ----------------------------------------------------------------------------
# the benchmark


def run_benchmark(max_n=1_000_000, min_n=1_000, repeats=3, large_repeats=1, large_n=200_000,
                  box_n=1_000_000, box_width=None, seed=1, measure_compile=True, log=None,
                  dim=2, reference=True):
    """Time heaps from a point source and a rain into a box.

    Parameters
    ----------
    max_n : int
        Largest heap (particles); always part of the grid.
    min_n : int
        Smallest heap (particles). The heaps are ``min_n``, ``max_n`` and the
        half-decade values 1, 3, 10, 30, ... x 10^k between them.
    repeats : int
        Timed runs of each heap with N <= ``large_n`` (and of the box if
        ``box_n <= large_n``).
    large_repeats : int
        Timed runs of each heap above ``large_n`` (the box rain always gets ``repeats``).
    large_n : int
        Particle count above which ``large_repeats`` applies.
    box_n : int
        Particles rained into the box; 0 skips the box benchmark.
    box_width : float or None
        2D: distance between the box walls (length units; the particles
        have radius 1; default 1e4). 3D: period of the square periodic box
        (the spheres have radius 0.5; default 100).
    seed : int
        Seed of every simulation (the runs of one size are identical, so
        their spread is timing noise only).
    measure_compile : bool
        Also time a cold start (empty Numba cache) and a warm start in a
        subprocess; takes some seconds.
    log : callable or None
        Called with a short progress line (str) after each measurement.
    dim : int
        2 (disks) or 3 (spheres).
    reference : bool
        3D only: also time :data:`REFERENCE_3D` (``repeats`` runs).

    Returns
    -------
    dict
        JSON-serialisable result with keys

        ``machine``
            python, numpy, numba and btr versions, CPU count, platform.
        ``parameters``
            the arguments above (except ``log``).
        ``heap``
            one record per N, ascending: ``n``, ``seconds`` (median of the
            runs, s), ``seconds_min``, ``seconds_max``, ``runs`` (list of
            s), ``events`` (falls and rolls), ``events_per_particle``,
            ``ns_per_event`` (median time per event, ns), ``us_per_particle``
            (median time per particle, microseconds), ``surface`` (particles
            in the final surface set).
        ``heap_exponent``
            least-squares exponent p of t ~ N^p over the heaps with
            N >= 1e4 (all heaps if fewer than two), None if only one N.
        ``box``
            the same record for the box (plus ``width``), or None.
        ``reference``
            3D: the same record for :data:`REFERENCE_3D` (plus ``width``),
            or None.
        ``memory``
            ``heap_bytes_per_particle`` (at N = ``max_n``) and
            ``box_bytes_per_particle`` (None without box): peak traced
            memory of one untimed deposit divided by N (also ``heap_n``,
            ``box_n``, ``heap_peak_bytes``, ``box_peak_bytes``).
        ``compile``
            ``cold_seconds``, ``warm_seconds`` (wall time of the whole
            subprocess, s) and ``compile_seconds`` (their difference), or
            None.
        ``targets``
            for each speed target whose size was run (keys of
            :data:`TARGETS`): ``{"limit": ..., "measured": ..., "met": bool}``.
    """
    max_n = count(max_n, "max_n", minimum=1)
    min_n = count(min_n, "min_n", minimum=1)
    if min_n > max_n:
        raise ConfigurationError(f"min_n ({min_n}) must not exceed max_n ({max_n})")
    repeats = count(repeats, "repeats", minimum=1)
    large_repeats = count(large_repeats, "large_repeats", minimum=1)
    large_n = count(large_n, "large_n")
    box_n = count(box_n, "box_n")
    if dim not in (2, 3):
        raise ConfigurationError(f"dim must be 2 or 3, got {dim!r}")
    if box_width is None:
        box_width = 1e4 if dim == 2 else BOX_WIDTH_3D
    box_width = positive_finite(box_width, "box_width")
    seed = count(seed, "seed")
    if log is not None and not callable(log):
        raise ConfigurationError(f"log must be callable or None, got {log!r}")
    say = log if log is not None else (lambda line: None)

    def runs_for(n):
        return repeats if n <= large_n else large_repeats

    result = {
        "machine": machine_info(),
        "parameters": {
            "max_n": max_n, "min_n": min_n, "repeats": repeats,
            "large_repeats": large_repeats, "large_n": large_n, "box_n": box_n,
            "box_width": box_width, "seed": seed, "measure_compile": bool(measure_compile),
            "dim": dim,
        },
    }

    # warm-up: compile (or load from the cache) every kernel before timing
    start = time.perf_counter()
    _heap_deposit(50, seed, dim)
    if box_n or (dim == 3 and reference):
        _box_deposit(50, 10.0 if dim == 3 else box_width, seed, dim)
    say(f"warm-up (compilation / cache loading): {time.perf_counter() - start:.2f} s")

    heap = []
    for n in heap_sizes(min_n, max_n):
        record = _timed(lambda n=n: _heap_deposit(n, seed, dim), n, runs_for(n), f"heap N={n}",
                        say)
        heap.append(record)
    result["heap"] = heap
    try:
        result["heap_exponent"] = fit_exponent([r["n"] for r in heap],
                                               [r["seconds"] for r in heap],
                                               min_n=EXPONENT_MIN_N)
    except ValueError:
        result["heap_exponent"] = None
    if result["heap_exponent"] is not None:
        say(f"heap exponent: {result['heap_exponent']:.3f}")

    box = None
    if box_n:
        # the rain is cheap (seconds), so it always gets ``repeats`` runs: a
        # median, not one sample of a noisy machine
        box = _timed(lambda: _box_deposit(box_n, box_width, seed, dim), box_n, repeats,
                     f"box N={box_n} width={box_width:g}", say)
        box["width"] = box_width
    result["box"] = box
    result["reference"] = None
    if dim == 3 and reference:
        n_ref, width_ref = REFERENCE_3D
        record = _timed(lambda: _box_deposit(n_ref, width_ref, seed, dim), n_ref, repeats,
                        f"reference N={n_ref} periodic width={width_ref:g}", say)
        record["width"] = width_ref
        result["reference"] = record

    memory = {"heap_n": max_n}
    peak = _peak_memory(lambda: _heap_deposit(max_n, seed, dim))
    memory["heap_peak_bytes"] = peak
    memory["heap_bytes_per_particle"] = peak / max_n
    say(f"memory heap N={max_n}: {peak / max_n:.1f} bytes/particle")
    memory["box_n"] = box_n if box_n else None
    memory["box_peak_bytes"] = None
    memory["box_bytes_per_particle"] = None
    if box_n:
        peak = _peak_memory(lambda: _box_deposit(box_n, box_width, seed, dim))
        memory["box_peak_bytes"] = peak
        memory["box_bytes_per_particle"] = peak / box_n
        say(f"memory box N={box_n}: {peak / box_n:.1f} bytes/particle")
    result["memory"] = memory

    result["compile"] = None
    if measure_compile:
        result["compile"] = _measure_compile(_COMPILE_CODE[dim])
        c = result["compile"]
        say(f"cold start {c['cold_seconds']:.2f} s, warm start {c['warm_seconds']:.2f} s, "
            f"compile {c['compile_seconds']:.2f} s")

    result["targets"] = _evaluate_targets(result)
    return result


def heap_sizes(min_n, max_n):
    """The heap sizes: ``min_n``, ``max_n`` and the half-decade values between.

    Parameters
    ----------
    min_n, max_n : int
        Smallest and largest number of particles (``1 <= min_n <= max_n``).

    Returns
    -------
    list of int
        Ascending, without duplicates; ``(1000, 10**6)`` gives
        ``[1000, 3000, 10000, 30000, 100000, 300000, 1000000]``.

    Examples
    --------
    >>> heap_sizes(1000, 1_000_000)
    [1000, 3000, 10000, 30000, 100000, 300000, 1000000]
    >>> heap_sizes(2000, 50_000)
    [2000, 3000, 10000, 30000, 50000]
    """
    sizes = {min_n, max_n}
    decade = 10 ** int(math.floor(math.log10(min_n)))
    while decade <= max_n:
        for mantissa in GRID_MANTISSAS:
            value = mantissa * decade
            if min_n <= value <= max_n:
                sizes.add(value)
        decade *= 10
    return sorted(sizes)


def _heap_deposit(n, seed, dim=2):
    """A heap of ``n`` particles from a point source; returns (Simulation, seconds)."""
    sim = Simulation(OpenFloor(), seed=seed, dim=dim)
    sizes = Eq1(*HEAP_RADII)  # eq. (1) in 2D and 3D, as in the tables so far
    source = PointSource(0.0)
    start = time.perf_counter()
    sim.deposit(n, sizes, source)
    return sim, time.perf_counter() - start


def _box_deposit(n, width, seed, dim=2):
    """A uniform rain of ``n`` particles into a box (3D: a periodic box);
    returns (Simulation, seconds)."""
    if dim == 3:
        sim = Simulation(PeriodicBox(width), seed=seed, dim=3)
        sizes = Monodisperse(BOX_RADIUS_3D)
    else:
        sim = Simulation(Box(width), seed=seed)
        sizes = Monodisperse(BOX_RADIUS)
    start = time.perf_counter()
    sim.deposit(n, sizes)
    return sim, time.perf_counter() - start


def _timed(deposit, n, runs, label, say):
    """Run ``deposit`` ``runs`` times; the record of :func:`run_benchmark`."""
    seconds = []
    events = surface = None
    for run in range(runs):
        gc.collect()
        sim, elapsed = deposit()
        seconds.append(elapsed)
        events = sim.last_engine.events
        # the 3D engine keeps no surface set
        surface = getattr(sim.last_engine, "surface_count", lambda: None)()
        del sim
        say(f"{label} run {run + 1}/{runs}: {elapsed:.3f} s, {events} events")
    median = float(np.median(seconds))
    return {
        "n": int(n),
        "seconds": median,
        "seconds_min": float(min(seconds)),
        "seconds_max": float(max(seconds)),
        "runs": [float(s) for s in seconds],
        "events": int(events),
        "events_per_particle": events / n,
        "ns_per_event": median / events * 1e9 if events else None,
        "us_per_particle": median / n * 1e6,
        "surface": None if surface is None else int(surface),
    }


def _peak_memory(deposit):
    """Peak memory (bytes) traced by :mod:`tracemalloc` during ``deposit()``,
    including the Simulation's arrays; NumPy allocations are traced."""
    gc.collect()
    was_tracing = tracemalloc.is_tracing()
    if was_tracing:
        tracemalloc.stop()
    tracemalloc.start()
    try:
        sim, _ = deposit()
        _, peak = tracemalloc.get_traced_memory()
        del sim
    finally:
        tracemalloc.stop()
        if was_tracing:
            tracemalloc.start()
    return int(peak)


def _time_subprocess(code, env):
    """Wall time (s) of ``python -c code`` in a fresh interpreter.

    Parameters
    ----------
    code : str
        Python source run with :data:`sys.executable` ``-c``.
    env : dict
        The subprocess's complete environment.

    Returns
    -------
    float
        Seconds from launch to exit (interpreter start-up included).

    Raises
    ------
    RuntimeError
        If the command exits with a non-zero status (its stderr is quoted).
    """
    start = time.perf_counter()
    completed = subprocess.run([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, check=False)
    elapsed = time.perf_counter() - start
    if completed.returncode != 0:
        tail = completed.stderr.strip().splitlines()[-5:]
        raise RuntimeError(f"benchmark subprocess failed with status {completed.returncode}: "
                           + " | ".join(tail))
    return elapsed


def _measure_compile(code=_COMPILE_CODE[2]):
    """Cold and warm start of ``code`` with a fresh Numba cache directory.

    Returns
    -------
    dict
        ``cold_seconds`` (empty cache: every kernel compiles), ``warm_seconds``
        (same cache directory: kernels are loaded) and ``compile_seconds``
        (their difference), all in s.
    """
    cache = tempfile.mkdtemp(prefix="btr-bench-numba-")
    try:
        env = dict(os.environ)
        env["NUMBA_CACHE_DIR"] = cache
        # the subprocess imports the same btr as this process
        package_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        env["PYTHONPATH"] = os.pathsep.join(
            [package_root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
        cold = _time_subprocess(code, env)
        warm = _time_subprocess(code, env)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    return {"cold_seconds": cold, "warm_seconds": warm, "compile_seconds": cold - warm}


def _evaluate_targets(result):
    """The entries of :data:`TARGETS` (or :data:`TARGETS_3D`) whose size was run."""
    dim = result.get("parameters", {}).get("dim", 2)
    measured = {}
    heap = {record["n"]: record for record in result["heap"]}
    if dim == 2 and 100_000 in heap:
        measured["heap_1e5_seconds"] = heap[100_000]["seconds"]
    if 1_000_000 in heap:
        measured["heap_1e6_seconds"] = heap[1_000_000]["seconds"]
    reference = result.get("reference")
    if dim == 3 and reference is not None:
        measured["reference_us_per_sphere"] = reference["us_per_particle"]
    box = result.get("box")
    box_width = 1e4 if dim == 2 else BOX_WIDTH_3D
    if box is not None and box["n"] == 1_000_000 and box["width"] == box_width:
        measured["box_1e6_seconds"] = box["seconds"]
    memory = result.get("memory") or {}
    if memory.get("heap_n") == 1_000_000:
        measured["heap_memory_1e6"] = memory["heap_bytes_per_particle"]
    if memory.get("box_n") == 1_000_000:
        measured["box_memory_1e6"] = memory["box_bytes_per_particle"]
    return _compare(measured, TARGETS_3D if dim == 3 else TARGETS)


def _compare(measured, targets_table):
    targets = {}
    for key, (_, limit, _) in targets_table.items():
        if key in measured:
            targets[key] = {"limit": limit, "measured": float(measured[key]),
                            "met": bool(measured[key] <= limit)}
    return targets


def machine_info():
    """Versions and hardware of this machine (JSON-ready dict)."""
    import numba

    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not on Linux
        usable = None
    return {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "btr": __version__,
        "cpu_count": os.cpu_count(),
        "cpu_usable": usable,
        "processor": platform.processor() or platform.machine(),
        "platform": platform.platform(),
    }


# ----------------------------------------------------------------------------
# fit, table, plot


def _fit_mask(ns, min_n):
    """The points a fit uses: N >= min_n, or all if fewer than two qualify."""
    keep = np.asarray(ns) >= min_n
    if np.count_nonzero(keep) < 2:
        keep = np.ones(keep.shape, dtype=bool)
    return keep


def _power_law(ns, seconds, min_n):
    """Least-squares fit ``log t = log c + p log N``; returns (p, c)."""
    ns = np.asarray(ns, dtype=np.float64)
    seconds = np.asarray(seconds, dtype=np.float64)
    if ns.shape != seconds.shape or ns.ndim != 1:
        raise ValueError("ns and seconds must be 1D sequences of the same length")
    if not (np.all(ns > 0) and np.all(seconds > 0)
            and np.all(np.isfinite(ns)) and np.all(np.isfinite(seconds))):
        raise ValueError("ns and seconds must be positive and finite")
    keep = _fit_mask(ns, min_n)
    x = np.log(ns[keep])
    y = np.log(seconds[keep])
    if x.size < 2 or np.ptp(x) == 0.0:
        raise ValueError("fitting an exponent needs at least two different N")
    xm, ym = x.mean(), y.mean()
    slope = float(np.sum((x - xm) * (y - ym)) / np.sum((x - xm) ** 2))
    return slope, float(math.exp(ym - slope * xm))


def fit_exponent(ns, seconds, min_n=10_000):
    """Exponent p of a power law t = c N^p fitted to timings.

    Parameters
    ----------
    ns : sequence of int
        Particle counts.
    seconds : sequence of float
        Times (s, > 0), one per N.
    min_n : int
        Use only the points with N >= ``min_n``; if fewer than two qualify,
        all points are used.

    Returns
    -------
    float
        Least-squares slope of log t against log N.

    Raises
    ------
    ValueError
        Fewer than two different N, mismatched lengths, or non-positive values.

    Examples
    --------
    >>> round(fit_exponent([1e4, 1e5, 1e6], [0.1, 0.1 * 10 ** 1.5, 100.0]), 6)
    1.5
    """
    return _power_law(ns, seconds, min_n)[0]


def _fmt(value, spec):
    return "-" if value is None else format(value, spec)


def format_table(result):
    """A human-readable report of a :func:`run_benchmark` result.

    Parameters
    ----------
    result : dict
        As returned by :func:`run_benchmark` (or read back from its JSON).

    Returns
    -------
    str
        Machine line, heap table (one row per N), exponent, box rain,
        memory, compile time and targets, one per line (no final newline).
    """
    lines = []
    machine = result.get("machine") or {}
    if machine:
        lines.append(f"python {machine.get('python')}, numpy {machine.get('numpy')}, "
                     f"numba {machine.get('numba')}, {machine.get('cpu_count')} CPUs, "
                     f"{machine.get('platform')}")
        lines.append("")
    header = (f"{'N':>9} {'runs':>4} {'median s':>10} {'min s':>10} {'max s':>10} "
              f"{'events':>12} {'ev/part':>9} {'ns/event':>9} {'us/part':>10} {'surface':>8}")

    def row(label, record):
        return (f"{label:>9} {len(record['runs']):>4} {record['seconds']:>10.4f} "
                f"{record['seconds_min']:>10.4f} {record['seconds_max']:>10.4f} "
                f"{record['events']:>12d} {record['events_per_particle']:>9.2f} "
                f"{_fmt(record['ns_per_event'], '9.1f'):>9} "
                f"{record['us_per_particle']:>10.2f} {_fmt(record['surface'], '8d'):>8}")

    dim = (result.get("parameters") or {}).get("dim", 2)
    noun = "disks" if dim == 2 else "spheres"
    lines.append(f"{dim}D heap of {noun} from a point source (open floor, radii 0.5-1, "
                 f"equal mass per radius)")
    lines.append(header)
    for record in result.get("heap", []):
        lines.append(row(str(record["n"]), record))
    exponent = result.get("heap_exponent")
    lines.append(f"fitted exponent t ~ N^p (N >= {EXPONENT_MIN_N} if available): "
                 f"p = {_fmt(exponent, '.3f')}  (paper's argument: "
                 f"{REFERENCE_EXPONENT[dim]:.3g})")
    box = result.get("box")
    if box is not None:
        lines.append("")
        if dim == 2:
            lines.append(f"uniform rain into a box of width {box.get('width', float('nan')):g} "
                         f"(radius {BOX_RADIUS:g})")
        else:
            lines.append(f"uniform rain into a periodic box {box.get('width', float('nan')):g} "
                         f"x {box.get('width', float('nan')):g} (radius {BOX_RADIUS_3D:g})")
        lines.append(header)
        lines.append(row(str(box["n"]), box))
    reference = result.get("reference")
    if reference is not None:
        lines.append("")
        lines.append(f"reference: {reference['n']} equal spheres into a periodic box "
                     f"{reference['width']:g} diameters wide (SALTED, C++: 188 us/sphere)")
        lines.append(header)
        lines.append(row(str(reference["n"]), reference))
    memory = result.get("memory")
    if memory:
        lines.append("")
        lines.append(f"peak traced memory: heap N={memory.get('heap_n')}: "
                     f"{_fmt(memory.get('heap_bytes_per_particle'), '.1f')} bytes/particle")
        if memory.get("box_bytes_per_particle") is not None:
            lines.append(f"                    box  N={memory.get('box_n')}: "
                         f"{memory['box_bytes_per_particle']:.1f} bytes/particle")
    compile_ = result.get("compile")
    if compile_:
        lines.append("")
        lines.append(f"cold start {compile_['cold_seconds']:.2f} s, warm start "
                     f"{compile_['warm_seconds']:.2f} s: compile time "
                     f"{compile_['compile_seconds']:.2f} s")
    targets = result.get("targets") or {}
    if targets:
        lines.append("")
        lines.append("targets:")
        for key, target in targets.items():
            table = TARGETS_3D if dim == 3 else TARGETS
            description, _, unit = table.get(key, (key, None, ""))
            verdict = "met" if target["met"] else "NOT met"
            lines.append(f"  {description:<38} {target['measured']:>10.3f} {unit} "
                         f"(limit {target['limit']:g} {unit}): {verdict}")
    return "\n".join(lines)


def write_plot(result, path, dpi=120):
    """Log-log plot of the heap times, written atomically as a PNG.

    Shows the median time of each heap with the min/max of its runs as
    error bars, the fitted power law (over the points used for
    ``heap_exponent``), a reference N^{3/2} line through the largest heap
    and, if present, the box rain as a separate marker.

    Parameters
    ----------
    result : dict
        As returned by :func:`run_benchmark`.
    path : str or os.PathLike
        Output file (PNG whatever the extension). It is written to a
        temporary file in the same directory and moved into place with
        :func:`os.replace`; the temporary file is removed on error.
    dpi : int
        Resolution (dots per inch) of the 6.4 x 4.8 inch figure.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    heap = result.get("heap") or []
    if not heap:
        raise ValueError("the result has no heap timings to plot")
    ns = np.array([r["n"] for r in heap], dtype=np.float64)
    med = np.array([r["seconds"] for r in heap])
    low = med - np.array([r["seconds_min"] for r in heap])
    high = np.array([r["seconds_max"] for r in heap]) - med

    figure = Figure(figsize=(6.4, 4.8), dpi=dpi)
    FigureCanvasAgg(figure)
    ax = figure.add_subplot(1, 1, 1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.errorbar(ns, med, yerr=np.vstack([np.maximum(low, 0), np.maximum(high, 0)]),
                fmt="o", color="C0", capsize=3, label="heap (median, min-max)", zorder=3)
    span = np.geomspace(ns.min(), ns.max(), 50) if ns.size > 1 else ns
    try:
        exponent, prefactor = _power_law(ns, med, EXPONENT_MIN_N)
    except ValueError:
        exponent = None
    if exponent is not None:
        used = ns[_fit_mask(ns, EXPONENT_MIN_N)]
        ax.plot(span, prefactor * span ** exponent, "-", color="C1",
                label=f"fit over N = {int(used.min())}-{int(used.max())}: "
                      f"$t \\propto N^{{{exponent:.3f}}}$")
    dim = (result.get("parameters") or {}).get("dim", 2)
    largest = int(np.argmax(ns))
    reference_exponent = REFERENCE_EXPONENT[dim]
    ax.plot(span, med[largest] * (span / ns[largest]) ** reference_exponent, "--", color="0.4",
            label=f"reference $N^{{{reference_exponent:.3g}}}$ through the largest heap")
    box = result.get("box")
    if box is not None:
        ax.errorbar([box["n"]], [box["seconds"]],
                    yerr=[[max(box["seconds"] - box["seconds_min"], 0)],
                          [max(box["seconds_max"] - box["seconds"], 0)]],
                    fmt="s", mfc="none", color="C2", capsize=3,
                    label=f"{'periodic ' if dim == 3 else ''}box rain, "
                          f"width {box.get('width', float('nan')):g}")
    ax.set_xlabel("N (particles)")
    ax.set_ylabel("wall time (s)")
    ax.set_title(f"{dim}D heap from a point source: time to build (cf. Fig. 15)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    figure.tight_layout()
    save_figure(figure, path, dpi, image_format="png")


#: powder benchmark defaults: (particles, box width) pairs at the paper's N / L^2
POWDER_SYSTEMS = ((6_000, 200.0), (24_000, 400.0))
#: block sides of the powder benchmark, in mean diameters
POWDER_BLOCKS = (5.0, 10.0)
#: particles per unit area of the floor of the 3D powder benchmark (that of
#: the issue's 3D target, 10^6 spheres in a box 400 x 400: a bed about 70 high)
POWDER_3D_AREAL_DENSITY = 6.25
#: 3D powder benchmark defaults: (particles, box width) pairs
POWDER_3D_SYSTEMS = ((20_000, 56.6), (100_000, 126.5))


def powder_system(n, dim):
    """The benchmark's box width (length units) for ``n`` particles: in 2D the
    paper's N / L^2 (2.6 sqrt(N)), in 3D :data:`POWDER_3D_AREAL_DENSITY`."""
    if dim == 3:
        return (int(n), round(math.sqrt(n / POWDER_3D_AREAL_DENSITY), 1))
    return (int(n), 2.6 * n ** 0.5)


def run_powder_benchmark(systems=None, blocks=POWDER_BLOCKS, cycles=3, seed=1, log=None,
                         dim=2):
    """Time the powder's cycles (:class:`btr.applications.powder.Powder`)
    against N and the block side l.

    Parameters
    ----------
    systems : sequence of (int, float) or None
        ``(N, L)`` pairs: particles and the distance between the walls (3D:
        a square box L x L). Default :data:`POWDER_SYSTEMS` (2D) or
        :data:`POWDER_3D_SYSTEMS` (3D).
    blocks : sequence of float
        Block sides, in mean diameters.
    cycles : int
        Cycles per run (>= 1); the initial deposit is timed apart.
    seed : int
        Seed of every run.
    log : callable or None
        Called with a progress line (str) after each run.
    dim : int
        2 or 3.

    Returns
    -------
    dict
        ``machine``, ``parameters`` and ``runs``: one record per (N, L, l)
        with ``n``, ``width``, ``block``, ``initial_seconds`` (the initial
        deposit of chains of 3), ``cycle_seconds`` (each cycle),
        ``median_cycle_seconds``, ``us_per_particle_cycle`` and
        ``packing_fraction`` (after the last cycle, strip method).
    """
    from .applications.powder import Powder

    cycles = count(cycles, "cycles", minimum=1)
    seed = count(seed, "seed")
    if dim not in (2, 3):
        raise ConfigurationError(f"dim must be 2 or 3, not {dim!r}")
    if systems is None:
        systems = POWDER_SYSTEMS if dim == 2 else POWDER_3D_SYSTEMS
    say = log if log is not None else (lambda line: None)
    # warm-up: compile (or load from the cache) the kernels before timing
    if dim == 2:
        Powder(300, 60.0, block=5.0, seed=seed).run(1)
    else:
        Powder(600, 20.0, dim=3, block=2.0, seed=seed).run(1)
    runs = []
    for n, width in systems:
        for block in blocks:
            powder = Powder(int(n), float(width), dim=dim, block=float(block),
                            seed=seed).run(cycles)
            seconds = [row["seconds"] for row in powder.table[1:]]
            median = float(np.median(seconds))
            record = {"dim": dim, "n": int(n), "width": float(width), "block": float(block),
                      "initial_seconds": powder.table[0]["seconds"],
                      "cycle_seconds": seconds, "median_cycle_seconds": median,
                      "us_per_particle_cycle": 1e6 * median / max(1, int(n)),
                      "packing_fraction": powder.table[-1]["packing_fraction"]}
            runs.append(record)
            say(f"powder {dim}D N={n} L={width:g} l={block:g}: {median:.3f} s per cycle")
    return {"machine": machine_info(),
            "parameters": {"dim": dim, "systems": [list(s) for s in systems],
                           "blocks": list(blocks), "cycles": cycles, "seed": seed},
            "runs": runs}


#: drum sizes of ``btr bench --drum`` (particles), 2D and 3D
DRUM_SIZES = {2: (10_000, 100_000), 3: (10_000,)}
#: ``btr bench --drum``: the flowed bed is timed after this many steps. The
#: fill leaves the surface flat, and the bed turns nearly rigidly until its
#: surface passes the rule's angle of repose (about 70 degrees: some 20 steps
#: of 3.6); from then on an avalanche runs down the surface in every step
#: (README: the events per particle peak near step 30 and settle by step 50)
DRUM_FLOWED_STEPS = 50


def run_drum_benchmark(sizes=None, dim=2, steps=5, seed=1, log=None, flowed=DRUM_FLOWED_STEPS):
    """Time the rotating drum (:class:`btr.applications.drum.RotatingDrum`):
    the fill and the steps, against N, half full, default rule.

    The first steps after the fill are cheap: the bed turns nearly rigidly
    (2--3 events per particle) until its surface passes the angle of
    repose. From then on every step carries an avalanche down the free
    surface whose particles roll about one event per particle passed, over
    a chord that grows as the drum's radius, so the events per particle of
    a step grow as sqrt(N). So the steps are timed twice: ``steps``
    right after the fill, and ``steps`` more once ``flowed`` steps have
    turned the bed (the cost of a revolution is the second).

    Args:
        sizes: particle counts (default :data:`DRUM_SIZES` of ``dim``).
        dim: 2 (eq. (1) radii in (0.1, 1)) or 3 (radii uniform in (0.5, 1)).
        steps: steps timed per size and phase (>= 1; medians are reported).
        seed: seed of every run.
        log: called with a progress line after each size.
        flowed: the step after which the flowed bed is timed (0: not timed;
            otherwise at least ``steps``).

    Returns:
        dict with ``machine``, ``parameters`` and ``runs``: per N the drum
        radius, ``fill_seconds``, ``step_seconds`` (each step after the
        fill), ``median_step_seconds``, ``us_per_particle_step``,
        ``events_per_particle`` (the median step's mean falls and rolls),
        the same with the prefix ``flowed_`` for the steps after
        ``flowed`` (None if not timed), and ``revolution_seconds``: 100
        steps at the flowed median (the first median if not timed).
    """
    import statistics

    from .applications.drum import RotatingDrum
    from .sizes import EqualMassPerRadius, Uniform

    steps = count(steps, "steps", minimum=1)
    flowed = count(flowed, "flowed steps")
    if 0 < flowed < steps:
        raise ConfigurationError(f"the flowed bed is timed after at least the {steps} steps "
                                 f"timed from the fill, got {flowed}")
    sizes = DRUM_SIZES[dim] if sizes is None else tuple(count(n, "drum size", minimum=1)
                                                         for n in sizes)
    radii = EqualMassPerRadius(0.1, 1.0) if dim == 2 else Uniform(0.5, 1.0)
    RotatingDrum(300, radii, dim=dim, seed=seed).run(1)   # compile, outside the timing

    def timed(drum, n):
        times, events = [], []
        for _ in range(steps):
            start = time.perf_counter()
            drum.run(1)
            times.append(time.perf_counter() - start)
            events.append(drum.records[-1]["events"] / n)
        return times, statistics.median(times), statistics.median(events)

    runs = []
    for n in sizes:
        start = time.perf_counter()
        drum = RotatingDrum(n, radii, dim=dim, seed=seed)
        fill = time.perf_counter() - start
        times, median, events = timed(drum, n)
        record = {"n": n, "drum_radius": drum.drum.radius, "fill_seconds": fill,
                  "step_seconds": times, "median_step_seconds": median,
                  "us_per_particle_step": 1e6 * median / n, "events_per_particle": events,
                  "flowed_after": flowed or None, "flowed_step_seconds": None,
                  "flowed_median_step_seconds": None, "flowed_us_per_particle_step": None,
                  "flowed_events_per_particle": None}
        if flowed:
            drum.run(flowed - steps)
            flowed_times, flowed_median, flowed_events = timed(drum, n)
            record.update(flowed_step_seconds=flowed_times,
                          flowed_median_step_seconds=flowed_median,
                          flowed_us_per_particle_step=1e6 * flowed_median / n,
                          flowed_events_per_particle=flowed_events)
            median = flowed_median
        record["revolution_seconds"] = 100 * median
        runs.append(record)
        if log is not None:
            log(format_drum_record(record, dim))
    return {"machine": machine_info(),
            "parameters": {"dim": dim, "steps": steps, "flowed": flowed, "seed": seed,
                           "sizes": radii.to_dict(), "fill": 0.5},
            "runs": runs}


def format_drum_record(record, dim):
    """One line for a run of :func:`run_drum_benchmark`."""
    line = (f"drum {dim}D N={record['n']}: radius {record['drum_radius']:.1f}, fill "
            f"{record['fill_seconds']:.2f} s, step {record['median_step_seconds']:.3f} s "
            f"({record['us_per_particle_step']:.2f} us, {record['events_per_particle']:.1f} "
            f"events per particle)")
    if record["flowed_after"]:
        line += (f"; after {record['flowed_after']} steps {record['flowed_median_step_seconds']:.3f}"
                 f" s ({record['flowed_us_per_particle_step']:.2f} us, "
                 f"{record['flowed_events_per_particle']:.1f} events per particle)")
    return line + f"; a revolution of 100 steps {record['revolution_seconds']:.0f} s"


# ----------------------------------------------------------------------------
# the commands as the user runs them (``btr bench --commands``)

#: the timed commands: (key, what is timed, arguments after ``python``, target s
#: or None, the deposit the command makes or None); the deposit is
#: (dim, container width, periodic, n, radius) with uniform rain and seed 1,
#: as the command makes it
COMMANDS = (
    ("box3d_1e5", "btr box --dim 3 -n 100000 --width 100 --radius 1 --periodic --no-png",
     ["-m", "btr.cli", "box", "--dim", "3", "-n", "100000", "--width", "100", "--radius", "1",
      "--periodic", "--no-png", "-q", "-o", "box3d.npz"], 1.5, (3, 100.0, True, 100_000, 1.0)),
    ("box2d_1e6", "btr box -n 1000000 --width 10000 --radius 1 --no-png",
     ["-m", "btr.cli", "box", "-n", "1000000", "--width", "10000", "--radius", "1",
      "--no-png", "-q", "-o", "box2d.npz"], 2.5, (2, 10_000.0, False, 1_000_000, 1.0)),
    ("box2d_1e6_png", "btr box -n 1000000 --width 10000 --radius 1 (with its picture)",
     ["-m", "btr.cli", "box", "-n", "1000000", "--width", "10000", "--radius", "1",
      "-q", "-o", "box2d_png.npz"], None, (2, 10_000.0, False, 1_000_000, 1.0)),
    ("help", "btr --help", ["-m", "btr.cli", "--help"], 0.3, None),
    ("import", 'python -c "import btr"', ["-c", "import btr"], 0.5, None),
)


def run_command_benchmark(repeats=3, keys=None, log=None):
    """Time the commands of :data:`COMMANDS` as the user runs them: each in a
    fresh interpreter (``python -m btr.cli ...``, start-up, imports, Numba
    cache loading, the deposit, the file and picture included), after one
    untimed run that warms the caches; beside each deposit, the time of the
    same deposit in this process (:meth:`btr.Simulation.deposit` alone,
    after a warm-up deposit).

    Args:
        repeats: timed runs of each command (the median is reported).
        keys: the keys of :data:`COMMANDS` to run (default: all).
        log: optional callable receiving one progress line per run.

    Returns:
        dict: ``machine``, ``parameters`` (with the load average before the
        runs) and ``commands``, a list of records with ``key``,
        ``command``, ``runs`` (wall s), ``seconds`` (their median),
        ``cpu_runs`` and ``cpu_seconds`` (user + system time of the
        process), ``target`` (wall s or None), ``ok`` (the median wall time
        within the target; None without a target), ``deposit_seconds`` and
        ``deposit_cpu_seconds`` (the in-process deposit, wall and CPU, or
        None).

    Raises:
        ConfigurationError: an unknown key or ``repeats`` < 1.
        RuntimeError: a command failed (its standard error is quoted).
    """
    repeats = count(repeats, "repeats", minimum=1)
    known = [entry[0] for entry in COMMANDS]
    keys = known if keys is None else list(keys)
    unknown = [key for key in keys if key not in known]
    if unknown:
        raise ConfigurationError(f"unknown command key {unknown[0]!r}; known: {', '.join(known)}")
    say = log or (lambda line: None)
    env = dict(os.environ)
    package_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join(
        [package_root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    records = []
    deposits = {}
    workdir = tempfile.mkdtemp(prefix="btr-bench-commands-")
    try:
        for key, command, argv, target, deposit in COMMANDS:
            if key not in keys:
                continue
            _run_command(argv, env, workdir)  # warm: caches, page cache
            runs, cpu = [], []
            for run in range(repeats):
                wall, used = _run_command(argv, env, workdir)
                runs.append(wall)
                cpu.append(used)
                say(f"{command}: run {run + 1}/{repeats}: {wall:.2f} s ({used:.2f} s CPU)")
            seconds = float(np.median(runs))
            if deposit is not None and deposit not in deposits:
                deposits[deposit] = _deposit_seconds(deposit, repeats)
                say(f"{command}: the deposit alone {deposits[deposit][0]:.2f} s "
                    f"({deposits[deposit][1]:.2f} s CPU)")
            records.append({
                "key": key, "command": command, "runs": [float(s) for s in runs],
                "seconds": seconds, "cpu_runs": [float(s) for s in cpu],
                "cpu_seconds": float(np.median(cpu)), "target": target,
                "ok": None if target is None else bool(seconds <= target),
                "deposit_seconds": None if deposit is None else deposits[deposit][0],
                "deposit_cpu_seconds": None if deposit is None else deposits[deposit][1],
            })
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return {"machine": machine_info(),
            "parameters": {"repeats": repeats, "load_average": list(os.getloadavg())},
            "commands": records}


def _run_command(argv, env, workdir):
    """``(wall, cpu)`` seconds of ``python argv`` in ``workdir``, start-up
    included; cpu is the child's user + system time (what a loaded machine
    inflates least)."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    completed = subprocess.run([sys.executable, *argv], env=env, cwd=workdir,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               check=False)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if completed.returncode != 0:
        tail = completed.stderr.strip().splitlines()[-3:]
        raise RuntimeError(f"{' '.join(argv)} failed with status {completed.returncode}: "
                           + " | ".join(tail))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return elapsed, cpu


def _deposit_seconds(deposit, repeats):
    """Median ``(wall, cpu)`` seconds of the deposit of a command in this
    process, after a small warm-up deposit of the same kind."""
    dim, width, periodic, n, radius = deposit
    container = PeriodicBox(width) if periodic else Box(width)
    Simulation(container, seed=1, dim=dim).deposit(100, Monodisperse(radius))
    seconds, cpu = [], []
    for _ in range(repeats):
        gc.collect()
        sim = Simulation(container, seed=1, dim=dim)
        start, start_cpu = time.perf_counter(), time.process_time()
        sim.deposit(n, Monodisperse(radius))
        seconds.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
        del sim
    return float(np.median(seconds)), float(np.median(cpu))


def format_command_table(result):
    """The result of :func:`run_command_benchmark` as a Markdown table."""
    load = result.get("parameters", {}).get("load_average")
    lines = [] if not load else [f"load average {load[0]:.1f} when started", ""]
    lines += ["| command | median s | runs s | median CPU s | the deposit alone s (CPU s) "
              "| target s | ok |", "|---|---|---|---|---|---|---|"]
    for record in result["commands"]:
        runs = ", ".join(f"{s:.2f}" for s in record["runs"])
        deposit = "" if record["deposit_seconds"] is None else \
            f"{record['deposit_seconds']:.2f} ({record['deposit_cpu_seconds']:.2f})"
        target = "" if record["target"] is None else f"{record['target']:g}"
        ok = "" if record["ok"] is None else ("yes" if record["ok"] else "NO")
        lines.append(f"| `{record['command']}` | {record['seconds']:.2f} | {runs} "
                     f"| {record['cpu_seconds']:.2f} | {deposit} | {target} | {ok} |")
    return "\n".join(lines)


# --- large runs on one machine (btr bench --large) ---------------------------

#: the large runs: (label, dim, default N, container width, sizes)
LARGE_RUNS = (
    ("2D box, equal radii", 2, 100_000_000, 1e5, "equal"),
    ("2D box, eq. (1) radii", 2, 100_000_000, 1e5, "eq1"),
    ("3D periodic box, equal radii", 3, 10_000_000, 200.0, "equal"),
)
#: the issue's bounds: seconds and peak resident bytes per particle
LARGE_TARGETS = {2: (600.0, 80.0), 3: (180.0, 150.0)}

_LARGE_CODE = """
import json, sys, time
import btr
dim, n, width, sizes, path = {dim}, {n}, {width}, {sizes!r}, {path!r}
container = btr.Box(width) if dim == 2 else btr.PeriodicBox(width, width)
law = btr.Monodisperse(1.0) if sizes == "equal" else btr.EqualMassPerRadius(0.5, 1.0)
start = time.perf_counter()
sim = btr.Simulation(container, seed={seed}, dim=dim)
sim.deposit(n, law)
deposited = time.perf_counter()
sim.packing.save(path)
print(json.dumps({{"deposit_seconds": deposited - start,
                  "save_seconds": time.perf_counter() - deposited}}))
"""

_CHECK_CODE = """
import json, time
import btr
from btr.validation import validate
start = time.perf_counter()
report = validate(btr.load({path!r}, mmap=True))
print(json.dumps({{"ok": report.ok, "check_seconds": time.perf_counter() - start}}))
"""


def _measured_subprocess(code):
    """Run ``python -c code``; its JSON output line, wall seconds and peak
    resident memory (bytes, of that process alone: ``os.wait4``)."""
    import json
    import threading

    start = time.perf_counter()
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    # wait4 gives the resource usage of this child only (RUSAGE_CHILDREN is
    # the largest of all children so far); the pipes are drained meanwhile
    out = {}
    readers = [threading.Thread(target=lambda key=key, stream=stream:
                                out.__setitem__(key, stream.read()))
               for key, stream in (("stdout", process.stdout), ("stderr", process.stderr))]
    for reader in readers:
        reader.start()
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    for reader in readers:
        reader.join()
    elapsed = time.perf_counter() - start
    if process.returncode != 0:
        tail = out["stderr"].strip().splitlines()[-5:]
        raise RuntimeError(f"large-run subprocess failed with status {process.returncode}: "
                           + " | ".join(tail))
    record = json.loads(out["stdout"].strip().splitlines()[-1])
    return record, elapsed, usage.ru_maxrss * 1024


def run_large_benchmark(n2=None, n3=None, seed=1, directory=None, check=True, log=None):
    """The large runs of one machine: :data:`LARGE_RUNS`, each in its own
    interpreter (deposit and save; then load memory-mapped and validate),
    with wall time and peak resident memory per particle.

    Args:
        n2, n3: particle counts of the 2D and 3D runs (default 1e8 and 1e7;
            0 skips that dimension).
        seed: random seed.
        directory: where the packing files go (default: a temporary
            directory, removed afterwards).
        check: also time ``validate`` on the written file.
        log: callable taking a progress line, or None.

    Returns:
        dict with ``runs`` (one record per run: label, dim, n, seconds,
        deposit and save seconds, peak bytes and bytes per particle, file
        bytes, check seconds and peak, the targets and whether they are
        met) and ``machine``.
    """
    say = log or (lambda line: None)
    counts = {2: LARGE_RUNS[0][2] if n2 is None else int(n2),
              3: LARGE_RUNS[2][2] if n3 is None else int(n3)}
    runs = []
    with tempfile.TemporaryDirectory(dir=directory) as scratch:
        for label, dim, _, width, sizes in LARGE_RUNS:
            n = counts[dim]
            if n <= 0:
                continue
            path = os.path.join(scratch, f"large{dim}d_{sizes}.npz")
            say(f"{label}: N = {n:.3g} ...")
            record, seconds, peak = _measured_subprocess(_LARGE_CODE.format(
                dim=dim, n=n, width=width, sizes=sizes, path=path, seed=int(seed)))
            max_seconds, max_bytes = LARGE_TARGETS[dim]
            entry = {"label": label, "dim": dim, "n": n, "width": width, "sizes": sizes,
                     "seconds": seconds, **record, "peak_bytes": peak,
                     "bytes_per_particle": peak / n, "file_bytes": os.path.getsize(path),
                     "target_seconds": max_seconds, "target_bytes_per_particle": max_bytes}
            entry["meets_target"] = seconds <= max_seconds and peak / n <= max_bytes
            say(f"  {seconds:.0f} s, {peak / n:.1f} bytes per particle")
            if check:
                result, check_seconds, check_peak = _measured_subprocess(
                    _CHECK_CODE.format(path=path))
                entry.update(valid=result["ok"], check_seconds=check_seconds,
                             check_bytes_per_particle=check_peak / n)
                say(f"  check: {check_seconds:.0f} s, {check_peak / n:.1f} bytes per "
                    f"particle, {'valid' if result['ok'] else 'INVALID'}")
            os.unlink(path)
            runs.append(entry)
    return {"runs": runs, "machine": machine_info()}


def format_large_table(result):
    """The large runs as a text table."""
    lines = [f"{'run':30s} {'N':>9s} {'time s':>8s} {'B/particle':>10s} "
             f"{'file GB':>8s} {'check s':>8s} {'check B/p':>9s}  target"]
    for run in result["runs"]:
        check = (f"{run['check_seconds']:8.0f} {run['check_bytes_per_particle']:9.1f}"
                 if "check_seconds" in run else f"{'-':>8s} {'-':>9s}")
        lines.append(
            f"{run['label']:30s} {run['n']:9.2g} {run['seconds']:8.0f} "
            f"{run['bytes_per_particle']:10.1f} {run['file_bytes'] / 1e9:8.2f} {check}  "
            f"{'met' if run['meets_target'] else 'MISSED'} (<= {run['target_seconds']:.0f} s, "
            f"<= {run['target_bytes_per_particle']:.0f} B)")
    return "\n".join(lines)

# -- parallel 2D deposition (btr bench --threads) ------------------------------------
#: the batch sizes of the parallel benchmark (None: adaptive)
THREAD_BATCHES = (None, 64, 256, 1024)


def _engine_inputs(kind, n, seed, width):
    """Container, radii and insertion abscissae of a 2D heap (``kind``
    "heap": eq. (1) radii from a point source) or box rain ("box": radius 1
    into a box ``width`` wide), drawn as :class:`~btr.engine.operations.Deposit` draws
    them."""
    from .sources import UniformRain

    rng = np.random.default_rng(seed)
    if kind == "heap":
        container, sizes, source = OpenFloor(), Eq1(*HEAP_RADII), PointSource(0.0)
    else:
        container, sizes, source = Box(width), Monodisperse(BOX_RADIUS), UniformRain()
    radii = sizes.sample_bodies(n, rng, 2).radii
    insert_x = np.array(source.sample(radii, container, rng, 2), dtype=np.float64)
    return container, radii, insert_x


def _engine_deposit(inputs, threads, batch, seed, strips=False, cpu=False):
    """One deposit straight on :class:`~btr.engine.engine2d.Engine2D`:
    ``threads`` 0 is the sequential kernel, else the speculated batches on
    that many lanes (with ``strips``, the deposit by strips on that many
    strips, :meth:`~btr.engine.engine2d.Engine2D.run_strips`). Returns
    (engine, seconds of the deposit), and the CPU seconds of the process
    during it with ``cpu``."""
    from .engine.engine2d import Engine2D

    container, radii, insert_x = inputs
    n = radii.shape[0]
    positions = np.zeros((n, 2))
    supports = np.full((n, 2), -1, dtype=np.int64)
    engine = Engine2D(container, positions, radii, supports, 0, float(radii.min()),
                      float(radii.max()), seed)
    x = insert_x.copy()
    gc.collect()
    start = time.perf_counter()
    start_cpu = time.process_time()
    if threads == 0:
        engine.run(x, 0, n, 10 ** 6)
    elif strips:
        engine.run_strips(x, 0, n, 10 ** 6, threads)
    else:
        engine.run_threads(x, 0, n, 10 ** 6, threads, batch=batch, tune=False, strips=False)
    seconds = time.perf_counter() - start
    if cpu:
        return engine, seconds, time.process_time() - start_cpu
    return engine, seconds


def strips_record(inputs, n, threads, repeats, seed, reference=None):
    """The deposit by strips against the sequential kernel, in one process:
    ``repeats`` rounds of the sequential kernel, one strip and ``threads``
    strips, alternating; medians of the wall and CPU seconds (the CPU
    seconds of the process: every thread's), the speedup (sequential over
    ``threads`` strips, wall clock), the fraction of particles committed
    alone at a barrier (boundary particles), the traces repeated after
    another strip's barrier, and whether every packing is the sequential
    one, bit for bit."""
    if reference is None:
        reference, _ = _engine_deposit(inputs, 0, None, seed)
    _engine_deposit(inputs, threads, None, seed, strips=True)  # compiled and warm
    wall = {0: [], 1: [], threads: []}
    cpu = {0: [], 1: [], threads: []}
    identical = True
    stats = None
    for _ in range(repeats):
        for lanes in (0, threads, 1):
            engine, seconds, cpu_seconds = _engine_deposit(inputs, lanes, None, seed,
                                                           strips=lanes > 0, cpu=True)
            wall[lanes].append(seconds)
            cpu[lanes].append(cpu_seconds)
            identical &= engine.positions.tobytes() == reference.positions.tobytes()
            identical &= engine.supports.tobytes() == reference.supports.tobytes()
            if lanes == threads:
                stats = engine.strips_stats
    median = {k: float(np.median(v)) for k, v in wall.items()}
    median_cpu = {k: float(np.median(v)) for k, v in cpu.items()}
    return {"kind": "box", "n": int(n), "batch": "strips", "threads": int(threads),
            "sequential_s": median[0], "one_strip_s": median[1],
            "parallel_s": median[threads], "sequential_cpu_s": median_cpu[0],
            "one_strip_cpu_s": median_cpu[1], "parallel_cpu_s": median_cpu[threads],
            "speedup": median[0] / median[threads],
            "cpu_ratio": median_cpu[threads] / median_cpu[0],
            "boundary_fraction": stats["boundary_fraction"],
            "retraced_fraction": stats["retraced"] / n, "identical": bool(identical),
            "runs": {str(k): [float(v) for v in wall[k]] for k in wall},
            "cpu_runs": {str(k): [float(v) for v in cpu[k]] for k in cpu}}


def format_strips_record(record):
    """One line of the parallel benchmark's table for the strips."""
    return (f"box N={record['n']} strips: sequential {record['sequential_s']:.3f} s "
            f"(CPU {record['sequential_cpu_s']:.3f} s), 1 strip {record['one_strip_s']:.3f} s "
            f"(CPU {record['one_strip_cpu_s']:.3f} s), {record['threads']} strips "
            f"{record['parallel_s']:.3f} s (CPU {record['parallel_cpu_s']:.3f} s), speedup "
            f"{record['speedup']:.2f}, boundary {100 * record['boundary_fraction']:.2f} %, "
            f"traced again {100 * record['retraced_fraction']:.2f} %"
            f"{'' if record['identical'] else ', NOT IDENTICAL'}")


def _fix_seconds(inputs, reference, seed):
    """The time to fix every particle of a finished packing again
    (:func:`~btr.backend.deposit2d.register_existing`: cells, coverage,
    surface columns): the serial part of the parallel deposit besides its
    conflict test."""
    from .engine.engine2d import Engine2D

    container, radii, _ = inputs
    n = radii.shape[0]
    start = time.perf_counter()
    Engine2D(container, reference.positions.copy(), radii, reference.supports.copy(), n,
             float(radii.min()), float(radii.max()), seed)
    return time.perf_counter() - start


def run_threads_benchmark(box_ns=(100_000, 1_000_000), heap_ns=(10_000, 100_000),
                          threads=2, batches=THREAD_BATCHES, repeats=3, box_width=1e4, seed=1,
                          log=None, strips=True):
    """Speed and conflict rate of the parallel 2D deposit, in one process.

    For each case (box rain of each ``box_ns``, heap of each ``heap_ns``)
    and batch size (None: adaptive), the runs alternate between the
    sequential kernel, the speculated path on one lane and on ``threads``
    lanes, ``repeats`` times; the medians give the speedup over the
    sequential kernel and the single-lane overhead. The fraction of
    recomputed paths does not depend on the machine. Every parallel packing
    is checked against the sequential one, bit for bit. With ``strips``,
    each box rain also times the deposit by strips first
    (:func:`strips_record`: a record with ``batch`` "strips").

    Returns:
        dict: ``machine``, ``parameters`` and ``runs``: one record per case
        and batch size (``kind``, ``n``, ``batch``, medians ``sequential_s``,
        ``one_lane_s``, ``parallel_s``, ``fix_s`` (:func:`_fix_seconds`), ``speedup``,
        ``one_lane_overhead``,
        ``conflict_rate``, ``sequential_fraction`` (particles deposited in
        sequential stretches), ``final_batch``, ``identical``).
    """
    say = log or (lambda line: None)
    runs = []
    cases = [("box", n) for n in box_ns] + [("heap", n) for n in heap_ns]
    for kind, n in cases:
        inputs = _engine_inputs(kind, n, seed, box_width)
        reference, _ = _engine_deposit(inputs, 0, None, seed)  # warm-up and reference
        _engine_deposit(inputs, 1, None, seed)
        _engine_deposit(inputs, threads, None, seed)
        if kind == "box" and strips:
            record = strips_record(inputs, n, threads, repeats, seed, reference)
            runs.append(record)
            say(format_strips_record(record))
        for batch in batches:
            times = {0: [], 1: [], threads: []}
            identical = True
            stats = None
            for _ in range(repeats):
                for lanes in (0, 1, threads):
                    engine, seconds = _engine_deposit(inputs, lanes, batch, seed)
                    times[lanes].append(seconds)
                    identical &= engine.positions.tobytes() == reference.positions.tobytes()
                    identical &= engine.supports.tobytes() == reference.supports.tobytes()
                    if lanes == threads:
                        stats = engine.parallel_stats
            sequential = float(np.median(times[0]))
            fix = _fix_seconds(inputs, reference, seed)
            one_lane = float(np.median(times[1]))
            parallel = float(np.median(times[threads]))
            record = {"kind": kind, "n": int(n), "batch": batch, "threads": int(threads),
                      "sequential_s": sequential, "fix_s": fix, "one_lane_s": one_lane,
                      "parallel_s": parallel, "speedup": sequential / parallel,
                      "one_lane_overhead": one_lane / sequential - 1.0,
                      "conflict_rate": stats["conflict_rate"],
                      "sequential_fraction": stats["sequential"] / n,
                      "final_batch": stats["batch"], "identical": bool(identical),
                      "runs": {str(k): [float(v) for v in times[k]] for k in times}}
            runs.append(record)
            say(format_threads_record(record))
    return {"machine": machine_info(),
            "parameters": {"box_ns": list(box_ns), "heap_ns": list(heap_ns),
                           "threads": threads, "batches": list(batches), "repeats": repeats,
                           "box_width": box_width, "seed": seed},
            "runs": runs}


def format_threads_record(record):
    """One line of the parallel benchmark's table."""
    if record["batch"] == "strips":
        return format_strips_record(record)
    batch = "adaptive" if record["batch"] is None else str(record["batch"])
    return (f"{record['kind']} N={record['n']} batch={batch}: sequential "
            f"{record['sequential_s']:.3f} s (fixing {record['fix_s']:.3f} s), 1 lane {record['one_lane_s']:.3f} s "
            f"({100 * record['one_lane_overhead']:+.0f} %), {record['threads']} threads "
            f"{record['parallel_s']:.3f} s, speedup {record['speedup']:.2f}, recomputed "
            f"{100 * record['conflict_rate']:.1f} %, sequential stretches "
            f"{100 * record['sequential_fraction']:.0f} %, final batch {record['final_batch']}"
            f"{'' if record['identical'] else ', NOT IDENTICAL'}")
