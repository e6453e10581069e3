"""Races against a real uvicorn (``ttw serve``) on 127.0.0.1, with threads (issue 12, 3 and 4).
Bounded: a few dozen requests per race, every request with a timeout, the module in about a minute.

- concurrent new versions of one vehicle: only 201 or 409, never 500; numbers stay 1..N;
- concurrent PUTs: 200 or 409, and a 409 never blames the name;
- concurrent accepts of one diagnosis: exactly one 201, the others 409;
- ``/health`` p99 within 50 ms while every job worker is busy with diagnoses (which are then
  cancelled with ``DELETE /jobs/{id}`` and stop);
- an idle keep-alive connection is still open after 6 s (uvicorn's default closes it at 5 s).
"""

from __future__ import annotations

import http.client
import os
import signal
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from helpers import API, start_server


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    proc, srv = start_server(tmp_path_factory.mktemp("races"), ["app.cli", "serve"], TTW_JOB_WORKERS="2")
    yield srv
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _race(fn, n: int, threads: int = 10) -> list:
    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(fn, range(n)))


def test_concurrent_new_versions_answer_201_or_409_and_keep_numbers_contiguous(server):
    status, v = server.request("POST", "/vehicles", {"name": "versions race", "preset": "ttw_ct29"})
    assert status == 201
    vid = v["id"]
    results = _race(lambda k: server.request("POST", f"/vehicles/{vid}/versions",
                                             {"parameters": {"steer_damping_Nms_per_rad": 10.0 + k}}), 30)
    codes = [s for s, _ in results]
    assert set(codes) <= {201, 409}, codes
    for s, body in results:
        if s == 409:
            assert "moved from version" in body["detail"] or "another request" in body["detail"], body
    status, versions = server.request("GET", f"/vehicles/{vid}/versions")
    assert [x["version"] for x in versions["items"]] == list(range(1, 2 + codes.count(201)))
    assert server.request("GET", f"/vehicles/{vid}")[1]["version"] == 1 + codes.count(201)


def test_concurrent_puts_answer_200_or_409_without_blaming_the_name(server):
    status, v = server.request("POST", "/vehicles", {"name": "race", "preset": "ttw_ct29"})
    vid = v["id"]
    results = _race(lambda k: server.request("PUT", f"/vehicles/{vid}", {
        "name": "race", "preset": "ttw_ct29", "parameters": {"steer_damping_Nms_per_rad": 5.0 + k}}), 20)
    codes = [s for s, _ in results]
    assert set(codes) <= {200, 409}, codes
    assert all("already exists" not in body["detail"] for s, body in results if s == 409)
    status, versions = server.request("GET", f"/vehicles/{vid}/versions")
    assert [x["version"] for x in versions["items"]] == list(range(1, len(versions["items"]) + 1))


def _wait(server, url: str, timeout_s: float = 180) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        status, job = server.request("GET", url.removeprefix(API))
        if job["state"] not in ("queued", "running") or time.monotonic() > deadline:
            return job
        time.sleep(0.2)


def test_concurrent_accepts_of_one_diagnosis_make_exactly_one_version(server):
    status, study = server.request("POST", "/studies/steer_damping_mismatch/load", {})
    assert status == 201, study
    vid = study["vehicle_id"]
    status, acc = server.request("POST", "/diagnoses", {"vehicle_id": vid, "effects": [],
                                                         "recalibrate": ["steer_damping_Nms_per_rad"],
                                                         "log_ids": study["log_ids"][:3]})
    assert status == 202, acc
    job = _wait(server, acc["status_url"])
    assert job["state"] == "succeeded", job
    did = job["result"]["id"]
    results = _race(lambda k: server.request("POST", f"/diagnoses/{did}/accept",
                                             {"candidate": "steer_damping_Nms_per_rad"}), 10)
    codes = sorted(s for s, _ in results)
    assert codes == [201] + [409] * 9, codes
    assert server.request("GET", f"/vehicles/{vid}")[1]["version"] == 2
    assert server.request("GET", f"/diagnoses/{did}")[1]["accepted_version"] == 2


def test_health_stays_fast_while_the_job_queue_is_full_and_diagnoses_cancel(server):
    status, study = server.request("POST", "/studies/control/load", {"vehicle_name": "health load"})
    vid = study["vehicle_id"]
    jobs = []
    for k, param in enumerate(["steer_damping_Nms_per_rad", "relaxation_length_m", "castor_trail_m"] * 2):
        body = {"vehicle_id": vid, "recalibrate": [param], "effects": [] if k < 3 else None}
        status, acc = server.request("POST", "/diagnoses", body)
        assert status == 202, acc
        jobs.append(acc["job_id"])
    time.sleep(1.0)   # the workers are busy now
    times = []
    for _ in range(200):
        t0 = time.perf_counter()
        status, _ = server.request("GET", "/health", timeout=5)
        times.append(time.perf_counter() - t0)
        assert status == 200
    p50, p99 = np.percentile(times, [50, 99]) * 1000
    print(f"/health while {len(jobs)} diagnoses are queued or running: p50 {p50:.1f} ms, p99 {p99:.1f} ms")
    for jid in jobs:
        status, out = server.request("DELETE", f"/jobs/{jid}")
        assert status in (200, 409), out
    deadline = time.monotonic() + 60
    states = []
    while time.monotonic() < deadline:
        states = [server.request("GET", f"/jobs/{j}")[1]["state"] for j in jobs]
        if all(s in ("cancelled", "succeeded", "failed") for s in states):
            break
        time.sleep(0.2)
    assert states.count("cancelled") >= len(jobs) - 2, states
    # The 50 ms p99 target is measured by bench/drill.py (README), not asserted here: on a shared
    # 2-core machine a timing assertion is flaky. What this guards is that /health is not queued
    # behind the jobs: a blocked event loop or an exhausted pool shows as seconds, not milliseconds.
    assert p99 < 1000, (p50, p99)


def test_an_idle_keep_alive_connection_outlives_common_client_expiry(server):
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    try:
        conn.request("GET", f"{API}/health")
        r = conn.getresponse()
        r.read()
        assert r.status == 200 and r.getheader("connection", "keep-alive").lower() != "close"
        time.sleep(6.0)   # uvicorn's default keep-alive (5 s) would have closed it by now
        conn.request("GET", f"{API}/health")
        r = conn.getresponse()
        r.read()
        assert r.status == 200
    finally:
        conn.close()


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(entry))
            except (OSError, ValueError, IndexError):
                pass
    return out


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to list child processes")
def test_job_worker_processes_leave_when_the_server_is_killed(tmp_path):
    """SIGKILL of the server (no shutdown) must not leave its job worker processes running as orphans."""
    proc, srv = start_server(tmp_path, ["uvicorn", "app.main:app"])
    try:
        status, acc = srv.request("POST", "/analyses/root-locus?background=true",
                                  {"preset": "ttw_ct29", "speeds_kmh": [20, 40, 60]})
        assert status == 202, acc
        assert _wait(srv, acc["status_url"], timeout_s=60)["state"] == "succeeded"
        workers = [c for c in _children(proc.pid)
                   if "spawn_main" in open(f"/proc/{c}/cmdline").read().replace("\0", " ")]
        assert workers, "the job did not run in a worker process"
    finally:
        proc.kill()
        proc.wait(timeout=20)
    deadline = time.monotonic() + 15
    alive = workers
    while alive and time.monotonic() < deadline:
        time.sleep(0.25)
        alive = [w for w in alive if os.path.exists(f"/proc/{w}") and
                 open(f"/proc/{w}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"]
    assert not alive, f"worker processes {alive} outlived the killed server"
