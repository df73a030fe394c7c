"""``btr powder``: the nano-powder's fragmentation cycles (paper, Sec. 5), and
``btr fractal``: the fractal dimension and fragment sizes of a powder packing."""
import json
import os
import sys

from ..errors import ConfigurationError
from ._common import add_checkpoint_options, check_writable, count_arg, positive_arg, seed_arg


def _print_table(table):
    print(f"{'cycle':>5s} {'<h>':>10s} {'phi':>7s} {'phi_bulk':>8s} {'fragments':>9s} "
          f"{'mean size':>9s} {'s':>6s}")
    for row in table:
        bulk = row["packing_fraction_bulk"]
        sizes = row["fragment_sizes"]
        total = sum(int(s) * c for s, c in sizes.items())
        mean = total / max(1, row["n_fragments"])
        print(f"{row['cycle']:5d} {row['mean_height']:10.4g} {row['packing_fraction']:7.4f} "
              f"{'-' if bulk is None else format(bulk, '8.4f'):>8s} {row['n_fragments']:9d} "
              f"{mean:9.3g} {row['seconds']:6.2f}")


def cmd_powder(args):
    """``btr powder``: deposit (or ``--onto FILE``: continue), run the
    cycles, write the packing and the table."""
    if args.cycles < 0:
        raise ConfigurationError(f"the cycle count must be >= 0, got {args.cycles}")
    powder = _continued(args) if args.onto else _new_powder(args)
    application = None
    if args.checkpoint:
        check_writable(args.checkpoint, avoid=(args.output, args.onto))
        options = {key: value for key, value in vars(args).items() if key != "func"}
        for key in ("output", "checkpoint", "onto"):
            if options[key]:
                options[key] = os.path.abspath(options[key])
        application = {"command": "powder", "options": options, "png": None}
    return _run_powder(args, powder, args.cycles, application)


#: the options --onto takes from the file, with the names of its config
_FROM_FILE = (("block", "block"), ("rmin", "rmin"), ("rmax", "rmax"),
              ("initial_cluster", "initial_cluster"), ("seed", "seed"))


def _continued(args):
    """The powder of ``--onto FILE``, its cycles continued (bit for bit as
    the run in one go): the particles, box and parameters are the file's."""
    from ..applications.powder import Powder
    from ..packing import load

    check_writable(args.output, avoid=(args.onto,))
    given = [name for name, value in (("-n", args.count), ("--width", args.width),
                                      ("--depth", args.depth)) if value is not None]
    if given:
        raise ConfigurationError(f"--onto continues the file's powder: do not give "
                                 f"{', '.join(given)}")
    powder = Powder.continued(load(args.onto))
    config = powder.config()
    differ = [f"--{option.replace('_', '-')}" for option, key in _FROM_FILE
              if getattr(args, option) != _DEFAULTS[option]
              and getattr(args, option) != config[key]]
    if args.dim != _DEFAULTS["dim"] and args.dim != config["dim"]:
        differ.append("--dim")
    if args.keep_orientation and config["rotate"]:
        differ.append("--keep-orientation")
    if differ:
        raise ConfigurationError(f"{', '.join(differ)} differ from {args.onto}'s powder "
                                 f"(--onto continues it with its own parameters)")
    return powder


def _new_powder(args):
    """The powder of the command's options (the initial deposit not made yet)."""
    from ..applications.powder import Powder

    if args.count is None or args.width is None:
        raise ConfigurationError("give -n and --width (or --onto FILE to continue a powder)")
    if args.initial_cluster < 1:
        raise ConfigurationError(
            f"the initial cluster size must be at least 1, got {args.initial_cluster}")
    if args.dim == 2 and args.depth is not None:
        raise ConfigurationError("--depth is for 3D boxes (--dim 3)")
    if args.rmin >= args.rmax:
        raise ConfigurationError(f"--rmin must be below --rmax, got {args.rmin:g}, {args.rmax:g}")
    if args.block * (args.rmin + args.rmax) < 2.0 * args.rmax:
        raise ConfigurationError(
            f"a block of {args.block:g} mean diameters is smaller than the largest particle")
    check_writable(args.output)
    return Powder(args.count, args.width, depth=args.depth, dim=args.dim,
                  sizes=(args.rmin, args.rmax), block=args.block,
                  initial_cluster=args.initial_cluster, rotate=not args.keep_orientation,
                  seed=args.seed)


