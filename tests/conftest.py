import numpy as np
import pytest

import btr


@pytest.fixture(scope="session")
def small_heap():
    """A 2D heap of 2000 eq. (1) disks."""
    return btr.Simulation(btr.OpenFloor(), seed=7).deposit(
        2000, btr.EqualMassPerRadius(0.5, 1.0)).packing


@pytest.fixture(scope="session")
def crystal_heap():
    """Equal disks from a point source: a triangular crystal, full of exact ties."""
    return btr.Simulation(btr.OpenFloor(), seed=2).deposit(3000, btr.Monodisperse(1.0)).packing


def rng(seed=0):
    return np.random.default_rng(seed)
