"""Counter-based random numbers for the kernels.

A draw is a pure function of (seed, particle index, draw number). The engine
may abandon a particle's deposition and restart it after growing its data
structures; with counter-based draws the restarted particle sees exactly the
same numbers, so the packing does not depend on such restarts.
"""
import numpy as np

from .jit import jit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_PARTICLE_STRIDE = np.uint64(0xD1B54A32D192ED03)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@jit
def splitmix64(state):
    """One SplitMix64 output for the uint64 ``state``."""
    z = state + _GOLDEN
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@jit
def uniform(seed, particle, draw):
    """A float in [0, 1) determined by ``seed`` (uint64), ``particle`` and ``draw``."""
    key = np.uint64(particle) * _PARTICLE_STRIDE + np.uint64(draw)
    z = splitmix64(seed ^ splitmix64(key))
    return float(z >> _S11) * _INV53