def resume_powder(args, checkpoint, application, progress):
    """Finish the powder run of ``checkpoint`` (``btr resume``); the exit status."""
    from ..checkpoint import simulation_from

    powder = _continued(args) if args.onto else _new_powder(args)
    try:
        table = list(checkpoint.meta["powder"]["table"])
        done = int(table[-1]["cycle"]) if table else -1
    except (KeyError, TypeError, ValueError, IndexError) as error:
        raise ConfigurationError(f"the checkpoint's metadata is damaged ({error})") from None
    if not -1 <= done <= args.cycles:
        raise ConfigurationError("the checkpoint's cycle count is damaged")
    # the run as the killed process had it: its operations, its table
    powder.simulation = simulation_from(checkpoint)
    powder.table = table
    powder._cycles_done = done
    return _run_powder(args, powder, args.cycles - max(done, 0), application)


def _run_powder(args, powder, cycles, application):
    """Run ``cycles`` cycles (and the initial deposit if not done), with
    checkpoints after the deposit and each cycle; write and report."""
    observer = None
    if application is not None:
        import time

        from ..checkpoint import write

        last = [time.monotonic()]

        def observer(record, packing):
            if time.monotonic() - last[0] < args.checkpoint_every:
                return
            write(args.checkpoint, powder.simulation, application=application,
                  extra_meta={"powder": {"config": powder.config(),
                                         "table": list(powder.table)}})
            last[0] = time.monotonic()

    show = not args.quiet and not args.json
    # the command stops on a failed cycle (a checkpoint holds the last
    # finished one): no copy of the old packing is kept to restore it
    # (memory: about 50 bytes a particle through every drop)
    powder.run(cycles, progress=show and (sys.stderr.isatty() or args.progress),
               observer=observer, restore=False)
    powder.packing.save(args.output)
    if args.checkpoint:
        from ..checkpoint import remove

        remove(args.checkpoint)  # the run is done: nothing to resume
    if args.json:
        print(json.dumps({"output": args.output, "config": powder.config(),
                          "table": powder.table}, indent=2))
    elif not args.quiet:
        _print_table(powder.table)
        print(f"wrote {args.output}")
    return 0


#: ``btr fractal``: where the fit starts by default (mean diameters). Below
#: about 4 diameters box counting still sees the grains (its local slope
#: rises from 1.5 at 2 diameters to 1.7 at 6), while the pair correlation is
#: flat from 4 on; from 4 diameters to half the block the two agree within
#: 0.03 (README, the powder's validation table)
FIT_FROM_DIAMETERS = 4.0
#: the end of the fit when the file does not say its block side (diameters)
FIT_TO_DIAMETERS = 10.0


def fit_range_diameters(packing, rmin=None, rmax=None):
    """The fractal fit range of ``btr fractal`` in mean diameters: the
    given ends, else from :data:`FIT_FROM_DIAMETERS` to half the block side
    of the powder run that made the file (the fragments are fractal up to
    their size), or to :data:`FIT_TO_DIAMETERS` if the file has no powder
    record; a start beyond half the end is moved to half the end."""
    if rmax is None:
        config = packing.meta.get("powder", {}).get("config", {})
        block = config.get("block") if isinstance(config, dict) else None
        rmax = 0.5 * float(block) if isinstance(block, (int, float)) and block > 0 \
            else FIT_TO_DIAMETERS
    if rmin is None:
        rmin = min(FIT_FROM_DIAMETERS, 0.5 * rmax)
    if rmin >= rmax:
        raise ConfigurationError(f"the fit range must start below its end: --rmin {rmin:g} "
                                 f"--rmax {rmax:g} (mean diameters)")
    return float(rmin), float(rmax)


