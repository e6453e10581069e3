"""The Dask job engine (issue 16, 1) on a real LocalCluster: 2 worker processes, one per module.

- a diagnosis of a shipped study through the REST API runs on the cluster (not in the service);
- a worker SIGKILLed mid-job: Dask runs the job again on the other worker, and it succeeds;
- a worker killed at every attempt: the job fails, saying that its workers died;
- a job left running when the service stopped is marked failed at the next start;
- ``parallel_map`` inside a Dask job spreads its pieces over both workers, in order; outside a
  Dask job it is a plain loop.

The service of each test connects to the module's cluster (``TTW_DASK_SCHEDULER``), so the
cluster's start (a few seconds) is paid once; the service's own LocalCluster (the default when no
scheduler is named) is started by ``test_dask_server.py``.
"""

from __future__ import annotations

import os
import signal
import sys
import time

import cloudpickle
import pytest

from helpers import API, wait_for_job

distributed = pytest.importorskip("distributed")

# The probes below run in the workers: ship them by value (the workers need not import this file).
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def cluster():
    cl, client = _start_cluster()
    yield cl, client
    client.close()
    cl.close()


def _start_cluster():
    """A LocalCluster of 2 worker processes (1 thread each) with the service's allowed failures, and a client."""
    import dask

    from app.services.jobs import DASK_ALLOWED_FAILURES

    with dask.config.set({"distributed.scheduler.allowed-failures": DASK_ALLOWED_FAILURES}):
        cl = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      scheduler_port=0, dashboard_address=None, silence_logs=40)
    return cl, distributed.Client(cl, set_as_default=False)


@pytest.fixture
def dask_client(make_client, cluster):
    cl, _ = cluster
    return make_client(job_engine="dask", dask_scheduler=cl.scheduler_address)


def _diagnosis(client, study: str = "steer_damping_mismatch", n_logs: int | None = None, **body) -> str:
    """Start a diagnosis of a shipped study (of its first ``n_logs`` logs when given); the job's id."""
    loaded = client.post(f"{API}/studies/{study}/load", json={})
    assert loaded.status_code == 201, loaded.text
    if n_logs is not None:
        body["log_ids"] = loaded.json()["log_ids"][:n_logs]
    r = client.post(f"{API}/diagnoses", json={"vehicle_id": loaded.json()["vehicle_id"], "effects": [],
                                              "recalibrate": ["steer_damping_Nms_per_rad"], **body})
    assert r.status_code == 202, r.text
    return r.json()["job_id"]


def _worker_running(dask_client_, key: str, timeout_s: float = 60.0) -> str:
    """The address of the worker processing ``key`` (waits until one is)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for address, keys in dask_client_.processing().items():
            if key in keys:
                return address
        time.sleep(0.05)
    raise AssertionError(f"no worker is processing {key}")


def _kill(dask_client_, address: str, timeout_s: float = 60.0) -> None:
    """SIGKILL the worker process at ``address`` and wait until the scheduler has let it go."""
    pid = dask_client_.run(os.getpid, workers=[address])[address]
    os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + timeout_s
    while address in dask_client_.scheduler_info(n_workers=-1)["workers"]:
        assert time.monotonic() < deadline, f"the scheduler still lists the killed worker {address}"
        time.sleep(0.05)


def _wait_workers(dask_client_, n: int = 2, timeout_s: float = 60.0) -> None:
    dask_client_.wait_for_workers(n, timeout=timeout_s)


@pytest.mark.slow
def test_a_diagnosis_through_the_rest_api_runs_on_the_cluster(dask_client, cluster):
    """Slow set; the default run checks the same (a diagnosis through the REST API, on a worker of the
    cluster, stored like one run locally) on the job that survives its worker's death, below."""
    _, dc = cluster
    job_id = _diagnosis(dask_client, n_logs=3)
    worker = _worker_running(dc, f"ttw-job-{job_id}")
    assert worker in dc.scheduler_info(n_workers=-1)["workers"]
    job = wait_for_job(dask_client, f"{API}/jobs/{job_id}", timeout_s=240)
    assert job["state"] == "succeeded", job
    result = job["result"]
    assert result["verdict"] and [c["name"] for c in result["candidates"]] == ["steer_damping_Nms_per_rad"]
    # the diagnosis is stored and cached like one run locally
    assert dask_client.get(f"{API}/diagnoses/{result['id']}").status_code == 200


