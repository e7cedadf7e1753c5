"""Batch jobs on a real Dask cluster (a scheduler and two workers on loopback, started here):
a 100,000-run sweep equals the in-process one exactly, a worker killed mid-job loses no result,
cancel withdraws the job's tasks, and the server and the CLI use the cluster when told to."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

from app.cluster import DaskBatch
from app.jobs import expand
from flexarm_core import Scenario, batch_metrics

ROOT = Path(__file__).resolve().parents[2]
BASE = Scenario().replace(duration=1.0)  # 501 samples a run: 100k runs in seconds
# 1000 tip masses x 100 friction levels, grid: the shape of a Monte Carlo robustness study
SWEEP = {"plant.tip_mass": [round(0.01 + i * 1e-4, 6) for i in range(1000)],
         "plant.coulomb_friction": [round(0.005 + j * 4e-4, 6) for j in range(100)]}


def local_metrics(scenarios, chunk=4096):
    out = []
    for i in range(0, len(scenarios), chunk):
        out.extend(batch_metrics(scenarios[i : i + chunk]))
    return out


def sweep_scenarios():
    return expand(BASE, SWEEP, "grid", 100_000)


def test_100k_sweep_on_two_workers_equals_the_local_run(dask_cluster):
    from distributed import get_task_stream

    scenarios = sweep_scenarios()
    assert len(scenarios) == 100_000
    batch = DaskBatch(dask_cluster.address, chunk=5000)
    seen: list[int] = []
    try:
        with get_task_stream(batch.client()) as ts:
            got = batch.run(scenarios, progress=seen.append)
        workers = {t["worker"] for t in ts.data if str(t["key"]).startswith("flexarm-")}
    finally:
        batch.close()
    assert got is not None and len(got) == 100_000
    assert sum(seen) == 100_000 and len(seen) == 20  # progress chunk by chunk
    assert len(workers) == 2  # both workers computed
    ref = local_metrics(scenarios)
    assert got == ref  # every metric of every run, exactly
    # and they are physics, not placeholders: heavier payload, larger peak error
    light = got[0]["max_abs_error"]
    heavy = got[99_000]["max_abs_error"]
    assert 0 < light < heavy < 1.0


def test_a_worker_killed_mid_job_loses_no_result(dask_cluster):
    scenarios = sweep_scenarios()[:40_000]
    batch = DaskBatch(dask_cluster.address, chunk=1000)
    client = batch.client()
    out: dict[str, object] = {}
    done: list[int] = []

    th = threading.Thread(target=lambda: out.update(r=batch.run(scenarios, progress=done.append)))
    th.start()
    victim = None
    deadline = time.monotonic() + 240
    try:
        # kill a worker while it is computing one of our chunks, after some chunks finished
        while time.monotonic() < deadline and victim is None:
            busy = {w: ks for w, ks in client.processing().items()
                    if any(str(k).startswith("flexarm-") for k in ks)}
            if sum(done) >= 2000 and len(busy) == 2:
                victim = sorted(busy)[0]
                pid = dask_cluster.worker_pid_of(victim, client)
                os.kill(pid, signal.SIGKILL)
                break
            time.sleep(0.02)
        assert victim is not None, "never saw both workers busy"
        th.join(600)
        assert not th.is_alive()
        assert victim not in client.scheduler_info()["workers"]
    finally:
        batch.close()
    assert sum(done) == 40_000  # every chunk finished, the dead worker's on the survivor
    assert out["r"] == local_metrics(scenarios)


def test_cancel_withdraws_the_jobs_tasks(dask_cluster):
    long = [BASE.replace(**{"duration": 20.0, "plant.tip_mass": 0.01 + i * 1e-5}) for i in range(20_000)]
    batch = DaskBatch(dask_cluster.address, chunk=500)
    client = batch.client()
    stop = threading.Event()
    done: list[int] = []

    def on_progress(n: int) -> None:
        done.append(n)
        stop.set()  # cancel as soon as the first chunk is in

    try:
        got = batch.run(long, cancel=stop, progress=on_progress)
        assert got is None and 0 < sum(done) < 20_000

        def ours() -> int:
            tasks = client.run_on_scheduler(
                lambda dask_scheduler: [str(k) for k in dask_scheduler.tasks])
            return sum(1 for k in tasks if k.startswith("flexarm-"))

        deadline = time.monotonic() + 60
        while ours() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert ours() == 0  # nothing of the job is left queued or kept on the cluster
    finally:
        batch.close()


def test_the_server_runs_batch_jobs_on_the_cluster(dask_cluster):
    from tests.support.servers import live_server

    body = {"base": {"duration": 1.0},
            "sweep": {"plant.tip_mass": [0.02 + i * 1e-4 for i in range(3000)]}}
    with live_server(dask_scheduler=dask_cluster.address, dask_chunk=250) as srv:
        r = httpx.post(f"{srv.url}/api/v1/batch", json=body, timeout=30)
        assert r.status_code == 202, r.text
        jid = r.json()["id"]
        progress = []
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            s = httpx.get(f"{srv.url}/api/v1/batch/{jid}", timeout=30).json()
            progress.append(s["done"])
            if s["status"] != "running":
                break
            time.sleep(0.05)
        assert s["status"] == "done" and s["done"] == s["total"] == 3000
        assert progress == sorted(progress)  # progress only goes up
        from distributed import Client

        with Client(dask_cluster.address, set_as_default=False) as c:
            # the cluster did the work: its workers hold numba-compiled flexarm by now
            assert all(c.run(lambda: "flexarm_core.simulator" in sys.modules).values())
        ref = local_metrics(expand(Scenario().replace(duration=1.0),
                                   {"plant.tip_mass": body["sweep"]["plant.tip_mass"]}, "grid", 3000))
        assert [row["metrics"] for row in s["results"]] == ref


def test_the_cli_batch_with_scheduler_equals_the_local_cli(dask_cluster, tmp_path):
    spec = {"base": {"duration": 1.0},
            "sweep": {"plant.tip_mass": [0.02, 0.05, 0.08], "controller.outer_pole": [8.0, 12.0]},
            "mode": "grid"}
    f = tmp_path / "sweep.json"
    f.write_text(json.dumps(spec))
    cli = [sys.executable, "-m", "app", "batch", str(f)]
    env = {**os.environ, "FLEXARM_DASK_SCHEDULER": ""}
    local = subprocess.run([*cli, "-o", str(tmp_path / "local.csv")], capture_output=True, text=True,
                           timeout=300, cwd=ROOT, env=env)
    assert local.returncode == 0, local.stderr
    remote = subprocess.run([*cli, "--scheduler", dask_cluster.address, "-o", str(tmp_path / "dask.csv")],
                            capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    assert remote.returncode == 0, remote.stderr
    assert dask_cluster.address in remote.stderr  # it says where it ran
    a = (tmp_path / "local.csv").read_text()
    b = (tmp_path / "dask.csv").read_text()
    assert a == b and len(list(csv.DictReader(io.StringIO(a)))) == 6
