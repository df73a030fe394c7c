"""The README's Python example runs as written (smoke test)."""
import pathlib
import re

import pytest

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.skipif(not README.exists(), reason="README not next to the tests")
def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has a Python example"
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    assert (tmp_path / "heap.npz").exists() and (tmp_path / "heap.png").exists()
    assert namespace["packing"].n == 25_000
    import numpy as np

    assert np.array_equal(namespace["again"].positions, namespace["packing"].positions)


@pytest.mark.skipif(not README.exists(), reason="README not next to the tests")
def test_readme_3d_example_runs_and_measures_the_rule(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 2, "the README has a 3D example"
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(blocks[1], "README.md", "exec"), namespace)
    assert (tmp_path / "bed.png").stat().st_size > 1000
    from btr.analysis import bulk_summary

    summary = bulk_summary(namespace["bed"].packing)
    assert abs(summary["packing_fraction_bulk"] - 0.582) < 0.004
    assert abs(summary["mean_contacts_bulk"] - 6.0) < 0.05
