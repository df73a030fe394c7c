"""The one place where the Numba compilation options are set.

``fastmath`` stays off: the engine relies on IEEE semantics for its
tolerance tests (exact ties are the normal case, see the deposition kernel).
Set ``BTR_BOUNDSCHECK=1`` in the environment to compile every kernel with
bounds checking (slow; for debugging), and ``BTR_NO_CACHE=1`` to bypass the
on-disk cache (needed to inspect the generated code).
"""
import importlib.abc
import os
import sys

import numba


class _NoLinearAlgebra(importlib.abc.MetaPathFinder):
    """Refuses ``scipy.linalg`` while it is on ``sys.meta_path``."""

    def find_spec(self, name, path=None, target=None):
        if name == "scipy.linalg" or name.startswith("scipy.linalg."):
            raise ImportError("btr: scipy.linalg is not needed by the kernels")
        return None


def _load_array_lowering():
    """Import Numba's array implementations without SciPy's BLAS.

    Numba imports ``numba.np.arraymath`` when it loads the first kernel from
    the cache, and that module probes for BLAS by importing
    ``scipy.linalg`` (a third of a second of a command's start-up on this
    machine). No kernel of btr uses BLAS: without it Numba only computes
    ``np.correlate`` and ``np.convolve`` with a plain loop. ``np.dot`` and
    ``np.linalg`` still work: they import SciPy when they are compiled.
    Nothing is blocked once this import is done.
    """
    if "numba.np.arraymath" in sys.modules:
        return
    finder = _NoLinearAlgebra()
    sys.meta_path.insert(0, finder)
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        sys.meta_path.remove(finder)


_load_array_lowering()

JIT_OPTIONS = {
    "cache": os.environ.get("BTR_NO_CACHE", "0") != "1",
    "fastmath": False,
    "error_model": "numpy",
    "boundscheck": os.environ.get("BTR_BOUNDSCHECK", "0") == "1",
}


def jit(function):
    """Compile ``function`` with :data:`JIT_OPTIONS`."""
    return numba.njit(**JIT_OPTIONS)(function)


def jit_inline(function):
    """Like :func:`jit`, but inlined into its callers at the Numba IR level:
    for small helpers on the per-event path, where a call with many array
    arguments would cost more than the helper itself."""
    return numba.njit(inline="always", **JIT_OPTIONS)(function)
