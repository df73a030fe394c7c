"""``btr drum``: dynamic BTR in a slowly rotating drum (paper, Sec. 6)."""
import json
import math
import os
import sys

from ..errors import ConfigurationError
from ._common import (add_checkpoint_options, check_writable, count_arg, positive_arg,
                      real_arg, seed_arg)
from .deposit import _add_size_options, _sizes


def _snapshot_folder(output):
    return os.path.splitext(output)[0] + ".snapshots"


def cmd_drum(args):
    """``btr drum``: fill a drum, turn it, write the packing (and snapshots)."""
    from ..applications.drum import DEFAULT_STEP_ANGLE_DEG, RotatingDrum
    from ..containers import Drum
    from ..packing import load
    from ..sizes import EqualMassPerRadius, EqualVolumePerRadius

    check_writable(args.output, avoid=(args.onto,))
    png = None if args.no_png else (args.png or os.path.splitext(args.output)[0] + ".png")
    if png:
        check_writable(png, picture=True, avoid=(args.output, args.onto))
    if args.step_angle is not None and args.steps_per_rev is not None:
        raise ConfigurationError("give only one of --step-angle and --steps-per-rev")
    if args.revolutions is not None and args.steps is not None:
        raise ConfigurationError("give only one of --revolutions and --steps")
    if args.drum_radius is not None and args.fill is not None:
        raise ConfigurationError("give only one of --drum-radius and --fill")
    step_angle = DEFAULT_STEP_ANGLE_DEG
    if args.step_angle is not None:
        step_angle = args.step_angle
    elif args.steps_per_rev is not None:
        if args.steps_per_rev == 0:
            raise ConfigurationError("--steps-per-rev must be positive")
        step_angle = 360.0 / args.steps_per_rev
    if args.steps is not None:
        steps = args.steps
    else:
        revolutions = 1.0 if args.revolutions is None else args.revolutions
        if step_angle == 0.0:
            raise ConfigurationError("with --step-angle 0 give the number of --steps")
        steps = round(revolutions * 360.0 / abs(step_angle))
    if args.every is not None and args.every == 0:
        raise ConfigurationError("--every must be positive")
    if args.fill is not None and not 0.0 < args.fill <= 1.0:
        raise ConfigurationError(f"--fill must lie in (0, 1], got {args.fill:g}")
    progress = not args.quiet and sys.stderr.isatty()
    options = {"step_angle": step_angle, "lift": args.lift, "order": args.order,
               "seed": args.seed}
    if args.onto:
        given = [name for name, value in (("-n", args.count), ("--drum-radius", args.drum_radius),
                                          ("--fill", args.fill), ("--depth", args.depth),
                                          ("--dim", args.dim)) if value is not None]
        if given or any(getattr(args, name) is not None
                        for name in ("radius", "radii", "rmin", "rmax")):
            raise ConfigurationError(
                f"--onto continues the file's drum and particles: do not give "
                f"{', '.join(given) or 'particle sizes'}")
        base = load(args.onto)
        drum = RotatingDrum(packing=base, **options)
    else:
        dim = args.dim or 2
        n = 20_000 if args.count is None else args.count
        if dim == 2 and args.depth is not None:
            raise ConfigurationError("--depth is for 3D drums (--dim 3)")
        default = EqualMassPerRadius(0.1, 1.0) if dim == 2 else EqualMassPerRadius(0.5, 1.0)
        sizes = _sizes(args, default)
        if args.equal_volume:
            if not isinstance(sizes, EqualMassPerRadius):
                raise ConfigurationError("--equal-volume needs --rmin and --rmax (or the "
                                         "default radii)")
            sizes = EqualVolumePerRadius(sizes.rmin, sizes.rmax)
        container = None
        if args.drum_radius is not None:
            container = Drum(args.drum_radius, args.depth)
        drum = RotatingDrum(n, sizes, drum=container,
                            fill=0.5 if args.fill is None else args.fill, dim=dim,
                            depth=args.depth, progress=progress, **options)
    if args.checkpoint:
        check_writable(args.checkpoint, avoid=(args.output, png, args.onto))
    application = {"command": "drum", "png": png and os.path.abspath(png), "steps": steps,
                   "first_step": drum.step, "angle_before": drum.angle,
                   "step_angle": step_angle,
                   "options": _absolute_paths({key: value for key, value in vars(args).items()
                                               if key != "func"})}
    folder = _attach_observers(args, drum, application)
    if folder and not args.onto:
        drum.packing.save(os.path.join(folder, f"step_{drum.step:06d}.npz"))
    drum.run(steps, progress=progress)
    return _finish_drum(args, drum, png, folder, step_angle)


