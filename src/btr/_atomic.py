"""Writing files so that a partial file never appears under the final name."""
import contextlib
import os
import secrets


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` (same extension) to write to;
    it is renamed to ``path`` on success and removed on any error.

    The temporary file is created with ``os.open`` so that it gets the usual
    permissions of a new file (the umask), and errors name ``path``, not the
    temporary file.
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    extension = os.path.splitext(path)[1]
    tmp = os.path.join(directory, f".{os.path.basename(path)}.{secrets.token_hex(6)}{extension}")
    try:
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    except OSError as error:
        raise OSError(error.errno, error.strerror, path) from None
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as error:
        _remove(tmp)
        if error.filename == tmp:  # name the target, not the temporary file
            raise OSError(error.errno, error.strerror, path) from None
        raise
    except BaseException:
        _remove(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path, mode="wb"):
    """Like :func:`atomic_path`, yielding the temporary file opened in ``mode``."""
    with atomic_path(path) as tmp, open(tmp, mode) as stream:
        yield stream


def _remove(tmp):
    if os.path.exists(tmp):
        os.unlink(tmp)
