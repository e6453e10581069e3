"""The job queue (issue 12, 4): cancellation (cooperative), identical unfinished jobs shared,
short jobs never stuck behind long ones. A test computation ``test-wait`` holds its worker until
released (an Event, no sleeps to tune) and reports progress as a real one does."""

from __future__ import annotations

import threading
import time

import pytest

from helpers import API, wait_for_job

RELEASE: dict[str, threading.Event] = {}
STARTED: dict[str, threading.Event] = {}


@pytest.fixture
def wait_kind(monkeypatch):
    """Registers ``test-wait``: blocks until RELEASE[tag] is set, reporting progress every 10 ms."""
    from pydantic import BaseModel

    from app.services import computations

    class Out(BaseModel):
        tag: str
        cached: bool = False

    def compute(task, ctx):
        tag = task.inputs["tag"]
        STARTED.setdefault(tag, threading.Event()).set()
        ev = RELEASE.setdefault(tag, threading.Event())
        for k in range(3000):
            if ev.wait(0.01):
                break
            ctx.progress(min(0.9, k / 3000))
        return Out(tag=tag)

    monkeypatch.setitem(computations.COMPUTATIONS, "test-wait", compute)
    yield
    for ev in RELEASE.values():
        ev.set()
    RELEASE.clear()
    STARTED.clear()


def _submit(client, tag: str, cost_s: float = 1e9):
    from app.services.results import Task

    services = client.app.state.services
    with services.db.session() as session:
        job = services.jobs.submit(session, Task("test-wait", "", {}, {"tag": tag}), cost_s=cost_s)
        return job.id


def _state(client, job_id: str) -> dict:
    return client.get(f"{API}/jobs/{job_id}").json()


def test_a_running_job_is_cancelled_cooperatively_and_a_queued_one_never_starts(make_client, wait_kind):
    client = make_client(job_workers=1)
    running = _submit(client, "a")
    assert STARTED.setdefault("a", threading.Event()).wait(10)
    queued = _submit(client, "b")
    assert _state(client, queued)["state"] == "queued"
    r = client.delete(f"{API}/jobs/{queued}")
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    r = client.delete(f"{API}/jobs/{running}")
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    deadline = time.monotonic() + 10
    while client.app.state.services.jobs._active and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not client.app.state.services.jobs._active, "the running job did not stop"
    assert not STARTED.get("b", threading.Event()).is_set(), "a cancelled queued job started"
    assert _state(client, running)["state"] == "cancelled"
    assert _state(client, running)["error"]["status_code"] == 499
    # a finished job cannot be cancelled; an unknown one is 404
    RELEASE.setdefault("c", threading.Event()).set()
    done = _submit(client, "c")
    assert wait_for_job(client, f"{API}/jobs/{done}")["state"] == "succeeded"
    r = client.delete(f"{API}/jobs/{done}")
    assert r.status_code == 409 and "succeeded" in r.json()["detail"]
    assert client.delete(f"{API}/jobs/0123456789abcdef0123456789abcdef").status_code == 404


def test_identical_unfinished_jobs_are_shared(make_client, wait_kind):
    client = make_client(job_workers=1)
    ids = {_submit(client, "same") for _ in range(10)}
    assert len(ids) == 1
    assert client.get(f"{API}/jobs").json()["total"] == 1
    RELEASE["same"].set()
    assert wait_for_job(client, f"{API}/jobs/{ids.pop()}")["state"] == "succeeded"
    RELEASE.setdefault("other", threading.Event())
    assert _submit(client, "other") != _submit(client, "other2")   # different content: different jobs


def test_identical_http_requests_share_one_job(client):
    body = {"preset": "ttw_ct29", "speeds_kmh": [30, 40, 50, 60]}
    ids = set()
    for _ in range(5):
        r = client.post(f"{API}/analyses/root-locus", params={"background": True}, json=body)
        assert r.status_code in (200, 202)
        if r.status_code == 202:
            ids.add(r.json()["job_id"])
    assert len(ids) <= 1
    assert client.get(f"{API}/jobs").json()["total"] == len(ids)


def test_a_short_job_does_not_wait_behind_long_ones(make_client, wait_kind):
    client = make_client(job_workers=2, short_job_workers=1)
    longs = [_submit(client, f"long{k}") for k in range(20)]     # 2 run, 18 wait
    RELEASE.setdefault("short", threading.Event()).set()
    short = _submit(client, "short", cost_s=0.01)
    t0 = time.monotonic()
    job = wait_for_job(client, f"{API}/jobs/{short}", timeout_s=10)
    assert job["state"] == "succeeded", job
    assert time.monotonic() - t0 < 5
    states = [(_state(client, j))["state"] for j in longs]
    assert states.count("queued") >= 17
    # and a real sweep goes to the short queue too
    r = client.post(f"{API}/analyses/root-locus", params={"background": True},
                    json={"preset": "ttw_ct29", "speeds_kmh": [30, 60]})
    assert r.status_code == 202
    assert wait_for_job(client, r.json()["status_url"], timeout_s=10)["state"] == "succeeded"
