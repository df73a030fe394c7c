"""What the command modules share: exit statuses, the argparse parser with
one-line errors, argument types, output path checks and field printing.

Nothing here imports more than the standard library and :mod:`btr.errors`
at module level, so that ``btr --help`` stays quick."""
import argparse
import math
import os

from ..errors import ConfigurationError

EXIT_INVALID = 1  # btr check: the packing is not valid
EXIT_ERROR = 2    # bad input, unreadable file, failed run


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump)."""

    def error(self, message):
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message}\n")


def count_arg(text):
    """A particle count: a whole number, '1e5' allowed."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value < 0 or not value.is_integer():
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}")
    return int(value)


def real_arg(text):
    """A finite real number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_arg(text):
    """A finite real number > 0."""
    value = real_arg(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


def non_negative_arg(text):
    """A finite real number >= 0."""
    value = real_arg(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def real_list_arg(text):
    """Comma-separated finite real numbers, e.g. ``0.5,1.0``; an empty item
    (``0.5,``, ``0.5,,1``) is an error, not skipped."""
    parts = text.split(",")
    if any(not part.strip() for part in parts):
        raise argparse.ArgumentTypeError(f"empty item in list {text!r}")
    try:
        return [real_arg(part) for part in parts]
    except argparse.ArgumentTypeError as error:
        raise argparse.ArgumentTypeError(f"{error} in list {text!r}") from None


def window_arg(text):
    """A window ``x0,x1,y0,y1`` (four numbers)."""
    values = real_list_arg(text)
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f"a window is x0,x1,y0,y1, got {text!r}")
    return tuple(values)


def seed_arg(text):
    """A random seed: a whole number >= 0."""
    value = count_arg(text)
    return value


PICTURE_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "tif", "tiff", "eps", "ps", "webp")


def check_writable(path, picture=False, avoid=()):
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


def margin(value):
    """The bulk margin of ``--margin`` (None: the analyses' default)."""
    from ..analysis.report import BULK_MARGIN_DIAMETERS

    return BULK_MARGIN_DIAMETERS if value is None else value


def add_margin_option(parser):
    """Add ``--margin`` (bulk margin in largest diameters) to ``parser``."""
    parser.add_argument("--margin", type=non_negative_arg, default=None, metavar="DIAMETERS",
                        help="margin of the bulk window from the floor, walls and surface, "
                             "in largest diameters (default 5; small 3D heaps need 2 or 3)")


def print_fields(fields):
    """One aligned ``key value`` line per entry (floats to six digits)."""
    for key, value in fields.items():
        if isinstance(value, float):
            value = f"{value:.6g}"
        print(f"{key:26s} {value}")


def add_checkpoint_options(parser):
    """Add ``--checkpoint FILE`` and ``--checkpoint-every SECONDS`` to ``parser``
    (:mod:`btr.checkpoint`; ``btr resume FILE`` finishes the run)."""
    group = parser.add_argument_group("checkpoints")
    group.add_argument("--checkpoint", default=None, metavar="FILE",
                       help="write the run's state to FILE every --checkpoint-every seconds "
                            "(atomically); 'btr resume FILE' finishes a killed run with "
                            "the same result; FILE is removed when the run is done")
    group.add_argument("--checkpoint-every", type=non_negative_arg, default=60.0,
                       metavar="SECONDS",
                       help="seconds of run time between checkpoints (default 60; 0: as "
                            "often as possible)")
