"""The service on a real PostgreSQL server (issue 16, 4), whatever backend the rest of the run uses
(``tests/app/pg.py`` starts a throwaway server; skipped where no PostgreSQL binaries exist).

- several uvicorn workers start at once on an *empty* database (each migrates: an advisory lock
  makes them take turns) and then serve concurrent writers: new versions of one vehicle (201 or
  409, numbers contiguous), vehicles created under one name (exactly one 201), identical
  uncached analyses (the cache insert race: all 200), uploads; never a 500;
- jobs (queue, progress, cancel, results) on PostgreSQL, from the job worker processes;
- what PostgreSQL refuses and SQLite stores (NUL characters in text, ids above int4): a client's
  mistake must still be a 4xx.
"""

from __future__ import annotations

import http.client
import json
import os
import socket
import subprocess
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from helpers import API, wait_for_job
from pg import USE_POSTGRES, postgres_database  # noqa: F401  (a fixture)

ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _request(port: int, method: str, path: str, body=None, timeout: float = 60.0, raw: bytes | None = None,
             headers: dict | None = None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
        conn.request(method, API + path, body=data, headers=headers or {"Content-Type": "application/json"})
        r = conn.getresponse()
        text = r.read()
        return r.status, (json.loads(text) if text else None)
    finally:
        conn.close()


@pytest.fixture
def pg_url(postgres_server):
    """An empty database (no schema yet: the server migrates it)."""
    return postgres_server.url(postgres_server.create_database())


def test_the_service_tests_run_on_postgresql_when_asked(client):
    """With TTW_TEST_POSTGRES=1 (the second pytest run of .ci/run) every client is on PostgreSQL."""
    dialect = client.app.state.services.db.engine.dialect.name
    assert dialect == ("postgresql" if USE_POSTGRES else "sqlite")


def _multipart(fields: dict[str, str], file_name: str, content: bytes) -> tuple[bytes, str]:
    boundary = uuid.uuid4().hex
    parts = []
    for k, v in fields.items():
        parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode())
    parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{file_name}"\r\n'
                 f"Content-Type: text/csv\r\n\r\n".encode() + content + b"\r\n")
    parts.append(f"--{boundary}--\r\n".encode())
    return b"".join(parts), f"multipart/form-data; boundary={boundary}"


