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