def _pieces_on(dask_client_) -> dict[str, int]:
    """Tasks each worker has run so far (its log of finished task keys)."""
    def count(dask_worker) -> int:
        return sum(1 for entry in dask_worker.state.log if len(entry) > 2 and entry[2] == "memory")
    return dask_client_.run(count)


def test_a_parameter_study_through_the_rest_api_spreads_its_points_over_both_workers(make_client, cluster):
    cl, dc = cluster
    _wait_workers(dc)
    client = make_client(job_engine="dask", dask_scheduler=cl.scheduler_address, short_job_s=1e-9)
    before = _pieces_on(dc)
    body = {"preset": "ttw_ct29", "kind": "grid", "modes": ["weave", "wobble"],
            "speeds_kmh": {"start": 20, "stop": 120, "step": 10},
            "grid": [{"parameter": "castor_trail_m", "start": 0.005, "stop": 0.06, "num": 6},
                     {"parameter": "steer_damping_Nms_per_rad", "start": 0, "stop": 40, "num": 5}]}
    r = client.post(f"{API}/parameter-studies", json=body)
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=240)
    assert job["state"] == "succeeded", job
    grid = job["result"]["grid"]
    assert grid["shape"] == [6, 5] and len(grid["points"]) == 30
    after = _pieces_on(dc)
    ran = {w: after[w] - before.get(w, 0) for w in after}
    # the job's own task plus its pieces (chunks of grid points), on both workers: not one job on one
    assert len(ran) == 2 and all(n >= 1 for n in ran.values()) and sum(ran.values()) >= 3, ran


def test_a_job_survives_the_death_of_its_worker(dask_client, cluster):
    _, dc = cluster
    _wait_workers(dc)
    job_id = _diagnosis(dask_client, "control", n_logs=4)
    first = _worker_running(dc, f"ttw-job-{job_id}")
    deadline = time.monotonic() + 60
    while dask_client.get(f"{API}/jobs/{job_id}").json()["state"] != "running" and time.monotonic() < deadline:
        time.sleep(0.05)
    before = dask_client.get(f"{API}/jobs/{job_id}").json()
    assert before["state"] == "running", before
    killed_at = time.time()
    _kill(dc, first)
    job = wait_for_job(dask_client, f"{API}/jobs/{job_id}", timeout_s=240)
    assert job["state"] == "succeeded", job
    # the second attempt restarted the job (its start time is after the kill)
    from datetime import datetime
    assert datetime.fromisoformat(job["started_at"].replace("Z", "+00:00")).timestamp() > killed_at - 0.5, job
    # and its result is the diagnosis asked for, stored and cached like one run locally
    result = job["result"]
    assert result["verdict"] and [c["name"] for c in result["candidates"]] == ["steer_damping_Nms_per_rad"]
    assert dask_client.get(f"{API}/diagnoses/{result['id']}").status_code == 200
    _wait_workers(dc)


@pytest.mark.slow
def test_a_job_whose_workers_keep_dying_fails_and_says_so(make_client):
    """Slow set (about 15 s of worker time with its own cluster); the default run keeps the one-death case,
    ``test_a_job_survives_the_death_of_its_worker``. On a cluster of its own: a nanny whose worker is SIGKILLed again while it restarts may give up (seen on
    the loaded two-core machine, 2026-12-25: one of the two workers never came back within 60 s), which would
    leave the module's cluster one worker short for the tests after this one."""
    from app.services.jobs import DASK_ALLOWED_FAILURES

    cl, dc = _start_cluster()
    try:
        client = make_client(job_engine="dask", dask_scheduler=cl.scheduler_address)
        _wait_workers(dc)
        job_id = _diagnosis(client, "hidden_rider_lean")
        key = f"ttw-job-{job_id}"
        for _ in range(DASK_ALLOWED_FAILURES + 1):
            _kill(dc, _worker_running(dc, key))
        job = wait_for_job(client, f"{API}/jobs/{job_id}", timeout_s=120)
        assert job["state"] == "failed", job
        assert job["error"]["status_code"] == 500
        assert "died" in job["error"]["detail"] and str(DASK_ALLOWED_FAILURES + 1) in job["error"]["detail"]
    finally:
        dc.close()
        cl.close()