def test_several_uvicorn_workers_migrate_an_empty_database_and_serve_concurrent_writers(tmp_path, pg_url,
                                                                                     synthetic_log_csv):
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("TTW_")}
    env.update(TTW_DATA_DIR=str(tmp_path / "data"), TTW_DATABASE_URL=pg_url, PYTHONPATH=str(ROOT),
               TTW_LOG_LEVEL="warning", OPENBLAS_NUM_THREADS="1", TTW_WORKERS="3", TTW_JOB_ENGINE="local",
               TTW_REQUEST_THREADS="12")
    # uvicorn itself (not `ttw serve`, which migrates before forking): three workers migrate at once
    proc = subprocess.Popen([sys.executable, "-m", "uvicorn", "app.main:app", "--workers", "3", "--host",
                             "127.0.0.1", "--port", str(port)], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                if _request(port, "GET", "/health", timeout=2)[0] == 200:
                    break
            except OSError:
                pass
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read().decode()[-3000:] \
                if proc.poll() is not None else "no answer"
            time.sleep(0.1)
        time.sleep(2.0)   # let every worker finish its start-up (each one migrates)
        assert proc.poll() is None

        status, v = _request(port, "POST", "/vehicles", {"name": "pg race", "preset": "ttw_ct29"})
        assert status == 201, v
        vid = v["id"]

        def new_version(k: int):
            return _request(port, "POST", f"/vehicles/{vid}/versions",
                            {"parameters": {"steer_damping_Nms_per_rad": 10.0 + k}})

        def same_name(k: int):
            return _request(port, "POST", "/vehicles", {"name": "one name", "preset": "ttw_ct15"})

        body = {"preset": "ttw_ct46", "speeds_kmh": [20, 35, 50, 65, 80, 95, 110]}

        def analysis(k: int):
            return _request(port, "POST", "/analyses/root-locus", body)

        raw, ctype = _multipart({"speed_kmh": "77", "allow_duplicate": "true"}, "run.csv", synthetic_log_csv)

        def upload(k: int):
            return _request(port, "POST", "/logs", raw=raw, headers={"Content-Type": ctype})

        with ThreadPoolExecutor(12) as pool:
            versions = list(pool.map(new_version, range(24)))
            names = list(pool.map(same_name, range(12)))
            analyses = list(pool.map(analysis, range(12)))
            uploads = list(pool.map(upload, range(6)))
        codes = [s for s, _ in versions]
        assert set(codes) <= {201, 409}, versions
        status, listed = _request(port, "GET", f"/vehicles/{vid}/versions")
        assert [x["version"] for x in listed["items"]] == list(range(1, 2 + codes.count(201)))
        assert sorted(s for s, _ in names) == [201] + [409] * 11, names
        assert {s for s, _ in analyses} == {200}, analyses
        results = {json.dumps(b["modes"], sort_keys=True) for _, b in analyses}
        assert len(results) == 1   # every worker answered the same numbers, computed or cached
        assert {s for s, _ in uploads} == {201}, uploads
        assert len({b["id"] for _, b in uploads}) == 6
        assert proc.poll() is None, "a worker died"
    finally:
        proc.terminate()
        try:
            _, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert b"Traceback" not in err, err.decode()[-3000:]


def test_jobs_run_and_cancel_in_worker_processes_on_postgresql(postgres_database, make_client):
    client = make_client(database_url=postgres_database, job_processes=True, short_job_s=1e-9)
    r = client.post(f"{API}/analyses/root-locus", params={"background": True},
                    json={"preset": "ttw_ct29", "speeds_kmh": list(range(20, 121, 2))})
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=120)
    assert job["state"] == "succeeded" and job["result"]["speeds_kmh"][0] == 20.0, job
    again = client.post(f"{API}/analyses/root-locus", params={"background": True},
                        json={"preset": "ttw_ct29", "speeds_kmh": list(range(20, 121, 2))})
    assert again.status_code == 200 and again.json()["cached"] is True
    # a diagnosis, cancelled while it runs: stops at its next progress report
    study = client.post(f"{API}/studies/control/load", json={}).json()
    acc = client.post(f"{API}/diagnoses", json={"vehicle_id": study["vehicle_id"], "effects": [],
                                                "recalibrate": ["steer_damping_Nms_per_rad"]}).json()
    deadline = time.monotonic() + 120
    while client.get(acc["status_url"]).json()["state"] == "queued":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert client.delete(acc["status_url"]).status_code == 200
    assert wait_for_job(client, acc["status_url"])["state"] == "cancelled"
    jobs = client.app.state.services.jobs
    deadline = time.monotonic() + 60
    while jobs._active and time.monotonic() < deadline:   # its worker process stopped computing
        time.sleep(0.05)
    assert not jobs._active


# -- what PostgreSQL refuses and SQLite stores: still a client's mistake (4xx), never a 500 ---------

def test_a_nul_character_in_a_log_name_is_a_422(postgres_database, make_client, synthetic_log_csv):
    client = make_client(database_url=postgres_database)
    r = client.post(f"{API}/logs", files={"file": ("run.csv", synthetic_log_csv, "text/csv")},
                    data={"speed_kmh": "77", "name": "run\x00 1"})
    assert r.status_code == 422, r.text
    assert client.get(f"{API}/logs").json()["total"] == 0


def test_a_nul_character_in_a_study_vehicle_name_is_a_422(postgres_database, make_client):
    client = make_client(database_url=postgres_database)
    r = client.post(f"{API}/studies/control/load", json={"vehicle_name": "study\x00"})
    assert r.status_code == 422, r.text


def test_an_id_above_the_integer_columns_is_not_a_500(postgres_database, make_client):
    client = make_client(database_url=postgres_database)
    vid = client.post(f"{API}/vehicles", json={"name": "v", "preset": "ttw_ct29"}).json()["id"]
    r = client.post(f"{API}/comparisons", json={"vehicle_id": vid, "log_ids": [2**40]})
    assert r.status_code in (404, 422), r.text
    assert client.get(f"{API}/vehicles/{2**40}").status_code in (404, 422)


def test_a_nul_character_in_a_job_id_is_not_a_500(postgres_database, make_client):
    client = make_client(database_url=postgres_database)
    r = client.get(f"{API}/jobs/ab%00cd")
    assert r.status_code in (404, 422), r.text
