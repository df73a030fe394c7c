"""The JIT options in one place (btr.backend.jit): the private option that
turns off reference counting is used only where this Numba declares it."""
import numpy as np

from btr.backend import jit


def test_backend_jit_no_refcount_follows_numba(monkeypatch):
    from numba.core import cpu

    assert jit._no_refcount_options() == ({"_nrt": False} if hasattr(cpu.CPUTargetOptions, "_nrt")
                                          else {})
    class WithoutTheOption:  # a Numba whose CPU target has no such option
        pass

    monkeypatch.setattr(cpu, "CPUTargetOptions", WithoutTheOption)
    assert jit._no_refcount_options() == {}


def test_backend_jit_borrowed_kernel_runs_on_borrowed_arrays():
    @jit.jit_borrowed
    def add_into(target, values):
        for i in range(values.shape[0]):
            target[i] += values[i]

    target = np.zeros(4)
    add_into(target, np.arange(4.0))
    add_into(target, np.arange(4.0))
    assert target.tolist() == [0.0, 2.0, 4.0, 6.0]
