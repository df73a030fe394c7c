"""The one place where the Numba compilation options are set.

``fastmath`` stays off: the engine relies on IEEE semantics for its
tolerance tests (exact ties are the normal case, see the deposition kernel).
Set ``BTR_BOUNDSCHECK=1`` in the environment to compile every kernel with
bounds checking (slow; for debugging), and ``BTR_NO_CACHE=1`` to bypass the
on-disk cache (needed to inspect the generated code).
"""
import os

import numba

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
