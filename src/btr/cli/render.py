"""``btr render``: a picture of a packing and/or the movie of its growth."""
import os

from ..errors import ConfigurationError
from ._common import check_writable, count_arg, real_arg, window_arg


def cmd_render(args):
    """Draw the picture (``-o``) and/or the growth movie (``--movie``)."""
    from ..packing import load
    from ..pictures import render

    if os.path.isdir(args.file):
        return _drum_movie(args)
    if args.tracers:
        raise ConfigurationError("--tracers is for drum movies (a snapshot folder)")
    packing = load(args.file)
    if args.output is None and not args.movie:
        raise ConfigurationError("give -o OUT (a picture) and/or --movie OUT.gif")
    # the options of the other dimension, by their names on the command line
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
        check_writable(args.output, picture=True, avoid=(args.file, args.movie))
    if args.movie:
        check_writable(args.movie, avoid=(args.file,))
    # None: the renderer's defaults (radius colours in 2D; in 3D heights
    # and a perspective camera at elevation 25, azimuth -60 degrees)
    camera = {"view": args.view, "elevation_deg": args.elevation, "azimuth_deg": args.azimuth}
    # the picture first (quick, and it checks --slice-y), then the movie
    if args.output is not None:
        render(packing, args.output, color_by=args.color_by, highlight_surface=args.surface,
               window=args.window, closeups=args.closeup or None, width_px=args.width_px,
               slice_y=args.slice_y, **camera)
        if not args.quiet:
            print(f"wrote {args.output}")
    if args.movie:
        from ..pictures import movie

        # 2D movies colour by radius or order; "none" falls back to radius
        color_by = args.color_by
        if packing.dim == 2:
            color_by = "order" if color_by == "order" else "radius"
        try:
            frames = movie(packing, args.movie, frames=args.frames, fps=args.fps,
                           color_by=color_by, **camera)
        except BaseException:
            if args.output is not None and os.path.exists(args.output):
                os.unlink(args.output)  # all or nothing
            raise
        if not args.quiet:
            print(f"wrote {args.movie} ({frames} frames)")
    return 0


def _drum_movie(args):
    """``btr render FOLDER --movie OUT``: the movie of a drum run's snapshots."""
    from ..pictures.drum_movie import drum_movie

    if not args.movie or args.output is not None:
        raise ConfigurationError("a snapshot folder makes a movie: give --movie OUT.gif "
                                 "(and no -o)")
    check_writable(args.movie)
    frames = drum_movie(args.file, args.movie, fps=args.fps, tracers=args.tracers)
    if not args.quiet:
        print(f"wrote {args.movie} ({frames} frames)")
    return 0


def add_parsers(sub):
    """The ``render`` command."""
    render = sub.add_parser("render", help="draw a packing to a picture")
    render.add_argument("file", help="a packing file, or the snapshot folder of a drum run "
                                     "(btr drum --every M) for its movie")
    render.add_argument("-o", "--output", help="picture file (.png, .pdf, .svg)")
    render.add_argument("--movie", help="growth movie in deposition order (.gif, or .mp4 "
                                        "with ffmpeg); 3D: through the camera of the "
                                        "picture (--view, --elevation, --azimuth)")
    render.add_argument("--frames", type=count_arg, default=60, help="movie frames (default 60)")
    render.add_argument("--fps", type=count_arg, default=12, help="movie frames per second")
    render.add_argument("--color-by", choices=("radius", "order", "height", "none"),
                        default=None,
                        help="colours (default: radius for 2D, height for 3D; height is 3D only)")
    render.add_argument("--surface", action="store_true",
                        help="fill the surface particles, outline the rest (paper Fig. 6; 2D)")
    render.add_argument("--window", type=window_arg,
                        help="draw only x0,x1,y0,y1 (write --window=-5,5,0,10 when x0 < 0)")
    render.add_argument("--closeup", type=window_arg, action="append",
                        help="add a close-up panel x0,x1,y0,y1 (repeatable, paper Fig. 8; "
                             "write --closeup=-5,5,0,10 when x0 < 0)")
    render.add_argument("--width-px", type=count_arg, default=1600, help="picture width in pixels")
    render.add_argument("--view", choices=("perspective", "orthographic"), default=None,
                        help="3D camera (default perspective)")
    render.add_argument("--slice-y", type=real_arg, default=None, metavar="Y",
                        help="3D: add a panel with the vertical slice at y = Y")
    render.add_argument("--elevation", type=real_arg, default=None, metavar="DEG",
                        help="3D: camera elevation above the horizontal, 0 to 90 (default 25)")
    render.add_argument("--azimuth", type=real_arg, default=None, metavar="DEG",
                        help="3D: camera azimuth from +x towards +y (default -60)")
    render.add_argument("--tracers", type=count_arg, default=0,
                        help="drum movies: follow this many particles, drawn in red")
    render.add_argument("-q", "--quiet", action="store_true")
    render.set_defaults(func=cmd_render)
