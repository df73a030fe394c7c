"""btr.analysis.info: the summary that ``btr info`` prints."""
import json

import numpy as np
import pytest

import btr
from btr.analysis import bulk_summary, info
from btr.cli import main
from btr.packing import Packing


def test_info_is_what_the_command_prints(small_heap, tmp_path, capsys):
    path = tmp_path / "heap.npz"
    small_heap.save(path)
    for margin in (None, 2.0):
        argv = ["info", str(path), "--json"] + ([] if margin is None else ["--margin", "2"])
        assert main(argv) == 0
        printed = json.loads(capsys.readouterr().out)
        summary = info(small_heap) if margin is None else info(small_heap, margin)
        assert printed == json.loads(json.dumps(summary))
        assert printed["bulk_margin_diameters"] == (5.0 if margin is None else 2.0)
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert f"{'n':26s} {small_heap.n}" in text.splitlines()


def test_info_fields(small_heap):
    summary = info(small_heap, margin_diameters=3.0)
    radii = small_heap.radii
    assert summary["n"] == small_heap.n and summary["dim"] == 2
    assert summary["container"] == {"kind": "open"}
    assert summary["radius_min"] == radii.min() and summary["radius_max"] == radii.max()
    assert summary["radius_classes"] is None   # eq. (1): more than eight distinct radii
    top = small_heap.positions[:, 1] + radii
    assert summary["extent"]["height"] == top.max()
    assert summary["surface_particles"] == int(small_heap.surface.sum()) > 0
    assert {k: summary[k] for k in bulk_summary(small_heap, 3.0)} == bulk_summary(
        small_heap, 3.0)


def test_info_of_an_empty_and_of_a_two_class_packing():
    empty = Packing(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2), dtype=np.int64),
                    {"container": btr.Box(10.0).to_dict()})
    summary = info(empty)
    assert summary["n"] == 0 and summary["radius_min"] is None and "extent" not in summary
    pair = Packing([[1.0, 1.0], [2.5, 0.5]], np.array([1.0, 0.5]), np.full((2, 2), -2),
                   {"container": btr.Box(10.0).to_dict(), "seed": 4})
    summary = info(pair)
    assert summary["radius_classes"] == 2 and summary["seed"] == 4
    assert summary["extent"]["x"] == [0.0, 3.0]
    with pytest.raises(btr.ConfigurationError, match=">= 0"):
        info(pair, margin_diameters=-1.0)
