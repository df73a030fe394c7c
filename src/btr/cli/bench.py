"""``btr bench``: CPU time against N (the paper's Fig. 15)."""
import json
import sys

from ..errors import ConfigurationError
from ._common import check_writable, count_arg, positive_arg, seed_arg


def cmd_bench(args):
    """``btr bench``: measure and print (and plot) the CPU times."""
    from .. import bench

    def log(line):  # progress goes to stderr, so that --json output stays clean
        print(line, file=sys.stderr, flush=True)

    if args.flowed is not None and args.drum is None:
        raise ConfigurationError("--flowed is an option of --drum")
    if args.blocks is not None and args.powder is None:
        raise ConfigurationError("--blocks is an option of --powder")
    if args.commands:
        return _command_bench(args, bench, log)
    if args.large is not None:
        return _large_bench(args, bench, log)
    if args.drum is not None or args.powder is not None:
        return _application_bench(args, bench, log)
    if args.threads is not None:
        return _threads_bench(args, bench, log)
    if args.png:
        check_writable(args.png, picture=True)
    result = bench.run_benchmark(max_n=args.max_n, min_n=args.min_n, repeats=args.repeats,
                                 box_n=args.box_n, box_width=args.box_width, seed=args.seed,
                                 measure_compile=not args.no_compile, log=log, dim=args.dim)
    if args.png:
        bench.write_plot(result, args.png)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(bench.format_table(result))
    return 0


def _command_bench(args, bench, log):
    """``btr bench --commands``: the whole commands, as the user waits for them."""
    result = bench.run_command_benchmark(repeats=args.repeats, log=log)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(bench.format_command_table(result))
    return 0


def _application_bench(args, bench, log):
    """``btr bench --drum N`` / ``--powder N``: the applications' timings."""
    results = {}
    if args.drum is not None:
        results["drum"] = bench.run_drum_benchmark(args.drum or None, dim=args.dim,
                                                   seed=args.seed, log=log,
                                                   flowed=(bench.DRUM_FLOWED_STEPS
                                                           if args.flowed is None
                                                           else args.flowed))
    if args.powder is not None:
        systems = [bench.powder_system(n, args.dim) for n in args.powder] or None
        results["powder"] = bench.run_powder_benchmark(
            systems=systems, blocks=args.blocks or bench.POWDER_BLOCKS, seed=args.seed,
            log=log, dim=args.dim)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for record in results.get("drum", {}).get("runs", []):
            print(bench.format_drum_record(record, args.dim))
        for record in results.get("powder", {}).get("runs", []):
            print(f"powder {record['dim']}D N={record['n']} L={record['width']:g} "
                  f"l={record['block']:g}: "
                  f"cycle {record['median_cycle_seconds']:.2f} s "
                  f"({record['us_per_particle_cycle']:.2f} us per particle)")
    return 0


def _large_bench(args, bench, log):
    """``btr bench --large [N2D [N3D]]``: the large runs, each in its own
    interpreter, with wall time and peak memory per particle."""
    sizes = list(args.large) + [None] * (2 - len(args.large))
    if len(args.large) > 2:
        from ..errors import ConfigurationError

        raise ConfigurationError("--large takes at most two counts: 2D and 3D")
    result = bench.run_large_benchmark(sizes[0], sizes[1], seed=args.seed, log=log)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(bench.format_large_table(result))
    return 0


def _threads_bench(args, bench, log):
    """``btr bench --threads N``: the parallel 2D deposit against the sequential one."""
    if args.dim != 2:
        raise ConfigurationError("--threads is for 2D deposits")
    result = bench.run_threads_benchmark(
        box_ns=(args.box_n,) if args.box_n else (),
        heap_ns=(10_000, 100_000) if args.heap_n is None else args.heap_n,
        threads=args.threads, repeats=args.repeats, box_width=args.box_width or 1e4,
        seed=args.seed, log=log)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for record in result["runs"]:
            print(bench.format_threads_record(record))
    return 0


def add_parsers(sub):
    """The ``bench`` command."""
    bench = sub.add_parser("bench", help="CPU time against N (the paper's Fig. 15)")
    bench.add_argument("--max-n", type=count_arg, default=1_000_000,
                       help="largest heap (default 1e6)")
    bench.add_argument("--min-n", type=count_arg, default=1_000, help="smallest heap")
    bench.add_argument("--repeats", type=count_arg, default=3, help="runs per size (median)")
    bench.add_argument("--box-n", type=count_arg, default=1_000_000,
                       help="particles rained into the box (0: skip)")
    bench.add_argument("--box-width", type=positive_arg, default=None,
                       help="2D: box width (default 1e4); 3D: periodic box width in "
                            "diameters (default 100)")
    bench.add_argument("--dim", type=int, choices=(2, 3), default=2,
                       help="2D heaps and box (default), or 3D heaps, periodic box and the "
                            "reference case of 1e5 spheres in a box 50 wide")
    bench.add_argument("--seed", type=seed_arg, default=1)
    bench.add_argument("--png", default="bench.png", help="log-log plot (default bench.png)")
    bench.add_argument("--no-compile", action="store_true",
                       help="skip the cold-start compile measurement")
    bench.add_argument("--json", action="store_true", help="print the measurements as JSON")
    bench.add_argument("--drum", type=count_arg, nargs="*", default=None, metavar="N",
                       help="time the rotating drum instead (fill and steps; default sizes "
                            "1e4 and 1e5 in 2D, 1e4 in 3D)")
    bench.add_argument("--flowed", type=count_arg, default=None, metavar="K",
                       help="with --drum: time the steps again after K steps, once the bed "
                            "flows (default 50; 0: only the steps after the fill)")
    bench.add_argument("--powder", type=count_arg, nargs="*", default=None, metavar="N",
                       help="time the powder's cycles instead (2D: a box 2.6 sqrt(N) wide, "
                            "default N = 6000 and 24000; with --dim 3: a box sqrt(N / 6.25) "
                            "wide, default N = 2e4 and 1e5; blocks of --blocks diameters)")
    bench.add_argument("--blocks", type=positive_arg, nargs="+", default=None, metavar="L",
                       help="with --powder: block sides in mean diameters (default 5 10)")
    bench.add_argument("--commands", action="store_true",
                       help="time whole commands instead (btr box 3D and 2D, btr --help, "
                            "import btr) in fresh interpreters, median of --repeats, beside "
                            "the deposit alone")
    bench.add_argument("--large", type=count_arg, nargs="*", default=None, metavar="N",
                       help="the large runs instead, each in its own process: a 2D box "
                            "1e5 wide (equal and eq. (1) radii) and a 3D periodic box 200 "
                            "wide (default N = 1e8 in 2D, 1e7 in 3D; 0 skips one); wall "
                            "time, peak memory per particle, btr check of the file")
    bench.add_argument("--threads", type=count_arg, default=None, metavar="N",
                       help="time the parallel 2D deposit on N threads instead, against "
                            "the sequential kernel and one lane (box rain of --box-n, "
                            "heaps of --heap-n; speedup and recomputed paths)")
    bench.add_argument("--heap-n", type=count_arg, nargs="*", default=None, metavar="N",
                       help="with --threads: the heaps (default 10000 100000)")
    bench.set_defaults(func=cmd_bench)
