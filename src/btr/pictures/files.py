"""Writing figures without ever leaving a partial file."""
import os
import secrets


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
    directory = os.path.dirname(os.path.abspath(path))
    if image_format is None:
        image_format = os.path.splitext(path)[1].lstrip(".").lower() or None
    tmp = os.path.join(directory, f".{os.path.basename(path)}.{secrets.token_hex(6)}.part")
    # os.open honours the umask (unlike mkstemp's 0600), so the picture gets
    # the usual permissions of a new file
    try:
        handle = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as error:  # name the target, not the temporary file
        raise OSError(error.errno, error.strerror, path) from None
    try:
        with os.fdopen(handle, "wb") as stream:
            figure.savefig(stream, format=image_format, dpi=dpi if dpi is not None else "figure")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
