"""btr.sweep on real engines: a Dask LocalCluster of two worker processes,
and a process pool; the packings are the same bits as in this process."""
import concurrent.futures
import logging
import os

import numpy as np
import pytest

import btr
from btr.cli import main
from btr.sweep import Sweep, read_results

distributed = pytest.importorskip("distributed")

SPEC = {"command": "box", "fixed": {"width": 12, "radius": 1.0},
        "grid": {"n": [30, 60], "seed": [1, 2]}}


def _same_packings(a, b, rows):
    for row in rows:
        one, two = btr.load(a / row["file"]), btr.load(b / row["file"])
        assert np.array_equal(one.positions, two.positions)
        assert np.array_equal(one.supports, two.supports)


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.ERROR)
    with distributed.Client(cluster) as client:
        yield client
    cluster.close()


def test_local_cluster_of_two_workers(client, tmp_path):
    workers = client.scheduler_info()["workers"]
    assert len(workers) == 2
    # the cases run in the workers' processes, not here
    pids = set(client.run(os.getpid).values())
    assert len(pids) == 2 and os.getpid() not in pids
    sweep = Sweep(SPEC)
    rows = sweep.run(tmp_path / "dask", executor=client.get_executor())
    assert [r["status"] for r in rows] == ["done"] * 4
    assert [(r["count"], r["seed"], r["n"]) for r in rows] == [
        (30, 1, 30), (30, 2, 30), (60, 1, 60), (60, 2, 60)]
    assert read_results(tmp_path / "dask") == rows
    serial = Sweep(SPEC).run(tmp_path / "serial")
    keep = [c for c in rows[0] if c != "wall_s"]
    assert [{c: r[c] for c in keep} for r in rows] == [{c: r[c] for c in keep} for r in serial]
    _same_packings(tmp_path / "dask", tmp_path / "serial", rows)
    again = Sweep(SPEC)
    again.run(tmp_path / "dask", executor=client.get_executor())
    assert again.last_run_skipped == 4


def test_a_failing_case_on_a_worker(client, tmp_path):
    spec = {"command": "box", "fixed": {"radius": 1.0, "n": 10},
            "grid": {"width": [1.0, 12.0]}}
    rows = Sweep(spec).run(tmp_path, executor=client.get_executor())
    assert [r["status"] for r in rows] == ["failed", "done"]
    assert "narrower" in rows[0]["error"] or "width" in rows[0]["error"]


def test_cli_scheduler_address(client, tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('command = "heap"\n[fixed]\nn = 300\n[grid]\nseed = [1, 2]\n')
    code = main(["sweep", str(spec), "-o", str(tmp_path / "out"),
                 "--scheduler", client.scheduler.address, "-q"])
    assert code == 0
    rows = read_results(tmp_path / "out")
    assert [r["status"] for r in rows] == ["done", "done"]
    assert all(r["angle_of_repose_deg"] is not None for r in rows)
    assert main(["sweep", str(spec), "-o", str(tmp_path / "x"), "--scheduler",
                 client.scheduler.address, "--workers", "2"]) == 2
    assert "--workers is for the local cluster" in capsys.readouterr().err


def test_process_pool_executor(tmp_path):
    spec = dict(SPEC, grid={"n": [30], "seed": [1, 2]})
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        rows = Sweep(spec).run(tmp_path / "pool", executor=pool)
    assert [r["status"] for r in rows] == ["done", "done"]
    Sweep(spec).run(tmp_path / "serial")
    _same_packings(tmp_path / "pool", tmp_path / "serial", rows)


def test_cli_starts_its_own_local_cluster(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('command = "box"\n[fixed]\nwidth = 12\nn = 20\n[grid]\nseed = [1, 2]\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--workers", "2", "-q"]) == 0
    assert [r["status"] for r in read_results(tmp_path / "out")] == ["done", "done"]