def _absolute_paths(options):
    for key in ("output", "onto", "clump", "checkpoint"):
        if options.get(key):
            options[key] = os.path.abspath(options[key])
    return options


def _attach_observers(args, drum, application):
    """Attach the snapshots (``--every``) and the checkpoints
    (``--checkpoint``) to ``drum``; the snapshot folder or None."""
    folder = None
    if args.every:
        folder = _snapshot_folder(args.output)
        os.makedirs(folder, exist_ok=True)

        def write_snapshot(rotating, record):
            if rotating.step % args.every == 0:
                rotating.packing.save(os.path.join(folder, f"step_{rotating.step:06d}.npz"))

        drum.attach(write_snapshot)
    if args.checkpoint:
        import time

        from ..checkpoint import write

        last = [time.monotonic()]

        def write_checkpoint(rotating, record):
            if time.monotonic() - last[0] < args.checkpoint_every:
                return
            write(args.checkpoint, rotating.simulation, application=application,
                  extra_meta={"drum": {"steps": rotating.step, "angle": rotating.angle},
                              "drum_records": rotating.records})
            last[0] = time.monotonic()

        drum.attach(write_checkpoint)
    return folder


def resume_drum(args, checkpoint, application, png, progress):
    """Finish the drum run of ``checkpoint`` (``btr resume``); the exit status."""
    from ..applications.drum import RotatingDrum
    from ..checkpoint import simulation_from

    meta = checkpoint.meta
    try:
        step_angle = float(application["step_angle"])
        first_step = int(application["first_step"])
        remaining = int(application["steps"]) - (int(meta["drum"]["steps"]) - first_step)
        records = list(meta["drum_records"])
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigurationError(f"the checkpoint's metadata is damaged ({error})") from None
    if remaining < 0:
        raise ConfigurationError("the checkpoint's step count is damaged")
    drum = RotatingDrum(packing=checkpoint, step_angle=step_angle, lift=args.lift,
                        order=args.order, seed=args.seed)
    # the run as the killed process had it: its operations, its steps before
    drum.simulation = simulation_from(checkpoint)
    drum._first_step = first_step
    drum._angle_before = float(application["angle_before"])
    drum.records = records
    folder = _attach_observers(args, drum, application)
    drum.run(remaining, progress=progress)
    return _finish_drum(args, drum, png, folder, step_angle)


def _finish_drum(args, drum, png, folder, step_angle):
    """Write the drum's packing, picture and summary; remove the checkpoint."""
    from ..analysis.drum import DrumSurface, RadialSegregation

    packing = drum.packing
    meta = packing.meta
    meta["drum"]["records"] = drum.records
    packing = type(packing)(packing.positions, packing.radii, packing.supports, meta,
                            lambda: drum.packing.surface, initial=packing.initial,
                            ids=packing.stored_ids)
    packing.save(args.output)
    if png:
        from ..pictures import render

        try:
            render(packing, png)
        except BaseException:
            os.unlink(args.output)  # all or nothing
            raise
    if args.checkpoint:
        from ..checkpoint import remove

        remove(args.checkpoint)  # the run is done: nothing to resume
    summary = {"n": packing.n, "dim": packing.dim, "drum": packing.container.to_dict(),
               "sizes": packing.meta["operations"][0]["sizes"] if not args.onto else None,
               "steps": drum.step, "angle_deg": drum.angle, "step_angle_deg": step_angle,
               "order": args.order, "output": args.output}
    try:
        summary["surface_angle_deg"] = DrumSurface().compute(packing).angle
    except ConfigurationError:
        summary["surface_angle_deg"] = None
    if packing.n >= 3:
        segregation = RadialSegregation().compute(packing)
        summary["segregation_index"] = segregation.index
        summary["segregation_centres_index"] = segregation.centres_index
    if folder:
        summary["snapshots"] = folder
    if args.json:
        summary["records"] = drum.records
        print(json.dumps(summary, indent=1))
    elif not args.quiet:
        angle = summary["surface_angle_deg"]
        print(f"turned a drum of radius {packing.container.radius:.4g} with {packing.n} "
              f"particles by {drum.angle:g} degrees in {drum.step} steps: surface angle "
              f"{'n/a' if angle is None else f'{angle:.1f}'} deg, segregation index "
              f"{summary.get('segregation_index', math.nan):.3f}; wrote {args.output}"
              f"{' and ' + png if png else ''}{' and ' + folder if folder else ''}")
    return 0


