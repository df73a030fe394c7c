"""Scalar helpers for the kernels.

Numba compiles the builtins ``min`` and ``max`` as out-of-line functions: a
profile of the 3D kernel showed a call per cell of every search, each one
spilling the floating-point registers. These are inlined (alone, the change
made no difference above the noise of the machine)."""
from .jit import jit_inline


@jit_inline
def larger(a, b):
    """``max(a, b)`` (the first one on ties, like the builtin)."""
    return b if b > a else a


@jit_inline
def smaller(a, b):
    """``min(a, b)`` (the first one on ties, like the builtin)."""
    return b if b < a else a


@jit_inline
def box_gap(low_edge, high_edge, lo, hi):
    """Distance along one axis from the interval [lo, hi] to the cell
    [low_edge, high_edge] (0 when they overlap)."""
    return larger(larger(0.0, low_edge - hi), lo - high_edge)
