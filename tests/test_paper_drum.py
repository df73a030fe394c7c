"""Fig. 13 (the drum) from a small run: the picture is written and the
measurements are those of the final packing."""
import btr.paper as paper


def test_paper_drum_figure13_small(tmp_path):
    target = tmp_path / "fig13.png"
    measured = paper.figure13(target, n=600, revolutions=2, steps_per_revolution=10)
    assert target.stat().st_size > 10_000
    assert measured["n"] == 600 and measured["steps"] == 20
    assert len(measured["segregation_index"]) == 3   # after the fill and each revolution
    assert 0.0 < measured["surface_angle_deg"] < 90.0
    assert "fig13" in paper.FIGURES
