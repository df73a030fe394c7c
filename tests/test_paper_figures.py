"""Smoke tests that reproduce the paper's small figures and the path recording."""
import matplotlib.image
import numpy as np
import pytest

import btr
from btr.backend.codes import PATH_FALL, PATH_REST, PATH_ROLL, PATH_START
from btr.cli import main
from btr.paper import figure1, figure6, figure8
from btr.paper.table import (apollonian_fractions, close_packed_bed, markdown,
                              validation_rows)


def test_recorded_paths_follow_the_rule():
    sim = btr.Simulation(btr.OpenFloor(), seed=0)
    sim.deposit(6, btr.Explicit([1.0, 0.8, 0.8, 0.6, 0.6, 0.6]),
                btr.InsertionPoints([-2.4, 1.6, 2.1, 0.5, 1.1, 0.2]), record_paths=100)
    packing = sim.packing
    for particle, path in sim.paths.items():
        kinds = [entry[0] for entry in path]
        assert kinds[0] == PATH_START and kinds[1] == PATH_FALL and kinds[-1] == PATH_REST
        assert np.allclose(path[-1][2:], packing.positions[particle])
        for kind, partner, x, y in path[1:]:
            if kind == PATH_ROLL:  # a roll ends touching its partner
                d = np.hypot(x - packing.positions[partner, 0], y - packing.positions[partner, 1])
                assert d == pytest.approx(packing.radii[particle] + packing.radii[partner])
    # particle 4 loses contact at the equator of particle 2 and falls again
    kinds = [entry[0] for entry in sim.paths[3]]
    assert kinds == [PATH_START, PATH_FALL, PATH_ROLL, PATH_FALL, PATH_REST]


def test_paths_survive_column_growth():
    sim = btr.Simulation(btr.OpenFloor(), seed=3)
    sim.deposit(300, btr.Monodisperse(1.0), btr.UniformRain(span=(-2000.0, 2000.0)),
                record_paths=10_000)
    assert sorted(sim.paths) == list(range(300))
    assert all(path[0][0] == PATH_START and path[-1][0] == PATH_REST
               for path in sim.paths.values())


def test_figures_1_6_8_are_drawn(tmp_path):
    fig1 = figure1(tmp_path / "fig1.png")
    assert fig1["particles"][4]["falls"] == 2  # the equator loss of particle 4
    fig6 = figure6(tmp_path / "fig6.png", counts=(50, 300))
    assert 0 < fig6["surface_particles"][50] < 50
    fig8 = figure8(tmp_path / "fig8.png", n=5000)
    assert fig8["stratification"]["significance"] > 0
    for name in ("fig1.png", "fig6.png", "fig8.png"):
        assert matplotlib.image.imread(tmp_path / name).ndim == 3


def test_validation_table_small_scale():
    rows = validation_rows(scale=0.25)
    table = markdown(rows)
    contacts = float(rows[0][2])
    assert contacts == pytest.approx(4.0, abs=0.05)
    measured = {quantity: value for quantity, _, value, _ in rows}
    assert float(measured["bulk volume fraction, equal spheres, 3D"]) == pytest.approx(
        0.582, abs=0.006)  # a small run: 10^4 spheres
    assert float(measured["mean contacts per sphere in the bulk, 3D"]) == pytest.approx(
        6.0, abs=0.06)
    assert "not measured" not in table


def test_apollonian_ratio_is_where_small_spheres_pass_a_close_packed_layer():
    bed, _ = close_packed_bed()
    assert btr.validate(bed).ok
    below, above = apollonian_fractions((6.4, 6.5), n_small=150)
    assert below == 0.0  # 6.4 < 3 + 2 sqrt 3: every small sphere stays on top
    assert above > 0.5   # 6.5 > 3 + 2 sqrt 3: they fall through the triangles


def test_paper_command_writes_figure_one(tmp_path, capsys):
    assert main(["paper", "fig1", "--outdir", str(tmp_path)]) == 0
    assert (tmp_path / "fig1_algorithm.png").exists()
