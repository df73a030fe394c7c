"""btr: granular packings by Bottom-To-Top Reconstruction.

Quick start::

    import btr
    sim = btr.Simulation(btr.OpenFloor(), seed=1)
    sim.deposit(10_000, btr.EqualMassPerRadius(0.5, 1.0), btr.PointSource(0.0))
    packing = sim.packing
    assert btr.validate(packing).ok
    packing.save("heap.npz")
"""
__version__ = "0.1.0"

from .containers import Box, Drum, OpenFloor, PeriodicBox  # noqa: E402
from .errors import (BTRError, ConfigurationError, DepositionError,  # noqa: E402
                     PackingFileError)
from .packing import Packing, load  # noqa: E402
from .sizes import (BodyBatch, Discrete, EqualMassPerRadius, EqualVolumePerRadius,  # noqa: E402
                    Explicit, Monodisperse, Uniform)
from .sources import InsertionPoints, PointSource, UniformRain  # noqa: E402
from .engine.operations import Deposit, Operation  # noqa: E402
from .engine.simulation import Simulation, rerun  # noqa: E402
from .clumps import Clump, Clumps, ExplicitBodies  # noqa: E402
from .validation import validate  # noqa: E402
from . import stability  # noqa: E402
# the applications register their operations, so that rerun replays them
from .applications.drum import DrumRotation, RotatingDrum  # noqa: E402

__all__ = [
    "__version__", "Box", "Drum", "OpenFloor", "PeriodicBox", "BTRError", "ConfigurationError",
    "DepositionError", "PackingFileError", "Packing", "load", "Discrete",
    "EqualMassPerRadius", "EqualVolumePerRadius", "Explicit", "Monodisperse", "Uniform", "InsertionPoints",
    "PointSource", "UniformRain", "Simulation", "rerun", "validate", "BodyBatch",
    "Deposit", "Operation", "stability", "DrumRotation", "RotatingDrum", "Clump", "Clumps",
    "ExplicitBodies",
]


def __getattr__(name):
    # submodules with heavier imports (matplotlib) load on first use
    if name in ("analysis", "pictures", "bench"):
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