def add_parsers(sub):
    """The ``drum`` command."""
    drum = sub.add_parser(
        "drum", help="dynamic BTR in a slowly rotating drum",
        description="Fill a drum (a circle in 2D, a cylinder periodic along its axis in 3D), "
                    "then turn it step by step: rotate every centre, lift it, redeposit "
                    "the particles one by one (paper, Sec. 6).")
    drum.add_argument("-n", "--count", type=count_arg, default=None,
                      help="number of particles (default 20000)")
    drum.add_argument("--dim", type=int, choices=(2, 3), default=None,
                      help="2 (disks, default) or 3 (spheres)")
    drum.add_argument("--depth", type=positive_arg, default=None,
                      help="3D: the period along the axis (default: the drum's diameter)")
    drum.add_argument("--drum-radius", type=positive_arg, default=None,
                      help="the drum's radius (default: sized by --fill)")
    drum.add_argument("--fill", type=real_arg, default=None,
                      help="fraction of the cross-section the bed fills, at the rule's bulk "
                           "packing fraction (0.81 in 2D, 0.58 in 3D; default 0.5)")
    drum.add_argument("--step-angle", type=real_arg, default=None, metavar="DEG",
                      help="rotation per step in degrees (default 3.6; 0 allowed)")
    drum.add_argument("--steps-per-rev", type=count_arg, default=None,
                      help="steps per revolution (default 100)")
    drum.add_argument("--revolutions", type=positive_arg, default=None,
                      help="revolutions to turn (default 1)")
    drum.add_argument("--steps", type=count_arg, default=None, help="steps to turn")
    drum.add_argument("--lift", type=real_arg, default=None,
                      help="lift of every centre before the redeposition (default 0: each "
                           "particle starts where the rotation put it; the paper lifts by a "
                           "tenth of the drum's radius)")
    drum.add_argument("--order", choices=("supports", "height"), default="supports",
                      help="redeposition order: supports before what they carry (default) or "
                           "the paper's increasing height")
    drum.add_argument("--seed", type=seed_arg, default=1, help="random seed (default 1)")
    drum.add_argument("-o", "--output", default="drum.npz",
                      help="packing after the last step (default drum.npz)")
    drum.add_argument("--every", type=count_arg, default=None, metavar="M",
                      help="also write a snapshot every M steps into OUTPUT.snapshots/")
    drum.add_argument("--onto", default=None, metavar="FILE",
                      help="continue the drum run in FILE (no new fill)")
    drum.add_argument("--png", default=None, help="picture (default: next to the output)")
    drum.add_argument("--no-png", action="store_true", help="do not write a picture")
    drum.add_argument("--json", action="store_true",
                      help="print a JSON summary with one record per step")
    drum.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    _add_size_options(drum, "default: eq. (1) in [0.1, 1] (2D), [0.5, 1] (3D)")
    add_checkpoint_options(drum)
    drum.add_argument("--equal-volume", action="store_true",
                      help="with --rmin/--rmax: number density proportional to R^-3 (equal "
                           "volume per radius interval, the 3D meaning of equal mass) instead "
                           "of eq. (1)")
    drum.set_defaults(func=cmd_drum)
