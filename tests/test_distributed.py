"""The distributed path a user with a cluster runs: ``trackopt sweep STUDY --scheduler tcp://...``.

A ``dask scheduler`` and two ``dask worker`` processes on the loopback address (free ports, no
dashboards); the study runs against them; one worker is killed (SIGKILL, no nanny to restart it)
once some cases have finished and others have not. Dask reschedules the lost tasks on the other
worker, and the case store must neither lose nor duplicate a case: every case appears in the table
exactly once, optimal, with the same numbers as a serial run in this process. The cases are tiny
(40 m climbs, 16 intervals, no warm starts, so each case's answer does not depend on the order the
cluster solved them in); the whole test takes about 30 s on 2 cores, and every process it starts is ended.
"""

from __future__ import annotations

import csv
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _problems import plane_climb

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow

BASE = plane_climb(slope_deg=5.0, goal_speed=None, intervals=16, name="tiny_climb")

STUDY = """
name = "distributed_tiny"
base = "base.toml"
[grid]
"soil.preset" = ["dry_sand", "dry_sandy_loam"]
"terrain.slope_deg" = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
[run]
warm_start = false
"""
N_CASES = 16
#: Kill a worker once this many cases are stored (and before all are).
KILL_AFTER = 3
TIMEOUT = 120.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env():
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _wait_for(predicate, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_sweep_on_a_cluster_survives_a_killed_worker(tmp_path):
    from dask.distributed import Client

    from trackopt.studies import load_study, run_study

    (tmp_path / "base.toml").write_text(BASE)
    study_file = tmp_path / "study.toml"
    study_file.write_text(STUDY)
    out = tmp_path / "cluster"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask_cmd = [sys.executable, "-m", "dask"]
    procs: list[subprocess.Popen] = []
    logs = []

    def start(args, name):
        log = open(tmp_path / f"{name}.log", "w")
        logs.append(log)
        p = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=_env(), cwd=tmp_path)
        procs.append(p)
        return p

    try:
        start(dask_cmd + ["scheduler", "--host", "127.0.0.1", "--port", str(port),
                          "--no-dashboard"], "scheduler")
        workers = [start(dask_cmd + ["worker", address, "--name", f"w{k}", "--nthreads", "1",
                                     "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                                     "--memory-limit", "0"], f"worker{k}")
                   for k in range(2)]
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)

        sweep = start([sys.executable, "-m", "trackopt", "sweep", str(study_file), "--out", str(out),
                       "--scheduler", address, "--no-progress"], "sweep")
        cases = out / "cases"

        def stored():
            return len(list(cases.glob("*.json"))) if cases.is_dir() else 0

        _wait_for(lambda: stored() >= KILL_AFTER or sweep.poll() is not None, TIMEOUT,
                  f"{KILL_AFTER} stored cases")
        n_at_kill = stored()
        workers[0].kill()
        workers[0].wait(timeout=30)
        assert n_at_kill < N_CASES, "every case had finished before the worker was killed"

        sweep.wait(timeout=TIMEOUT)
        sweep_log = (tmp_path / "sweep.log").read_text()
        assert sweep.returncode == 0, sweep_log
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:  # pragma: no cover
                pass
        for log in logs:
            log.close()

    rows = _rows(out / "results.csv")
    ids = [r["case_id"] for r in rows]
    assert len(rows) == N_CASES and len(set(ids)) == N_CASES, sweep_log
    assert len(list((out / "cases").glob("*.json"))) == N_CASES

    local = run_study(load_study(study_file), tmp_path / "local", serial=True, progress=False)
    by_id = {r["case_id"]: r for r in local}
    assert set(by_id) == set(ids)
    for r in rows:
        ref = by_id[r["case_id"]]
        assert r["status"] == ref["status"] == "optimal", (r, ref)
        for key in ("energy", "duration"):
            assert math.isclose(float(r[key]), float(ref[key]), rel_tol=1e-6), (key, r, ref)
