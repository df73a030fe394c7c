"""The clump shapes of the SALTED comparison, as SALTED builds them (its
built-in shapes: spheres of radius 30 on a lattice of spacing 60), written
as btr clump files (``x y z r`` per line, offsets from the centre of mass).

    python benchmarks/salted/shapes.py   # writes hexapod.txt, cube8.txt, ...
"""
from pathlib import Path

import numpy as np

RADIUS = 30.0
SPACING = 60.0


def shape(name):
    """(offsets (M, 3), radii (M,)) of a shape, centred on its centre of mass."""
    axes = np.vstack([np.eye(3), -np.eye(3)])
    if name == "single":
        centres = np.zeros((1, 3))
    elif name == "hexapod":  # SALTED's spiky particle with 2 spheres per side
        centres = np.vstack([np.zeros((1, 3)), SPACING * axes])
    elif name == "spiky13":  # 3 spheres per side: arms of two
        centres = np.vstack([np.zeros((1, 3)), SPACING * axes, 2 * SPACING * axes])
    elif name == "cube8":  # SALTED's cube with 2 spheres per side
        corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
        centres = SPACING * corners
    elif name == "dimer":
        centres = np.array([[0.0, 0.0, 0.0], [SPACING, 0.0, 0.0]])
    elif name == "tetra":  # four touching spheres on the corners of a tetrahedron
        corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
        centres = corners * (SPACING / np.sqrt(8.0))
    else:
        raise ValueError(f"unknown shape {name!r}")
    centres = centres - centres.mean(axis=0)
    return centres, np.full(len(centres), RADIUS)


SHAPES = ("single", "hexapod", "cube8", "spiky13", "dimer", "tetra")

if __name__ == "__main__":
    here = Path(__file__).parent
    for name in SHAPES:
        centres, radii = shape(name)
        lines = [f"# {name}: {len(radii)} spheres of radius {RADIUS:g}, x y z r"]
        lines += [f"{x:.12g} {y:.12g} {z:.12g} {r:.12g}" for (x, y, z), r in zip(centres, radii)]
        (here / f"{name}.txt").write_text("\n".join(lines) + "\n")
