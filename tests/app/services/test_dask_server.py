"""The service's default engine on a real server: ``ttw serve`` starts its own Dask LocalCluster
(TTW_JOB_ENGINE unset: dask), a diagnosis runs on its worker processes, and when the server is
SIGKILLed mid-job its workers leave with it and the next start marks the job failed."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
from helpers import LiveServer, start_server

pytest.importorskip("distributed")


def _request(port: int, method: str, path: str, body=None, timeout: float = 60.0):
    return LiveServer(port).request(method, path, body, timeout=timeout)


def _start(tmp: Path) -> tuple[subprocess.Popen, int]:
    proc, srv = start_server(tmp, ["uvicorn", "app.main:app"], startup_timeout_s=90, TTW_DASK_WORKERS="2")
    return proc, srv.port


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
                children.setdefault(ppid, []).append(int(entry))
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to list child processes")
def test_the_default_server_runs_a_diagnosis_on_its_own_cluster_and_a_killed_servers_job_fails_at_restart(tmp_path):
    proc, port = _start(tmp_path)
    try:
        status, health = _request(port, "GET", "/health")
        assert status == 200
        status, study = _request(port, "POST", "/studies/steer_damping_mismatch/load", {})
        assert status == 201, study
        body = {"vehicle_id": study["vehicle_id"], "effects": [], "recalibrate": ["steer_damping_Nms_per_rad"]}
        # three of the study's logs: the path through the cluster is the same, the fits fewer
        status, acc = _request(port, "POST", "/diagnoses", {**body, "log_ids": study["log_ids"][:3]})
        assert status == 202, acc
        deadline = time.monotonic() + 240
        while (job := _request(port, "GET", f"/jobs/{acc['job_id']}")[1])["state"] in ("queued", "running"):
            assert time.monotonic() < deadline, job
            time.sleep(0.2)
        assert job["state"] == "succeeded", job
        workers = [p for p in _descendants(proc.pid)
                   if "spawn_main" in open(f"/proc/{p}/cmdline").read().replace("\0", " ")]
        assert len(workers) >= 2, "no Dask worker processes under the server"
        # a second diagnosis (other candidates), killed with the server while it runs
        status, acc2 = _request(port, "POST", "/diagnoses", {**body, "recalibrate": ["castor_trail_m"]})
        assert status == 202, acc2
        deadline = time.monotonic() + 60
        while _request(port, "GET", f"/jobs/{acc2['job_id']}")[1]["state"] != "running":
            assert time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait(timeout=20)
    deadline = time.monotonic() + 20
    while (alive := [w for w in workers if _alive(w)]) and time.monotonic() < deadline:
        time.sleep(0.25)
    assert not alive, f"Dask worker processes {alive} outlived the killed server"
    proc, port = _start(tmp_path)
    try:
        status, job = _request(port, "GET", f"/jobs/{acc2['job_id']}")
        assert status == 200 and job["state"] == "failed", job
        assert job["error"]["status_code"] == 503 and "interrupted" in job["error"]["detail"], job
        # and the finished one is still there with its result
        assert _request(port, "GET", f"/jobs/{acc['job_id']}")[1]["state"] == "succeeded"
    finally:
        proc.terminate()
        proc.wait(timeout=30)
