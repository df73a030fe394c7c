"""The 3D meaning of equal mass per radius interval: number density ~ R^-3."""
import numpy as np

import btr
from btr.sizes import sizes_from_dict


def test_sizes_equal_volume_has_flat_volume_per_radius_interval():
    sizes = btr.EqualVolumePerRadius(0.5, 1.0)
    radii = sizes.sample(400_000, np.random.default_rng(0))
    assert radii.min() >= 0.5 and radii.max() <= 1.0
    volume, _ = np.histogram(radii, bins=5, range=(0.5, 1.0), weights=radii ** 3)
    np.testing.assert_allclose(volume / volume.mean(), 1.0, atol=0.02)
    # eq. (1) is flat in area, not in volume: its large-radius bins hold more volume
    eq1 = btr.EqualMassPerRadius(0.5, 1.0).sample(400_000, np.random.default_rng(0))
    volume_eq1, _ = np.histogram(eq1, bins=5, range=(0.5, 1.0), weights=eq1 ** 3)
    assert volume_eq1[-1] / volume_eq1[0] > 1.5
    assert sizes_from_dict(sizes.to_dict()).to_dict() == sizes.to_dict()
