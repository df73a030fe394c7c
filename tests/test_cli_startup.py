"""Start-up: ``import btr`` and the ``btr`` parser load no heavy module;
every public name still resolves (lazily); rerun finds the applications'
operations by name."""
import json
import subprocess
import sys

import pytest

import btr

HEAVY = ("numba", "scipy", "matplotlib")


def _modules_after(code):
    """The top-level modules loaded by ``code`` in a fresh interpreter."""
    script = code + "\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))\n"
    out = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True,
                         text=True).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def test_import_btr_loads_neither_numba_nor_scipy():
    loaded = _modules_after("import btr")
    assert not [name for name in loaded if name.split(".")[0] in HEAVY + ("numpy",)]
    assert not [name for name in loaded if name.startswith("btr.")]


def test_the_parser_and_help_load_no_numeric_module():
    loaded = _modules_after("import btr.cli\nbtr.cli.build_parser()")
    assert not [name for name in loaded if name.split(".")[0] in HEAVY + ("numpy",)]
    result = subprocess.run([sys.executable, "-m", "btr.cli", "--help"], capture_output=True,
                            text=True, check=False)
    assert result.returncode == 0 and "heap" in result.stdout


def test_a_public_name_loads_only_what_it_needs():
    loaded = _modules_after("import btr\nbtr.Box\nbtr.Monodisperse\nbtr.ConfigurationError")
    assert not [name for name in loaded if name.split(".")[0] in HEAVY]
    # a 3D run loads the 3D kernels only
    loaded = _modules_after("import btr\n"
                            "btr.Simulation(btr.PeriodicBox(4.0), dim=3).deposit(2, btr.Monodisperse(0.5))")
    assert "btr.backend.deposit3d" in loaded and "btr.backend.deposit2d" not in loaded
    assert "btr.neighbors" not in loaded and "btr.backend.coverage3d" not in loaded
    # Numba's probe for BLAS is skipped (backend/jit.py)
    assert "scipy.linalg" not in loaded


def test_numba_still_compiles_linear_algebra_after_the_kernels_load():
    code = ("import numpy as np\nimport btr.backend.jit\nimport numba\n"
            "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
            "assert dot(np.ones(3), np.ones(3)) == 3.0\n"
            "import scipy.linalg\nassert scipy.linalg.norm(np.ones(4)) == 2.0\n")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("name", btr.__all__)
def test_every_public_name_resolves(name):
    value = getattr(btr, name)
    assert value is not None
    assert name in dir(btr)


def test_unknown_names_still_raise_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'Nothing'"):
        btr.Nothing  # noqa: B018
    from btr import Simulation, stability  # noqa: F401  (the from-import form)


def test_rerun_imports_the_module_of_an_application_operation():
    code = ("import sys\nfrom btr.engine.operations import operation_class\n"
            "assert 'btr.applications.drum' not in sys.modules\n"
            "cls = operation_class('drum_rotation')\n"
            "assert cls.__module__ == 'btr.applications.drum', cls\n"
            "assert operation_class('powder_cycle').__module__ == 'btr.applications.powder'\n"
            "assert operation_class('no such operation') is None\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_trailing_comma_is_a_one_line_error(tmp_path):
    output = tmp_path / "h.npz"
    result = subprocess.run([sys.executable, "-m", "btr.cli", "heap", "-n", "100", "--radii",
                             "0.5,", "-o", str(output)], capture_output=True, text=True,
                            check=False)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "empty item" in result.stderr
    assert not output.exists()
