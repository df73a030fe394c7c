"""Tests of ``btr bench --commands``: the whole commands timed in fresh
interpreters (here only the quick ones; the real run is manual)."""
import json
import subprocess
import sys

import pytest

from btr import bench
from btr.errors import ConfigurationError


def test_the_quick_commands_are_timed():
    lines = []
    result = bench.run_command_benchmark(repeats=1, keys=["import", "help"], log=lines.append)
    assert [record["key"] for record in result["commands"]] == ["help", "import"]
    for record in result["commands"]:
        assert len(record["runs"]) == len(record["cpu_runs"]) == 1
        assert record["seconds"] > 0 and record["cpu_seconds"] > 0
        assert record["target"] in (0.3, 0.5)
        assert record["ok"] == (record["seconds"] <= record["target"])
        assert record["deposit_seconds"] is None and record["deposit_cpu_seconds"] is None
    assert len(lines) == 2 and "btr --help" in lines[0]
    assert len(result["parameters"]["load_average"]) == 3
    table = bench.format_command_table(result)
    assert "`btr --help`" in table and '`python -c "import btr"`' in table
    json.dumps(result)


def test_every_command_of_the_issue_is_listed():
    commands = {entry[1] for entry in bench.COMMANDS}
    assert "btr box --dim 3 -n 100000 --width 100 --radius 1 --periodic --no-png" in commands
    assert "btr box -n 1000000 --width 10000 --radius 1 --no-png" in commands
    # each deposit timed beside its command is the command's own deposit
    for key, _, argv, _, deposit in bench.COMMANDS:
        if deposit is not None:
            dim, width, periodic, n, radius = deposit
            assert argv[argv.index("-n") + 1] == str(n)
            assert float(argv[argv.index("--width") + 1]) == width
            assert ("--periodic" in argv) == periodic
            assert ("--dim" in argv and argv[argv.index("--dim") + 1] == "3") == (dim == 3)


def test_unknown_keys_and_a_failing_command_are_errors(monkeypatch):
    with pytest.raises(ConfigurationError, match="unknown command key"):
        bench.run_command_benchmark(repeats=1, keys=["nothing"])
    with pytest.raises(ConfigurationError):
        bench.run_command_benchmark(repeats=0, keys=["import"])
    monkeypatch.setattr(bench, "COMMANDS", (("bad", "a failing command", ["-c", "raise SystemExit(3)"],
                                             None, None),))
    with pytest.raises(RuntimeError, match="status 3"):
        bench.run_command_benchmark(repeats=1)


def test_the_cli_option_is_there():
    result = subprocess.run([sys.executable, "-m", "btr.cli", "bench", "--help"],
                            capture_output=True, text=True, check=True)
    assert "--commands" in result.stdout
