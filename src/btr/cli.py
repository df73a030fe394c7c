"""The ``btr`` command line. Every command has ``--help``; errors are one
line on standard error with a non-zero exit status."""
import argparse
import json
import math
import os
import sys
import warnings

from . import __version__
from ._atomic import atomic_open
from .errors import BTRError, ConfigurationError

EXIT_INVALID = 1  # btr check: the packing is not valid
EXIT_ERROR = 2    # bad input, unreadable file, failed run


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump)."""

    def error(self, message):
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message}\n")


def _count(text):
    """A particle count: a whole number, '1e5' allowed."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value < 0 or not value.is_integer():
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}")
    return int(value)


def _real(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _positive(text):
    value = _real(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


def _non_negative(text):
    value = _real(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def _real_list(text):
    try:
        return [_real(part) for part in text.split(",") if part.strip()]
    except argparse.ArgumentTypeError as error:
        raise argparse.ArgumentTypeError(f"{error} in list {text!r}") from None


def _window(text):
    values = _real_list(text)
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f"a window is x0,x1,y0,y1, got {text!r}")
    return tuple(values)


def _seed(text):
    value = _count(text)
    return value


def _add_size_options(parser, default_help):
    group = parser.add_argument_group("particle sizes", default_help)
    group.add_argument("--radius", type=_positive, help="one radius for all particles")
    group.add_argument("--rmin", type=_positive, help="smallest radius (eq. (1) or --uniform)")
    group.add_argument("--rmax", type=_positive, help="largest radius (eq. (1) or --uniform)")
    group.add_argument("--uniform", action="store_true",
                       help="radii uniform in [rmin, rmax] instead of the paper's eq. (1)")
    group.add_argument("--radii", type=_real_list, help="comma-separated radii, e.g. 0.5,1.0")
    group.add_argument("--fractions", type=_real_list,
                       help="number fractions of --radii (default: equal)")


def _sizes(args, default):
    from .sizes import Discrete, EqualMassPerRadius, Monodisperse, Uniform

    chosen = [name for name in ("radius", "radii") if getattr(args, name) is not None]
    interval = args.rmin is not None or args.rmax is not None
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


PICTURE_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "tif", "tiff", "eps", "ps", "webp")


def _check_writable(path, picture=False, avoid=()):
    """Refuse an output path before any work is done: empty, a directory, in a
    missing or read-only directory, an unknown picture format, or the same
    file as one of ``avoid`` (an input, or another output of the command)."""
    if not path:
        raise ConfigurationError("an output path must not be empty")
    if os.path.isdir(path):
        raise ConfigurationError(f"cannot write {path}: it is a directory")
    for other in avoid:
        if other and os.path.abspath(other) == os.path.abspath(path) or (
                other and os.path.exists(other) and os.path.exists(path)
                and os.path.samefile(other, path)):
            raise ConfigurationError(
                f"{path} is also the input or another output of this command")
    if picture:
        extension = os.path.splitext(path)[1].lstrip(".").lower()
        if extension not in PICTURE_FORMATS:
            raise ConfigurationError(
                f"cannot write a picture as {path!r}: use one of "
                f"{', '.join('.' + f for f in PICTURE_FORMATS)}")
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise ConfigurationError(f"cannot write {path}: directory {directory} does not exist")
    if not os.access(directory, os.W_OK):
        raise ConfigurationError(f"cannot write {path}: directory {directory} is not writable")


def _add_run_options(parser, default_output):
    parser.add_argument("-n", "--count", type=_count, default=None,
                        help="number of particles (default 100000)")
    parser.add_argument("--seed", type=_seed, default=1, help="random seed (default 1)")
    parser.add_argument("-o", "--output", default=default_output,
                        help=f"packing file to write (default {default_output})")
    parser.add_argument("--png", default=None,
                        help="also write a picture here (default: next to the output, .png)")
    parser.add_argument("--no-png", action="store_true", help="do not write a picture")
    parser.add_argument("--onto", default=None, metavar="FILE",
                        help="deposit onto the packing in FILE (same container)")
    parser.add_argument("--max-events", type=_count, default=None,
                        help="bound on the falls and rolls of one particle")
    parser.add_argument("--dim", type=int, choices=(2, 3), default=None,
                        help="2 (disks, default) or 3 (spheres); with --onto: the file's")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")


def _run_deposition(args, container, sizes, source):
    from .engine.simulation import DEFAULT_MAX_EVENTS, ApollonianWarning, Simulation
    from .packing import load

    n = 100_000 if args.count is None else args.count
    _check_writable(args.output, avoid=(args.onto,))
    png = None if args.no_png else (args.png or os.path.splitext(args.output)[0] + ".png")
    if png:
        _check_writable(png, picture=True, avoid=(args.output, args.onto))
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
    container = container.for_dim(dim)
    if base is not None and base.container.for_dim(dim) != container:
        raise ConfigurationError(
            f"{args.onto} was made in {base.container!r}, not {container!r}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ApollonianWarning)
        sim = Simulation(container, seed=args.seed, packing=base, dim=dim)
        sim.deposit(n, sizes, source, progress=not args.quiet and sys.stderr.isatty(),
                    max_events=DEFAULT_MAX_EVENTS if args.max_events is None
                    else args.max_events)
    for warning in caught:  # one line each, not a Python warning dump
        print(f"btr: note: {warning.message}", file=sys.stderr)
    packing = sim.packing
    packing.save(args.output)
    if png:
        from .pictures import render, render3d

        try:
            if dim == 3:
                render3d(packing, png, color_by="height")
            else:
                render(packing, png, color_by="radius")
        except BaseException:
            os.unlink(args.output)  # all or nothing
            raise
    if not args.quiet:
        written = args.output + (f" and {png}" if png else "")
        print(f"deposited {n} particles ({packing.n} in all): wrote {written}")
    return 0


def cmd_heap(args):
    from .containers import OpenFloor
    from .sizes import EqualMassPerRadius
    from .sources import PointSource

    sizes = _sizes(args, EqualMassPerRadius(0.5, 1.0))
    return _run_deposition(args, OpenFloor(), sizes,
                           PointSource(args.source_x, args.source_y or 0.0))


def cmd_box(args):
    from .containers import Box, PeriodicBox
    from .sizes import Monodisperse
    from .sources import PointSource, UniformRain

    width = args.width
    depth = args.depth
    dim = args.dim
    if args.onto:
        from .packing import load

        existing = load(args.onto)
        dim = existing.dim
        if width is None:
            width = existing.container.width
            depth = existing.container.depth if depth is None else depth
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


def cmd_check(args):
    from .packing import load
    from .validation import validate

    report = validate(load(args.file), tol=args.tol)
    if args.json:
        print(report.to_json())
    else:
        print("\n".join(report.lines()))
    return 0 if report.ok else EXIT_INVALID


def _margin(value):
    """The bulk margin of ``--margin`` (None: the analyses' default)."""
    from .analysis.report import BULK_MARGIN_DIAMETERS

    return BULK_MARGIN_DIAMETERS if value is None else value


def _info(packing, margin_diameters=None):
    import numpy as np

    from .analysis import bulk_summary

    margin_diameters = _margin(margin_diameters)

    radii = packing.radii
    distinct = np.unique(radii)
    out = {
        "n": packing.n,
        "dim": packing.dim,
        "container": packing.container.to_dict(),
        "seed": packing.meta.get("seed"),
        "radius_min": float(radii.min()) if packing.n else None,
        "radius_max": float(radii.max()) if packing.n else None,
        "radius_classes": int(distinct.size) if distinct.size <= 8 else None,
    }
    if packing.n:
        lo = packing.positions - radii[:, None]
        hi = packing.positions + radii[:, None]
        out["extent"] = {"x": [float(lo[:, 0].min()), float(hi[:, 0].max())]}
        if packing.dim == 3:
            out["extent"]["y"] = [float(lo[:, 1].min()), float(hi[:, 1].max())]
        out["extent"]["height"] = float(hi[:, -1].max())
        surface = int(packing.surface.sum())
        # a 3D file written before its surface flags were computed has none
        # (a packing always has a touchable particle)
        out["surface_particles"] = surface if surface or packing.dim == 2 else None
        out["bulk_margin_diameters"] = float(margin_diameters)
        out.update(bulk_summary(packing, margin_diameters))
    return out


def cmd_info(args):
    from .packing import load

    info = _info(load(args.file), args.margin)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    _print_fields(info)
    return 0


def _print_fields(fields):
    """One aligned ``key value`` line per entry (floats to six digits)."""
    for key, value in fields.items():
        if isinstance(value, float):
            value = f"{value:.6g}"
        print(f"{key:26s} {value}")


def cmd_analyze(args):
    from .analysis.report import analyze, plot_report
    from .packing import load

    packing = load(args.file)
    if args.png:
        _check_writable(args.png, picture=True, avoid=(args.file,))
    result = analyze(packing, _margin(args.margin))
    if args.png:
        plot_report(packing, args.png)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    strat = result.pop("stratification", None)
    _print_fields(result)
    if strat is not None:
        print(f"{'stratification':26s} detected={strat['detected']} "
              f"significance={strat['significance']}")
        for name, part in strat.items():
            if isinstance(part, dict):
                shown = {k: ("n/a" if v is None else f"{v:.3g}") for k, v in part.items()
                         if k != "region"}
                print(f"  {name:24s} orientation {shown['orientation_deg']} deg, "
                      f"spacing {shown['spacing']}, anisotropy {shown['anisotropy']} "
                      f"(sizes shuffled {shown['null_anisotropy']})")
    return 0


def cmd_render(args):
    from .packing import load
    from .pictures import render, render3d

    packing = load(args.file)
    if args.output is None and not args.movie:
        raise ConfigurationError("give -o OUT (a picture) and/or --movie OUT.gif")
    if packing.dim == 3:
        for given, option in ((args.surface, "--surface"), (args.window, "--window"),
                              (args.closeup, "--closeup")):
            if given:
                raise ConfigurationError(f"{option} is for 2D packings")
    else:
        if args.color_by == "height":
            raise ConfigurationError("--color-by height is for 3D packings")
        for given, option in ((args.view, "--view"), (args.slice_y, "--slice-y"),
                              (args.elevation, "--elevation"), (args.azimuth, "--azimuth")):
            if given is not None:
                raise ConfigurationError(f"{option} is for 3D packings")
    if args.output is not None:
        _check_writable(args.output, picture=True, avoid=(args.file, args.movie))
    if args.movie:
        _check_writable(args.movie, avoid=(args.file,))
    if packing.dim == 3:
        color_by = args.color_by or "height"
        camera = {"view": args.view or "perspective",
                  "elevation_deg": 25.0 if args.elevation is None else args.elevation,
                  "azimuth_deg": -60.0 if args.azimuth is None else args.azimuth}
    else:
        color_by = args.color_by or "radius"
        camera = {}
    # the picture first (quick, and it checks --slice-y), then the movie
    if args.output is not None:
        if packing.dim == 3:
            render3d(packing, args.output, color_by=color_by, slice_y=args.slice_y,
                     width_px=args.width_px, **camera)
        else:
            render(packing, args.output, color_by=color_by, highlight_surface=args.surface,
                   window=args.window, closeups=args.closeup or None, width_px=args.width_px)
        if not args.quiet:
            print(f"wrote {args.output}")
    if args.movie:
        from .pictures import movie

        try:
            frames = movie(packing, args.movie, frames=args.frames, fps=args.fps,
                           color_by=color_by if packing.dim == 3 else
                           "order" if color_by == "order" else "radius", **camera)
        except BaseException:
            if args.output is not None and os.path.exists(args.output):
                os.unlink(args.output)  # all or nothing
            raise
        if not args.quiet:
            print(f"wrote {args.movie} ({frames} frames)")
    return 0


def cmd_rerun(args):
    import numpy as np

    from .engine.simulation import rerun
    from .packing import load

    original = load(args.file)
    _check_writable(args.output, avoid=(args.file,))
    again = rerun(original, progress=not args.quiet and sys.stderr.isatty())
    again.save(args.output)
    same = all(np.array_equal(getattr(original, key), getattr(again, key))
               for key in ("positions", "radii", "supports"))
    print(f"wrote {args.output}: {'identical to' if same else 'DIFFERENT from'} {args.file}")
    return 0 if same else EXIT_INVALID


def cmd_paper(args):
    from .paper import FIGURES
    from .paper.table import markdown, validation_rows

    os.makedirs(args.outdir, exist_ok=True)
    names = list(FIGURES) + ["table"] if args.figure == "all" else [args.figure]
    for name in names:
        if name == "table":
            table = markdown(validation_rows())
            target = os.path.join(args.outdir, "validation_table.md")
            with atomic_open(target, "w") as stream:
                stream.write(table + "\n")
            print(table)
            print(f"wrote {target}")
            continue
        function, filename = FIGURES[name]
        target = os.path.join(args.outdir, filename)
        options = {}
        if args.full and name == "fig8":
            options["n"] = 1_000_000
        if args.full and name == "fig15":
            options.update(max_n=1_000_000, box_n=1_000_000)
        measured = function(target, **options)
        print(f"wrote {target}: {json.dumps(measured)}")
    return 0


def cmd_export(args):
    from .io import FORMATS, export
    from .packing import load

    packing = load(args.file)
    output = args.output
    if output is None:
        output = os.path.splitext(args.file)[0] + FORMATS[args.format][1]
    _check_writable(output, avoid=(args.file,))
    export(packing, output, args.format)
    print(f"wrote {output} ({packing.n} particles, {args.format})")
    return 0


def cmd_bench(args):
    from . import bench

    def log(line):  # progress goes to stderr, so that --json output stays clean
        print(line, file=sys.stderr, flush=True)

    if args.png:
        _check_writable(args.png, picture=True)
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


def _margin_option(parser):
    parser.add_argument("--margin", type=_non_negative, default=None, metavar="DIAMETERS",
                        help="margin of the bulk window from the floor, walls and surface, "
                             "in largest diameters (default 5; small 3D heaps need 2 or 3)")


def build_parser():
    parser = _Parser(prog="btr", description="Granular packings by Bottom-To-Top Reconstruction.")
    parser.add_argument("--version", action="version", version=f"btr {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    heap = sub.add_parser("heap", help="a heap poured from a point source on an open floor",
                          description="A 2D heap poured from a point source on an open floor.")
    _add_run_options(heap, "heap.npz")
    heap.add_argument("--source-x", type=_real, default=0.0, help="abscissa of the source")
    heap.add_argument("--source-y", type=_real, default=None, help="y of the source (3D)")
    _add_size_options(heap, "default: the paper's eq. (1) in [0.5, 1]")
    heap.set_defaults(func=cmd_heap)

    box = sub.add_parser("box", help="rain into a box with walls (or periodic)",
                         description="Particles rained into a box with walls at 0 and width, "
                                     "or periodic with --periodic.")
    _add_run_options(box, "box.npz")
    box.add_argument("--width", type=_positive, help="box width (required unless --onto)")
    box.add_argument("--depth", type=_positive, default=None,
                     help="3D: distance between the y walls (default: the width)")
    box.add_argument("--periodic", action="store_true",
                     help="periodic in x (and y in 3D) instead of walls")
    box.add_argument("--source-x", type=_real, default=None,
                     help="pour from a point source at this x instead of uniform rain")
    box.add_argument("--source-y", type=_real, default=None,
                     help="3D: y of the point source (default: the middle)")
    _add_size_options(box, "default: radius 1")
    box.set_defaults(func=cmd_box)

    check = sub.add_parser("check", help="validate a packing file (exit 0 valid, 1 invalid)")
    check.add_argument("file")
    check.add_argument("--json", action="store_true", help="machine-readable report")
    check.add_argument("--tol", type=_positive, default=1e-7, help="relative tolerance")
    check.set_defaults(func=cmd_check)

    info = sub.add_parser("info", help="N, radii, extent, packing fraction, contacts")
    info.add_argument("file")
    info.add_argument("--json", action="store_true")
    _margin_option(info)
    info.set_defaults(func=cmd_info)

    analyze = sub.add_parser("analyze", help="packing fraction, contacts, heap angles, "
                                             "segregation and stratification")
    analyze.add_argument("file")
    analyze.add_argument("--json", action="store_true", help="machine-readable output")
    analyze.add_argument("--png", help="also draw the analyses into this picture")
    _margin_option(analyze)
    analyze.set_defaults(func=cmd_analyze)

    render = sub.add_parser("render", help="draw a packing to a picture")
    render.add_argument("file")
    render.add_argument("-o", "--output", help="picture file (.png, .pdf, .svg)")
    render.add_argument("--movie", help="growth movie in deposition order (.gif, or .mp4 "
                                        "with ffmpeg); 3D: through the camera of the "
                                        "picture (--view, --elevation, --azimuth)")
    render.add_argument("--frames", type=_count, default=60, help="movie frames (default 60)")
    render.add_argument("--fps", type=_count, default=12, help="movie frames per second")
    render.add_argument("--color-by", choices=("radius", "order", "height", "none"),
                        default=None,
                        help="colours (default: radius for 2D, height for 3D; height is 3D only)")
    render.add_argument("--surface", action="store_true",
                        help="fill the surface particles, outline the rest (paper Fig. 6; 2D)")
    render.add_argument("--window", type=_window,
                        help="draw only x0,x1,y0,y1 (write --window=-5,5,0,10 when x0 < 0)")
    render.add_argument("--closeup", type=_window, action="append",
                        help="add a close-up panel x0,x1,y0,y1 (repeatable, paper Fig. 8; "
                             "write --closeup=-5,5,0,10 when x0 < 0)")
    render.add_argument("--width-px", type=_count, default=1600, help="picture width in pixels")
    render.add_argument("--view", choices=("perspective", "orthographic"), default=None,
                        help="3D camera (default perspective)")
    render.add_argument("--slice-y", type=_real, default=None, metavar="Y",
                        help="3D: add a panel with the vertical slice at y = Y")
    render.add_argument("--elevation", type=_real, default=None, metavar="DEG",
                        help="3D: camera elevation above the horizontal, 0 to 90 (default 25)")
    render.add_argument("--azimuth", type=_real, default=None, metavar="DEG",
                        help="3D: camera azimuth from +x towards +y (default -60)")
    render.add_argument("-q", "--quiet", action="store_true")
    render.set_defaults(func=cmd_render)

    rerun = sub.add_parser("rerun", help="regenerate a packing from its metadata")
    rerun.add_argument("file")
    rerun.add_argument("-o", "--output", required=True)
    rerun.add_argument("-q", "--quiet", action="store_true")
    rerun.set_defaults(func=cmd_rerun)

    export = sub.add_parser("export", help="write XYZ, LAMMPS dump or VTK for OVITO, ParaView "
                                           "and DEM codes, or the contact network as CSV")
    export.add_argument("file")
    export.add_argument("--format", required=True, choices=("xyz", "lammps", "vtk", "contacts"))
    export.add_argument("-o", "--output", help="output file (default: FILE with .xyz, .dump, "
                                               ".vtu or .csv)")
    export.set_defaults(func=cmd_export)

    paper = sub.add_parser("paper", help="regenerate the paper's figures and the validation table")
    paper.add_argument("figure", choices=("fig1", "fig6", "fig8", "fig15", "table", "all"))
    paper.add_argument("--outdir", default="paper-figures", help="where to write (default "
                                                                  "paper-figures/)")
    paper.add_argument("--full", action="store_true",
                       help="paper sizes: Fig. 8 with 10^6 particles, Fig. 15 up to 10^6 "
                            "(minutes instead of seconds)")
    paper.set_defaults(func=cmd_paper)

    bench = sub.add_parser("bench", help="CPU time against N (the paper's Fig. 15)")
    bench.add_argument("--max-n", type=_count, default=1_000_000, help="largest heap (default 1e6)")
    bench.add_argument("--min-n", type=_count, default=1_000, help="smallest heap")
    bench.add_argument("--repeats", type=_count, default=3, help="runs per size (median)")
    bench.add_argument("--box-n", type=_count, default=1_000_000,
                       help="particles rained into the box (0: skip)")
    bench.add_argument("--box-width", type=_positive, default=None,
                       help="2D: box width (default 1e4); 3D: periodic box width in "
                            "diameters (default 100)")
    bench.add_argument("--dim", type=int, choices=(2, 3), default=2,
                       help="2D heaps and box (default), or 3D heaps, periodic box and the "
                            "reference case of 1e5 spheres in a box 50 wide")
    bench.add_argument("--seed", type=_seed, default=1)
    bench.add_argument("--png", default="bench.png", help="log-log plot (default bench.png)")
    bench.add_argument("--no-compile", action="store_true",
                       help="skip the cold-start compile measurement")
    bench.add_argument("--json", action="store_true", help="print the measurements as JSON")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv=None):
    """Entry point of the ``btr`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except BTRError as error:
        print(f"btr {args.command}: error: {error}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as error:
        print(f"btr {args.command}: error: {error.strerror or error}"
              f"{': ' + error.filename if getattr(error, 'filename', None) else ''}",
              file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"btr {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as error:  # an internal error: still one line unless asked
        if os.environ.get("BTR_DEBUG"):
            raise
        print(f"btr {args.command}: internal error: {type(error).__name__}: {error} "
              f"(set BTR_DEBUG=1 for a traceback)", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
