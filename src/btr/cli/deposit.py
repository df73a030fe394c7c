"""``btr heap`` and ``btr box``: deposit particles and write the packing
(and a picture of it)."""
import os
import sys
import warnings

from ..errors import ConfigurationError
from ._common import (add_checkpoint_options, check_writable, count_arg, positive_arg,
                      real_arg, real_list_arg, seed_arg)


def _add_size_options(parser, default_help):
    """Add the particle size options to ``parser``."""
    group = parser.add_argument_group("particle sizes", default_help)
    group.add_argument("--radius", type=positive_arg, help="one radius for all particles")
    group.add_argument("--rmin", type=positive_arg, help="smallest radius (equal mass per radius, or --uniform)")
    group.add_argument("--rmax", type=positive_arg, help="largest radius (equal mass per radius, or --uniform)")
    group.add_argument("--uniform", action="store_true",
                       help="radii uniform in [rmin, rmax] instead of equal mass per radius "
                            "interval (2D: the paper's eq. (1); 3D: number density ~ R^-3)")
    group.add_argument("--radii", type=real_list_arg, help="comma-separated radii, e.g. 0.5,1.0")
    group.add_argument("--fractions", type=real_list_arg,
                       help="number fractions of --radii (default: equal)")
    group.add_argument("--clump", default=None, metavar="FILE",
                       help="deposit rigid clumps of the shape in FILE (one line per "
                            "particle: x y r, or x y z r with --dim 3; -n counts clumps)")
    group.add_argument("--no-rotate", action="store_true",
                       help="keep the clump file's orientation (default: each clump "
                            "enters with a uniform random rotation)")


def _sizes(args, default):
    """The size distribution the options ask for, else ``default``."""
    from ..sizes import Discrete, EqualMassPerRadius, Monodisperse, Uniform

    chosen = [name for name in ("radius", "radii") if getattr(args, name) is not None]
    interval = args.rmin is not None or args.rmax is not None
    if args.clump is not None:
        if chosen or interval or args.fractions is not None or args.uniform:
            raise ConfigurationError("--clump takes the radii from its file: give no "
                                     "other size option")

        def clumps(dim):
            from ..clumps import Clump, Clumps

            return Clumps(Clump.from_file(args.clump, dim), rotate=not args.no_rotate)

        return clumps
    if args.no_rotate:
        raise ConfigurationError("--no-rotate needs --clump")
    if len(chosen) + interval > 1:
        raise ConfigurationError("give only one of --radius, --radii, or --rmin/--rmax")
    if args.fractions is not None and args.radii is None:
        raise ConfigurationError("--fractions needs --radii")
    if args.uniform and not interval:
        raise ConfigurationError("--uniform needs --rmin and --rmax")
    if args.radius is not None:
        return Monodisperse(args.radius)
    if args.radii is not None:
        return Discrete(args.radii, args.fractions)
    if interval:
        if args.rmin is None or args.rmax is None:
            raise ConfigurationError("give both --rmin and --rmax")
        return (Uniform if args.uniform else EqualMassPerRadius)(args.rmin, args.rmax)
    return default


def _add_run_options(parser, default_output):
    """Add the options of every deposition to ``parser``."""
    parser.add_argument("-n", "--count", type=count_arg, default=None,
                        help="number of particles (default 100000)")
    parser.add_argument("--seed", type=seed_arg, default=1, help="random seed (default 1)")
    parser.add_argument("-o", "--output", default=default_output,
                        help=f"packing file to write (default {default_output})")
    parser.add_argument("--png", default=None,
                        help="also write a picture here (default: next to the output, .png)")
    parser.add_argument("--no-png", action="store_true", help="do not write a picture")
    parser.add_argument("--onto", default=None, metavar="FILE",
                        help="deposit onto the packing in FILE (same container)")
    parser.add_argument("--max-events", type=count_arg, default=None,
                        help="bound on the falls and rolls of one particle")
    parser.add_argument("--dim", type=int, choices=(2, 3), default=None,
                        help="2 (disks, default) or 3 (spheres); with --onto: the file's")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    add_checkpoint_options(parser)
    parser.add_argument("--threads", type=count_arg, default=None, metavar="N",
                        help="threads of a 2D deposit (the same packing for any N; default "
                             "BTR_THREADS, else 1)")


def _run_deposition(args, container, sizes, source):
    """Deposit, save the packing and its picture (all or nothing); exit status."""
    from ..engine.operations import Deposit
    from ..engine.simulation import DEFAULT_MAX_EVENTS, ApollonianWarning, Simulation
    from ..packing import load

    n = 100_000 if args.count is None else args.count
    check_writable(args.output, avoid=(args.onto,))
    png = None if args.no_png else (args.png or os.path.splitext(args.output)[0] + ".png")
    if png:
        check_writable(png, picture=True, avoid=(args.output, args.onto))
    base = load(args.onto) if args.onto else None
    dim = args.dim
    if base is not None:
        if dim is not None and dim != base.dim:
            raise ConfigurationError(f"{args.onto} is a {base.dim}D packing, not {dim}D")
        dim = base.dim
    dim = dim or 2
    if dim == 2 and getattr(args, "depth", None) is not None:
        raise ConfigurationError("--depth is for 3D boxes (--dim 3)")
    if dim == 2 and args.source_y is not None:
        raise ConfigurationError("--source-y is for 3D deposits (--dim 3)")
    if callable(sizes):  # clumps: the file is read for the dimension of the run
        sizes = sizes(dim)
    container = container.for_dim(dim)
    if base is not None and base.container.for_dim(dim) != container:
        raise ConfigurationError(
            f"{args.onto} was made in {base.container!r}, not {container!r}")
    chunks = None
    if args.checkpoint:
        from ..checkpoint import Chunks

        check_writable(args.checkpoint, avoid=(args.output, png, args.onto))
        chunks = Chunks(args.checkpoint, args.checkpoint_every,
                        application=checkpoint_application(args, png))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ApollonianWarning)
        sim = Simulation(container, seed=args.seed, packing=base, dim=dim)
        sim.apply(Deposit(n, sizes, source, max_events=DEFAULT_MAX_EVENTS
                          if args.max_events is None else args.max_events,
                          progress=not args.quiet and sys.stderr.isatty(), chunks=chunks,
                          threads=args.threads))
    for warning in caught:  # one line each, not a Python warning dump
        print(f"btr: note: {warning.message}", file=sys.stderr)
    from ..clumps import Clumps

    return finish_deposition(args, sim.packing, png, n,
                             "clumps" if isinstance(sizes, Clumps) else "particles")


