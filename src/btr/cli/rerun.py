"""``btr rerun``: regenerate a packing from its metadata."""
import sys

from ._common import EXIT_INVALID, check_writable


def cmd_rerun(args):
    """``btr rerun``: regenerate; exit 0 if identical, 1 if not."""
    import numpy as np

    from ..engine.simulation import rerun
    from ..packing import load

    original = load(args.file)
    check_writable(args.output, avoid=(args.file,))
    again = rerun(original, progress=not args.quiet and sys.stderr.isatty())
    again.save(args.output)
    same = all(np.array_equal(getattr(original, key), getattr(again, key))
               for key in ("positions", "radii", "supports"))
    print(f"wrote {args.output}: {'identical to' if same else 'DIFFERENT from'} {args.file}")
    return 0 if same else EXIT_INVALID


def add_parsers(sub):
    """The ``rerun`` command."""
    rerun = sub.add_parser("rerun", help="regenerate a packing from its metadata")
    rerun.add_argument("file")
    rerun.add_argument("-o", "--output", required=True)
    rerun.add_argument("-q", "--quiet", action="store_true")
    rerun.set_defaults(func=cmd_rerun)