def cmd_fractal(args):
    """``btr fractal``: fractal dimension (two ways) and fragment sizes."""
    from ..analysis.fractal import BoxCountingDimension, CorrelationDimension, FragmentSizes
    from ..analysis.windows import bulk_window
    from ..packing import load

    packing = load(args.file)
    if packing.n_bodies == packing.n:
        raise ConfigurationError(
            f"{args.file} has no clusters (every particle is its own body): not a powder "
            f"packing")
    diameter = 2.0 * float(packing.radii.mean())
    window = bulk_window(packing, args.margin)
    if window is None:
        raise ConfigurationError(f"{args.file} is too small to have a bulk window")
    rmin_diameters, rmax_diameters = fit_range_diameters(packing, args.rmin, args.rmax)
    rmin = rmin_diameters * diameter
    rmax = rmax_diameters * diameter
    correlation = CorrelationDimension(rmin, rmax, window=window).compute(packing)
    boxes = BoxCountingDimension(rmin, rmax, window=window).compute(packing)
    fragments = FragmentSizes(smin=args.smin).compute(packing)
    result = {"file": args.file, "window": list(window), "fit_range": [rmin, rmax],
              "correlation_dimension": correlation.dimension,
              "box_counting_dimension": boxes.dimension,
              "fragments": fragments.n_fragments, "mean_fragment_size": fragments.mean,
              "fragment_exponent": fragments.exponent,
              "fragment_exponent_error": fragments.exponent_error}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for key, value in result.items():
            print(f"{key:26s} {value}")
    return 0


#: the defaults of the options --onto takes from the file
_DEFAULTS = {"dim": 2, "rmin": 0.9, "rmax": 1.1, "block": 50.0, "initial_cluster": 3,
             "seed": 1}


def add_parsers(sub):
    """The ``powder`` and ``fractal`` commands."""
    powder = sub.add_parser(
        "powder", help="the nano-powder: cut into blocks and sediment again, cycle after "
                       "cycle (paper Sec. 5)")
    powder.add_argument("-n", "--count", type=count_arg, default=None,
                        help="number of particles (required unless --onto)")
    powder.add_argument("--width", type=positive_arg, default=None,
                        help="distance between the walls (required unless --onto)")
    powder.add_argument("--depth", type=positive_arg, default=None,
                        help="3D: depth of the box (default: the width)")
    powder.add_argument("--dim", type=int, choices=(2, 3), default=2)
    powder.add_argument("--rmin", type=positive_arg, default=0.9, help="smallest radius (0.9)")
    powder.add_argument("--rmax", type=positive_arg, default=1.1, help="largest radius (1.1)")
    powder.add_argument("--block", type=positive_arg, default=50.0,
                        help="side of the blocks in mean diameters (default 50)")
    powder.add_argument("--cycles", type=int, default=18, help="number of cycles (18)")
    powder.add_argument("--initial-cluster", type=int, default=3,
                        help="particles per initial cluster, straight chains (default 3; "
                             "1: single particles)")
    powder.add_argument("--keep-orientation", action="store_true",
                        help="drop the fragments without rotating them")
    powder.add_argument("--seed", type=seed_arg, default=1, help="random seed (default 1)")
    powder.add_argument("-o", "--output", default="powder.npz",
                        help="packing file to write (default powder.npz)")
    powder.add_argument("--json", action="store_true",
                        help="print the configuration and the per-cycle table as JSON")
    powder.add_argument("--onto", default=None, metavar="FILE",
                        help="continue the cycles of the powder in FILE (a btr powder output), "
                             "bit for bit as the run in one go")
    powder.add_argument("--progress", action="store_true",
                        help="a progress bar even when standard error is not a terminal")
    powder.add_argument("-q", "--quiet", action="store_true", help="no progress bar or table")
    add_checkpoint_options(powder)
    powder.set_defaults(func=cmd_powder)

    fractal = sub.add_parser(
        "fractal", help="fractal dimension (pair correlation, box counting) and fragment "
                        "sizes of a powder packing")
    fractal.add_argument("file", help="a packing with clusters (from btr powder)")
    fractal.add_argument("--rmin", type=positive_arg, default=None,
                         help="fit from this distance, in mean diameters (default 4, or half "
                              "of --rmax if that is less)")
    fractal.add_argument("--rmax", type=positive_arg, default=None,
                         help="fit up to this distance, in mean diameters (default: half the "
                              "block side of the powder run that made the file, else 10)")
    fractal.add_argument("--smin", type=count_arg, default=2,
                         help="smallest fragment size in the power-law fit (default 2)")
    fractal.add_argument("--margin", type=positive_arg, default=5.0,
                         help="bulk margin in largest diameters (default 5)")
    fractal.add_argument("--json", action="store_true", help="print JSON")
    fractal.set_defaults(func=cmd_fractal)
