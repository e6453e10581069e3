"""A real uvicorn process on 127.0.0.1, started by ``ttw serve``: start, request, stop."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _request(url: str, body: dict | None = None) -> tuple[int, dict]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"},
                                 method="GET" if body is None else "POST")
    with urllib.request.urlopen(req, timeout=10) as r:
        return r.status, json.loads(r.read())


def test_ttw_serve_starts_answers_and_stops(tmp_path):
    port = _free_port()
    env = {**os.environ, "TTW_DATA_DIR": str(tmp_path / "data"), "PYTHONPATH": str(ROOT)}
    env = {k: v for k, v in env.items() if not k.startswith("TTW_") or k == "TTW_DATA_DIR"}
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
                             "--seed-demo"], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}/api/v1"
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                status, health = _request(f"{base}/health")
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise AssertionError(proc.stdout.read().decode() if proc.poll() is not None else "no answer")
                time.sleep(0.1)
        assert status == 200 and health["status"] == "ok"
        status, vehicles = _request(f"{base}/vehicles")
        assert {v["name"] for v in vehicles["items"]} >= {"ttw_ct29", "meijaard2007_benchmark"}
        status, rl = _request(f"{base}/analyses/root-locus", {"preset": "ttw_ct29", "speeds_kmh": [20, 60, 100]})
        assert status == 200 and rl["cached"] is False
        assert _request(f"{base}/analyses/root-locus", {"preset": "ttw_ct29", "speeds_kmh": [20, 60, 100]})[1]["cached"]
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, out.decode()
    assert (tmp_path / "data" / "ttw.sqlite3").exists()