def checkpoint_application(args, png):
    """The ``application`` entry of a checkpoint of this command: its
    options (paths made absolute, so that ``btr resume`` may run elsewhere)."""
    options = {key: value for key, value in vars(args).items() if key != "func"}
    for key in ("output", "onto", "clump", "checkpoint"):
        if options.get(key):
            options[key] = os.path.abspath(options[key])
    return {"command": args.command, "options": options,
            "png": png and os.path.abspath(png)}


def finish_deposition(args, packing, png, n, what):
    """Write the packing of a finished deposition and its picture (all or
    nothing), remove its checkpoint, report; the exit status."""
    packing.save(args.output)
    if png:
        from ..pictures import render

        try:
            render(packing, png)   # radius colours in 2D, heights in 3D
        except BaseException:
            os.unlink(args.output)  # all or nothing
            raise
    if args.checkpoint:
        from ..checkpoint import remove

        remove(args.checkpoint)  # the run is done: nothing to resume
    if not args.quiet:
        written = args.output + (f" and {png}" if png else "")
        print(f"deposited {n} {what} ({packing.n} in all): wrote {written}")
    return 0


def cmd_heap(args):
    """``btr heap``: a heap from a point source on an open floor."""
    from ..containers import OpenFloor
    from ..sizes import EqualMassPerRadius
    from ..sources import PointSource

    sizes = _sizes(args, EqualMassPerRadius(0.5, 1.0))
    return _run_deposition(args, OpenFloor(), sizes,
                           PointSource(args.source_x, args.source_y or 0.0))


def cmd_box(args):
    """``btr box``: rain (or a point source) into a box or periodic box."""
    from ..containers import Box, PeriodicBox
    from ..sizes import Monodisperse
    from ..sources import PointSource, UniformRain

    width = args.width
    depth = args.depth
    dim = args.dim
    if args.onto:
        from ..packing import load

        existing = load(args.onto)
        dim = existing.dim
        # the file's box: its lateral extent (none for an open floor, which
        # the container check of the deposition then refuses)
        extent = existing.container.for_dim(dim).lateral_extent(dim)
        if width is None and extent is not None:
            width = extent[0][1] - extent[0][0]
            if depth is None and dim == 3:
                depth = extent[1][1] - extent[1][0]
    if width is None:
        raise ConfigurationError("--width is required")
    container = PeriodicBox(width, depth) if args.periodic else Box(width, depth)
    sizes = _sizes(args, Monodisperse(1.0))
    if args.source_x is not None or args.source_y is not None:
        middle = 0.5 * (depth if depth is not None else width) if dim == 3 else 0.0
        source = PointSource(0.5 * width if args.source_x is None else args.source_x,
                             middle if args.source_y is None else args.source_y)
    else:
        source = UniformRain()
    return _run_deposition(args, container, sizes, source)


def add_parsers(sub):
    """The ``heap`` and ``box`` commands."""
    heap = sub.add_parser("heap", help="a heap poured from a point source on an open floor",
                          description="A 2D heap poured from a point source on an open floor.")
    _add_run_options(heap, "heap.npz")
    heap.add_argument("--source-x", type=real_arg, default=0.0, help="abscissa of the source")
    heap.add_argument("--source-y", type=real_arg, default=None, help="y of the source (3D)")
    _add_size_options(heap, "default: equal mass per radius interval in [0.5, 1] (2D: "
                            "the paper's eq. (1); 3D: number density ~ R^-3)")
    heap.set_defaults(func=cmd_heap)

    box = sub.add_parser("box", help="rain into a box with walls (or periodic)",
                         description="Particles rained into a box with walls at 0 and width, "
                                     "or periodic with --periodic.")
    _add_run_options(box, "box.npz")
    box.add_argument("--width", type=positive_arg, help="box width (required unless --onto)")
    box.add_argument("--depth", type=positive_arg, default=None,
                     help="3D: distance between the y walls (default: the width)")
    box.add_argument("--periodic", action="store_true",
                     help="periodic in x (and y in 3D) instead of walls")
    box.add_argument("--source-x", type=real_arg, default=None,
                     help="pour from a point source at this x instead of uniform rain")
    box.add_argument("--source-y", type=real_arg, default=None,
                     help="3D: y of the point source (default: the middle)")
    _add_size_options(box, "default: radius 1")
    box.set_defaults(func=cmd_box)
