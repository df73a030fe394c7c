"""btr: granular packings by Bottom-To-Top Reconstruction.

Quick start::

    import btr
    sim = btr.Simulation(btr.OpenFloor(), seed=1)
    sim.deposit(10_000, btr.EqualMassPerRadius(0.5, 1.0), btr.PointSource(0.0))
    packing = sim.packing
    assert btr.validate(packing).ok
    packing.save("heap.npz")

The names below load their modules on first use (``import btr`` imports
neither Numba nor SciPy), so that ``import btr`` and ``btr --help`` stay
quick; ``from btr import Simulation`` works as usual.
"""
import importlib

__version__ = "0.1.0"

#: public name -> the submodule that defines it (imported on first access)
_LAZY = {
    "Box": "containers", "Drum": "containers", "OpenFloor": "containers",
    "PeriodicBox": "containers",
    "BTRError": "errors", "ConfigurationError": "errors", "DepositionError": "errors",
    "PackingFileError": "errors",
    "Packing": "packing", "load": "packing",
    "BodyBatch": "sizes", "Discrete": "sizes", "Eq1": "sizes", "EqualMassPerRadius": "sizes",
    "EqualVolumePerRadius": "sizes", "Explicit": "sizes", "Monodisperse": "sizes",
    "Uniform": "sizes",
    "InsertionPoints": "sources", "PointSource": "sources", "UniformRain": "sources",
    "Deposit": "engine.operations", "Operation": "engine.operations",
    "Simulation": "engine.simulation", "rerun": "engine.simulation",
    "Clump": "clumps", "Clumps": "clumps", "ExplicitBodies": "clumps",
    "validate": "validation",
    "DrumRotation": "applications.drum", "RotatingDrum": "applications.drum",
}
#: submodules reachable as attributes (``btr.stability``, ``btr.analysis``, ...)
_SUBMODULES = ("stability", "analysis", "pictures", "bench")

__all__ = [
    "__version__", "Box", "Drum", "OpenFloor", "PeriodicBox", "BTRError", "ConfigurationError",
    "DepositionError", "PackingFileError", "Packing", "load", "Discrete", "Eq1",
    "EqualMassPerRadius", "EqualVolumePerRadius", "Explicit", "Monodisperse", "Uniform", "InsertionPoints",
    "PointSource", "UniformRain", "Simulation", "rerun", "validate", "BodyBatch",
    "Deposit", "Operation", "stability", "DrumRotation", "RotatingDrum", "Clump", "Clumps",
    "ExplicitBodies",
]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))