def test_a_job_left_running_by_a_stopped_service_is_failed_at_the_next_start(make_client, make_settings, cluster):
    from app.db.base import utcnow
    from app.db.models import Job
    from app.db.session import create_database

    cl, _ = cluster
    settings = make_settings(job_engine="dask", dask_scheduler=cl.scheduler_address)
    db = create_database(settings.resolved_database_url)
    with db.session() as s:
        s.add(Job(id="f" * 32, kind="diagnosis", state="running", progress=0.4, request={}, owner="gone:1:x",
                  heartbeat_at=utcnow(), created_at=utcnow()))
        s.commit()
    db.dispose()
    client = make_client(settings)
    job = client.get(f"{API}/jobs/{'f' * 32}").json()
    assert job["state"] == "failed" and job["error"]["status_code"] == 503, job
    assert "interrupted" in job["error"]["detail"]


def _pid(x: int) -> tuple[int, int]:
    time.sleep(0.2)
    return x, os.getpid()


def _spread(n: int) -> list[tuple[int, int]]:
    from app.services.parallel import parallel_map

    seen = []
    out = parallel_map(_pid, range(n), progress=seen.append)
    assert seen[-1] == 1.0 and len(seen) == n
    return out


def test_parallel_map_spreads_a_jobs_pieces_over_the_workers_and_keeps_their_order(cluster):
    _, dc = cluster
    _wait_workers(dc)
    out = dc.submit(_spread, 12, pure=False).result(timeout=120)
    assert [x for x, _ in out] == list(range(12))
    assert len({pid for _, pid in out}) == 2, out    # both workers took pieces
    # outside a Dask task: a plain loop in this process
    from app.services.parallel import parallel_map

    assert parallel_map(_pid, range(3)) == [(k, os.getpid()) for k in range(3)]


def _marked(args: tuple[str, int]) -> int:
    """A piece that takes 0.5 s and leaves a file behind when it ran to its end."""
    folder, x = args
    time.sleep(0.5)
    with open(os.path.join(folder, f"piece-{x}"), "w"):
        pass
    return x


def test_a_cancelled_parallel_map_stops_its_pieces(cluster, tmp_path):
    """Counted, not timed: the pieces that ran leave a file each; after the cancellation at the first
    completion at most the pieces already running (2 slots: 2 workers x 1 thread, the calling task having
    left its own) and the few started before the scheduler took the cancel may finish, out of 40."""
    _, dc = cluster
    folder = str(tmp_path)

    def run() -> int:
        from app.services.jobs import JobCancelled
        from app.services.parallel import parallel_map

        calls = []

        def progress(f: float) -> None:
            calls.append(f)
            raise JobCancelled("x")
        try:
            parallel_map(_marked, [(folder, k) for k in range(40)], progress=progress)
        except JobCancelled:
            return len(calls)
        return -1

    assert dc.submit(run, pure=False).result(timeout=120) == 1
    # Wait until the pieces in flight have ended (no new file for 1.5 s, 3 pieces' time), at most 30 s.
    seen, quiet_since, t_end = -1, time.monotonic(), time.monotonic() + 30
    while time.monotonic() < t_end and time.monotonic() - quiet_since < 1.5:
        n = len(os.listdir(folder))
        if n != seen:
            seen, quiet_since = n, time.monotonic()
        time.sleep(0.1)
    assert 1 <= seen <= 12, seen   # 40 if the cancel had not stopped them
