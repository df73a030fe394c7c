"""``btr resume``: finish a run of ``btr heap``, ``box``, ``drum`` or
``powder`` from the checkpoint it wrote (``--checkpoint``), with the output
(and picture) the interrupted command would have written."""
import argparse
import os
import sys

from ..errors import ConfigurationError
from ._common import check_writable, non_negative_arg

#: the commands whose checkpoints ``btr resume`` finishes
RESUMABLE = ("heap", "box", "drum", "powder")


def cmd_resume(args):
    """``btr resume``: finish the checkpointed run; exit 0 when done."""
    from ..checkpoint import load_checkpoint

    packing, entry = load_checkpoint(args.file)
    application = entry.get("application") or {}
    command = application.get("command")
    options = application.get("options")
    if command not in RESUMABLE or not isinstance(options, dict):
        raise ConfigurationError(f"{args.file} is not a checkpoint of a btr command "
                                 f"({', '.join(RESUMABLE)})")
    run = argparse.Namespace(**options)
    run.quiet = run.quiet or args.quiet
    # the checkpoint goes on where it is (it may have been moved since)
    run.checkpoint = os.path.abspath(args.file)
    if args.checkpoint_every is not None:
        run.checkpoint_every = args.checkpoint_every
    png = application.get("png")
    for path in (run.output, png):
        if path and os.path.exists(path) and not args.force:
            raise ConfigurationError(
                f"{path} exists (the run may have finished): give --force to overwrite it")
    check_writable(run.output, avoid=(run.checkpoint,))
    if png:
        check_writable(png, picture=True, avoid=(run.output, run.checkpoint))
    progress = not run.quiet and sys.stderr.isatty()
    if command in ("heap", "box"):
        return _resume_deposition(run, packing, png, progress)
    if command == "drum":
        from .drum import resume_drum

        return resume_drum(run, packing, application, png, progress)
    from .powder import resume_powder

    return resume_powder(run, packing, application, progress)


def _resume_deposition(run, packing, png, progress):
    from ..checkpoint import resume
    from .deposit import checkpoint_application, finish_deposition

    del packing  # read again by resume (the same file)
    sim = resume(run.checkpoint, progress=progress,
                 application=checkpoint_application(run, png), every=run.checkpoint_every)
    deposit = sim.operations[-1]
    return finish_deposition(run, sim.packing, png, deposit.n, "particles")


def add_parsers(sub):
    """The ``resume`` command."""
    resume = sub.add_parser(
        "resume", help="finish a run from its checkpoint",
        description="Finish a run of btr heap, box, drum or powder killed after it wrote "
                    "a checkpoint (--checkpoint FILE): the output is bitwise that of the "
                    "run uninterrupted. The checkpoint is updated as the run goes on and "
                    "removed at its end.")
    resume.add_argument("file", help="the checkpoint")
    resume.add_argument("--force", action="store_true",
                        help="overwrite the output (and picture) if they exist")
    resume.add_argument("--checkpoint-every", type=non_negative_arg, default=None,
                        metavar="SECONDS",
                        help="seconds between checkpoints (default: the run's)")
    resume.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    resume.set_defaults(func=cmd_resume)
