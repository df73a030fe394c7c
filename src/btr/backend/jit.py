"""The one place where the Numba compilation options are set.

``fastmath`` stays off: the engine relies on IEEE semantics for its
tolerance tests (exact ties are the normal case, see the deposition kernel).
Set ``BTR_BOUNDSCHECK=1`` in the environment to compile every kernel with
bounds checking (slow; for debugging), and ``BTR_NO_CACHE=1`` to bypass the
on-disk cache (needed to inspect the generated code).

The parallel kernels (:func:`jit_parallel`, the speculative 2D deposit of
:mod:`btr.backend.parallel2d`) run on Numba's OpenMP threading layer, or its
own ``workqueue`` layer where OpenMP is missing; TBB is never required. Set
``NUMBA_THREADING_LAYER`` to choose another. The number of threads is the
caller's (``threads=``, ``--threads``, default :func:`default_threads`).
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

if "NUMBA_THREADING_LAYER" not in os.environ:
    # omp where libgomp is there, else Numba's own workqueue (always built
    # in); tbb, an optional dependency, only if neither loads
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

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


def jit_parallel(function):
    """Like :func:`jit`, with ``parallel=True``: for a kernel whose
    ``numba.prange`` loop runs on several threads."""
    return numba.njit(parallel=True, **JIT_OPTIONS)(function)


def _no_refcount_options():
    """``{"_nrt": False}`` where this Numba knows the private option (its
    CPU target declares it), else ``{}``: with a Numba that drops it the
    kernels compile as usual, only the reference counting comes back (the
    same results, a little slower)."""
    from numba.core.cpu import CPUTargetOptions

    return {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


#: the options of :func:`jit_borrowed` and :func:`jit_nogil` beyond JIT_OPTIONS
NO_REFCOUNT = _no_refcount_options()


def jit_borrowed(function):
    """Like :func:`jit`, without Numba's reference counting (the private
    option ``_nrt=False`` of ``numba.njit``): the arrays are borrowed from
    the caller, whose references keep them alive during the call.

    A compiled function otherwise pays an atomic increment and decrement
    for each array argument on every call, and for each array that an
    inlined helper re-binds: about 8 ns a pair, so some 0.2 us per call of
    :func:`~btr.backend.deposit2d.trace` with its 25 arrays. That is for
    the kernels called once per particle or per event
    (:func:`~btr.backend.deposit2d.trace` and
    :func:`~btr.backend.deposit2d.register_fixed`, called per particle by
    the deposit by strips, :func:`~btr.backend.paths.record_path` per
    event). Such a kernel must allocate nothing (an allocation does not
    compile without the runtime), and must not return or store an array.
    """
    return numba.njit(**NO_REFCOUNT, **JIT_OPTIONS)(function)


def jit_nogil(function):
    """Like :func:`jit`, with ``nogil=True``: for a kernel that several
    Python threads run at once (the workers of :mod:`btr.backend.strips2d`,
    one per strip, each started from Python and synchronised by atomic
    loads and stores in the compiled code). Without reference counting, as
    :func:`jit_borrowed`: a worker re-binds its shared arrays in the
    inlined helpers of every particle (the waits, the polls), each an
    atomic pair on a cache line that all the threads share; it allocates
    nothing, and :func:`~btr.backend.strips2d.run_workers` holds its
    arguments until it returns."""
    return numba.njit(nogil=True, **NO_REFCOUNT, **JIT_OPTIONS)(function)


def default_threads():
    """The number of threads of a deposit when none is given: the
    environment variable ``BTR_THREADS`` if set (a positive integer), else
    one. Not all cores: measured on 2 cores, the speculative deposit is not
    faster than the sequential one yet (box rain: the commit in order is the
    bottleneck; heaps: most paths conflict), and its threads cost start-up
    and compile time (README, "Parallel deposition")."""
    value = os.environ.get("BTR_THREADS", "").strip()
    if value:
        try:
            threads = int(value)
        except ValueError:
            threads = 0
        if threads < 1:
            from ..errors import ConfigurationError

            raise ConfigurationError(f"BTR_THREADS must be a positive integer, not {value!r}")
        return threads
    return 1


def use_threads(threads):
    """Let the parallel kernels run on ``threads`` threads (at most the
    ``NUMBA_NUM_THREADS`` that Numba started with; more lanes of work than
    threads are fine, the result does not depend on either)."""
    numba.set_num_threads(max(1, min(int(threads), int(numba.config.NUMBA_NUM_THREADS))))
