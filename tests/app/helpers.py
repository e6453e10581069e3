"""Plain helpers of the service tests (fixtures stay in conftest.py): ``from helpers import API``."""

from __future__ import annotations

import http.client
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

API = "/api/v1"
ROOT = Path(__file__).resolve().parents[2]
TOKEN = "s3cret-token-for-tests"


def wait_for_job(client, url: str, timeout_s: float = 30.0) -> dict[str, Any]:
    """Poll a job until it has finished (or ``timeout_s`` passed); its last state."""
    deadline = time.monotonic() + timeout_s
    while True:
        body = client.get(url).json()
        if body["state"] in ("succeeded", "failed", "cancelled") or time.monotonic() > deadline:
            return body
        time.sleep(0.02)


def upload_study(client, name: str) -> tuple[int, list[int]]:
    """Create a vehicle of shipped study ``name``'s preset and upload its CSV files through POST /logs (the
    generic path); (vehicle id, log ids)."""
    from ttw_core.validation.studies import DATA_DIR, load_study_meta

    meta = load_study_meta(name)
    r = client.post(f"{API}/vehicles", json={"name": f"vehicle for {name}", "preset": meta["preset"]})
    assert r.status_code == 201, r.text
    vid = r.json()["id"]
    ids = []
    for f in meta["logs"]:
        path = DATA_DIR / name / f["file"]
        r = client.post(f"{API}/logs", files={"file": (path.name, path.read_bytes(), "text/csv")},
                        data={"speed_kmh": str(f["speed_kmh"]), "vehicle_id": str(vid)})
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    return vid, ids


def assert_422_at(response, *loc: Any) -> dict[str, Any]:
    """The response is a 422 with an error at ``loc`` (a prefix of its ``loc``)."""
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert isinstance(detail, list) and detail
    locs = [tuple(item["loc"]) for item in detail]
    assert any(l[: len(loc)] == tuple(loc) for l in locs), f"no error at {loc}: {locs}"
    return response.json()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """A real server on 127.0.0.1:``port``; :meth:`request` is one JSON request on a new connection."""

    def __init__(self, port: int):
        self.port = port

    def request(self, method: str, path: str, body=None, timeout: float = 60.0) -> tuple[int, dict | list | None]:
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        try:
            data = None if body is None else json.dumps(body).encode()
            conn.request(method, API + path, body=data, headers={"Content-Type": "application/json"})
            r = conn.getresponse()
            raw = r.read()
            return r.status, (json.loads(raw) if raw else None)
        finally:
            conn.close()


def start_server(tmp: Path, argv: list[str], *, startup_timeout_s: float = 60.0,
                 **env_extra: str) -> tuple[subprocess.Popen, LiveServer]:
    """``python -m <argv> --host 127.0.0.1 --port <free>`` in ``tmp`` (its own data directory and
    SQLite database, no inherited TTW_* settings, plus ``env_extra``), once /health answers 200.

    AssertionError with the end of the server's stderr when it exits or does not answer within
    ``startup_timeout_s`` [s]."""
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("TTW_")}
    env.update(TTW_DATA_DIR=str(tmp / "data"), PYTHONPATH=str(ROOT), TTW_LOG_LEVEL="warning",
               OPENBLAS_NUM_THREADS="1", **env_extra)
    proc = subprocess.Popen([sys.executable, "-m", *argv, "--host", "127.0.0.1", "--port", str(port)],
                            cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    srv = LiveServer(port)
    deadline = time.monotonic() + startup_timeout_s
    while True:
        try:
            if srv.request("GET", "/health", timeout=2)[0] == 200:
                return proc, srv
        except OSError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(proc.stderr.read().decode()[-3000:])
        time.sleep(0.1)
