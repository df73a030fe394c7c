"""The ``btr`` command line. Every command has ``--help``; errors are one
line on standard error with a non-zero exit status.

One module per group of commands, each with ``add_parsers(sub)`` that adds
its commands and their ``cmd_*`` functions: :mod:`.deposit` (heap, box), :mod:`.drum`,
:mod:`.inspect` (check, info, analyze), :mod:`.render` (render, movies),
:mod:`.rerun`, :mod:`.export`, :mod:`.paper`, :mod:`.bench`,
:mod:`.powder` (powder, fractal). They import
the library only inside the commands, so that ``btr --help`` stays quick.
"""
import os
import sys

from .. import __version__
from ..errors import BTRError
from . import bench, deposit, drum, export, inspect, paper, powder, render, rerun
from . import resume, sweep
from ._common import EXIT_ERROR, EXIT_INVALID, Parser

__all__ = ["EXIT_ERROR", "EXIT_INVALID", "build_parser", "main"]

#: the command groups, in the order of ``btr --help``
COMMAND_GROUPS = (deposit, drum, powder, inspect, render, rerun, resume, export, paper, bench,
                  sweep)


def build_parser():
    """The ``btr`` argument parser with every command (an
    :class:`argparse.ArgumentParser` whose errors are one line, exit 2)."""
    parser = Parser(prog="btr", description="Granular packings by Bottom-To-Top Reconstruction.")
    parser.add_argument("--version", action="version", version=f"btr {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for group in COMMAND_GROUPS:
        group.add_parsers(sub)
    return parser


def main(argv=None):
    """Entry point of the ``btr`` console script.

    Args:
        argv: the arguments after ``btr`` (default: ``sys.argv[1:]``).

    Returns:
        the exit status: 0 on success, 1 when ``btr check`` or ``btr rerun``
        finds a difference, 2 on bad input or a failed run (one line on
        standard error, no traceback unless ``BTR_DEBUG`` is set), 130 when
        interrupted.
    """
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
