"""Writing figures without ever leaving a partial file."""
import os

from .._atomic import atomic_open


def save_figure(figure, path, dpi=None, image_format=None):
    """Write a matplotlib ``figure`` to ``path`` via a temporary file in the
    same directory and :func:`os.replace`; the temporary file is removed on
    any error, so ``path`` is either the complete new picture or untouched.

    Args:
        figure: a :class:`matplotlib.figure.Figure`.
        path: target file; its extension picks the format unless
            ``image_format`` is given.
        dpi: dots per inch (default: the figure's).
    """
    path = os.fspath(path)
    if image_format is None:
        image_format = os.path.splitext(path)[1].lstrip(".").lower() or None
    with atomic_open(path) as stream:
        figure.savefig(stream, format=image_format, dpi=dpi if dpi is not None else "figure")
