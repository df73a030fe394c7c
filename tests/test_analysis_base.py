"""The analysis classes' shared behaviour: results refuse to be read before
compute(), and repr shows the configuration and whether they are computed."""
import numpy as np
import pytest

import btr
from btr.analysis import (Analysis, Contacts, HeapShape, NotComputedError, PackingFraction,
                          Segregation, SurfaceHeight)
from btr.packing import Packing

#: every analysis class with a configuration that is not the default
CONFIGURED = [
    (Contacts, {"tol": 1e-5, "window": (0.0, 10.0, 0.0, 5.0)}),
    (PackingFraction, {"window": (1.0, 9.0, 1.0, 4.0), "slab": 2.5}),
    (SurfaceHeight, {"strip_width": 3.0}),
    (HeapShape, {"low": 0.1, "high": 0.9, "strip_width": 2.0, "axis": (0.0, 0.0)}),
    (Segregation, {"cell": 4.0, "threshold": 0.7, "shuffles": 2, "slab": 3.0}),
]


def result_names(cls):
    """The public read-only properties of ``cls`` other than ``computed``."""
    return sorted(name for name in dir(cls) if not name.startswith("_") and name != "computed"
                  and isinstance(getattr(cls, name), property))


@pytest.fixture(scope="module")
def mixture_heap():
    return btr.Simulation(btr.OpenFloor(), seed=3).deposit(
        600, btr.Discrete([0.5, 1.0], [0.5, 0.5])).packing


@pytest.mark.parametrize("cls, config", CONFIGURED, ids=[c.__name__ for c, _ in CONFIGURED])
def test_results_read_before_compute_raise_naming_class_and_property(cls, config):
    analysis = cls(**config)
    names = result_names(cls)
    assert names, f"{cls.__name__} has no result properties"
    for name in names:
        with pytest.raises(NotComputedError, match=rf"^{cls.__name__}\.{name} is not available "
                                                   r"before compute\(packing\)$"):
            getattr(analysis, name)
    with pytest.raises(NotComputedError, match=rf"{cls.__name__}\.plot"):
        analysis.plot()
    assert not analysis.computed
    # a BTRError, so that the command line reports it in one line
    assert issubclass(NotComputedError, btr.BTRError)


@pytest.mark.parametrize("cls, config", CONFIGURED, ids=[c.__name__ for c, _ in CONFIGURED])
def test_repr_shows_the_configuration_and_the_state(cls, config, mixture_heap):
    analysis = cls(**config)
    text = repr(analysis)
    assert text.startswith(f"{cls.__name__}(") and text.endswith("[not computed]")
    for name, value in config.items():
        assert f"{name}={getattr(analysis, name)!r}" in text
    if cls is HeapShape or cls is Segregation:   # these configurations are 3D-only or heap-only
        analysis = cls()
    assert analysis.compute(mixture_heap) is analysis
    assert analysis.computed and repr(analysis).endswith("[computed]")
    for name in result_names(cls):
        getattr(analysis, name)   # every result is readable after compute


def test_defaults_are_shown_too():
    assert repr(Contacts()) == "Contacts(tol=1e-07, window=None) [not computed]"
    assert repr(SurfaceHeight()) == "SurfaceHeight(strip_width=None) [not computed]"


def test_a_failed_compute_leaves_the_analysis_not_computed(mixture_heap):
    segregation = Segregation().compute(mixture_heap)
    assert segregation.computed
    equal = Packing(mixture_heap.positions, np.ones(mixture_heap.n), mixture_heap.supports,
                    mixture_heap.meta)
    with pytest.raises(btr.ConfigurationError, match="different sizes"):
        segregation.compute(equal)
    assert not segregation.computed
    with pytest.raises(NotComputedError, match="Segregation.small_fraction"):
        segregation.small_fraction


def test_a_subclass_gets_the_same_behaviour():
    class Count(Analysis):
        """Number of particles (a minimal analysis)."""

        _config = ("label",)

        def __init__(self, label="n"):
            self.label = label

        def _compute(self, packing):
            self._n = packing.n

        @property
        def n(self):
            self._require("n")
            return self._n

    count = Count("all")
    assert repr(count) == "Count(label='all') [not computed]"
    with pytest.raises(NotComputedError, match="Count.n"):
        count.n
    packing = Packing([[1.0, 1.0]], np.ones(1), np.full((1, 2), -2),
                      {"container": {"kind": "open"}})
    assert count.compute(packing).n == 1
