import datetime as dt
import threading

from helpers import API, wait_for_job

RL = f"{API}/analyses/root-locus"


def _insert_job(settings, **values):
    from app.db.models import Job
    from app.db.session import create_database

    db = create_database(settings.resolved_database_url)
    now = dt.datetime.now(dt.timezone.utc)
    job = Job(id=values.pop("id"), kind="root-locus", progress=0.3, created_at=now,
              request={"kind": "root-locus", "model": "sharp71_equivalent", "parameters": {}, "inputs": {"speeds_kmh": [20.0]}},
              **values)
    with db.session() as s:
        s.add(job)
        s.commit()
    db.dispose()


def test_unknown_job_is_404(client):
    r = client.get(f"{API}/jobs/0123456789abcdef0123456789abcdef")
    assert r.status_code == 404 and "not found" in r.json()["detail"]


def test_job_lifecycle_and_listing(client):
    r = client.post(RL, params={"background": True}, json={"preset": "ttw_ct29", "speeds_kmh": [20, 40]})
    job = wait_for_job(client, r.json()["status_url"])
    assert job["state"] == "succeeded" and job["progress"] == 1.0 and job["error"] is None
    assert job["started_at"] >= job["created_at"] and job["finished_at"] >= job["started_at"]
    # a job's result is the stored answer, as a repeated request gives it
    assert job["result"]["cached"] is True and len(job["result"]["speeds_kmh"]) == 2
    listing = client.get(f"{API}/jobs").json()
    assert listing["total"] == 1 and listing["items"][0]["result"] is None
    assert client.get(f"{API}/jobs", params={"state": "failed"}).json()["total"] == 0


def test_a_job_that_fails_records_the_error_it_would_have_answered(client, monkeypatch):
    from ttw_core import stability

    def broken(*args, **kwargs):
        raise ValueError("speeds_mps: something the core did not like")
    monkeypatch.setattr(stability, "eigen_sweep", broken)
    r = client.post(RL, params={"background": True}, json={"preset": "ttw_ct29", "speeds_kmh": [20, 40]})
    job = wait_for_job(client, r.json()["status_url"])
    assert job["state"] == "failed" and job["error"]["status_code"] == 422
    assert job["result"] is None


def test_an_unexpected_error_fails_the_job_without_internals(client, monkeypatch):
    from ttw_core import stability

    def broken(*args, **kwargs):
        raise RuntimeError("secret internals")
    monkeypatch.setattr(stability, "eigen_sweep", broken)
    r = client.post(RL, params={"background": True}, json={"preset": "ttw_ct29", "speeds_kmh": [20, 40]})
    job = wait_for_job(client, r.json()["status_url"])
    assert job["state"] == "failed" and job["error"] == {"status_code": 500, "detail": "internal error while running the job"}


def test_jobs_left_running_by_a_dead_server_are_marked_failed_at_start(make_client, make_settings):
    settings = make_settings()
    _insert_job(settings, id="a" * 32, state="running", owner="otherhost:1:dead")
    _insert_job(settings, id="b" * 32, state="queued", owner="otherhost:1:dead")
    _insert_job(settings, id="c" * 32, state="succeeded", owner="otherhost:1:dead", result_key=None)
    client = make_client(settings)
    for jid in ("a" * 32, "b" * 32):
        job = client.get(f"{API}/jobs/{jid}").json()
        assert job["state"] == "failed" and job["error"]["status_code"] == 503
        assert "interrupted" in job["error"]["detail"]
    assert client.get(f"{API}/jobs/{'c' * 32}").json()["state"] == "succeeded"


def test_with_several_workers_only_stale_jobs_are_failed(make_client, make_settings):
    settings = make_settings(workers=2, job_heartbeat_s=0.5)
    now = dt.datetime.now(dt.timezone.utc)
    _insert_job(settings, id="d" * 32, state="running", owner="host:2:alive", heartbeat_at=now + dt.timedelta(seconds=60))
    _insert_job(settings, id="e" * 32, state="running", owner="host:3:dead", heartbeat_at=now - dt.timedelta(seconds=60))
    client = make_client(settings)
    assert client.get(f"{API}/jobs/{'d' * 32}").json()["state"] == "running"  # another live worker's job
    assert client.get(f"{API}/jobs/{'e' * 32}").json()["state"] == "failed"


def test_jobs_unfinished_at_shutdown_are_marked_failed(make_client, make_settings, monkeypatch):
    from ttw_core import stability

    release = threading.Event()
    original = stability.eigen_sweep

    def slow(*args, **kwargs):
        release.wait(5)
        return original(*args, **kwargs)
    monkeypatch.setattr(stability, "eigen_sweep", slow)
    settings = make_settings()
    client = make_client(settings)
    url = client.post(RL, params={"background": True}, json={"preset": "ttw_ct29", "speeds_kmh": [20, 40]}).json()["status_url"]
    client.__exit__(None, None, None)
    release.set()
    client2 = make_client(settings)
    job = client2.get(url).json()
    assert job["state"] == "failed" and job["error"]["status_code"] == 503
