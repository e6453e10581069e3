"""Crash drill (issue 12): many concurrent clients against a real ``ttw serve`` on 127.0.0.1 while
the server is SIGKILLed at random moments and restarted; then the database is checked.

    python bench/drill.py [--clients 30] [--duration-s 90] [--kills 6] [--seed 1]

Each client loops over a mix of requests: uploads (CSV logs with random noise; the sha256 of the
bytes sent is remembered when the server answers 201), new vehicles and versions, root loci
(some new, some cached), background sweeps and fits, listings and ``/health``. ``/health`` is
also timed every 20 ms from a separate process (the clients' own threads would otherwise delay
the measurement). A killer
thread sends SIGKILL to the server's process group (the server and its job workers) after a
random 3-12 s, restarts it and waits for ``/health``. Requests cut by a kill are counted as
connection errors, not as answers.

At the end: ``PRAGMA integrity_check``, every acknowledged upload present with its sha256 and
every acknowledged vehicle and version present, no job left queued or running. It prints
requests handled, the status counts (5xx included), p50/p99 of ``/health`` and the data lost.
Not a timed test: run it by hand (it takes ``duration_s`` plus about 20 s).
"""

from __future__ import annotations

import argparse
import hashlib
import http.client
import json
import os
import random
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
API = "/api/v1"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, data_dir: Path, port: int):
        self.data_dir, self.port = data_dir, port
        self.proc: subprocess.Popen | None = None
        self.up = threading.Event()
        self.starts = 0

    def start(self) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("TTW_")}
        env.update(TTW_DATA_DIR=str(self.data_dir), PYTHONPATH=str(ROOT), TTW_LOG_LEVEL="warning",
                   OPENBLAS_NUM_THREADS="1", TTW_JOB_WORKERS="2")
        log = open(self.data_dir.parent / "server.log", "ab")
        self.proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(self.port)],
                                     env=env, cwd=self.data_dir.parent, stdout=log, stderr=log, start_new_session=True)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if request(self.port, "GET", "/health", timeout=2)[0] == 200:
                    self.starts += 1
                    self.up.set()
                    return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError("the server did not start; see server.log")

    def kill(self) -> None:
        self.up.clear()
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait()

    def stop(self) -> None:
        self.up.clear()
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


def request(port: int, method: str, path: str, body=None, *, files: tuple[str, bytes] | None = None,
            form: dict | None = None, timeout: float = 60.0) -> tuple[int, object]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        headers = {}
        if files is not None:
            boundary = uuid.uuid4().hex
            parts = []
            for k, v in (form or {}).items():
                parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode())
            parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{files[0]}"\r\n'
                         f"Content-Type: text/csv\r\n\r\n".encode() + files[1] + b"\r\n")
            parts.append(f"--{boundary}--\r\n".encode())
            data = b"".join(parts)
            headers["Content-Type"] = f"multipart/form-data; boundary={boundary}"
        else:
            data = None if body is None else json.dumps(body).encode()
            headers["Content-Type"] = "application/json"
        conn.request(method, API + path, body=data, headers=headers)
        r = conn.getresponse()
        raw = r.read()
        try:
            return r.status, json.loads(raw) if raw else None
        except ValueError:
            return r.status, raw[:200]
    finally:
        conn.close()


def probe_health(port: int, stop, out) -> None:
    """Time ``GET /health`` every 20 ms from a process of its own (so the clients' threads do not
    compete with the measurement for a GIL); answers during a restart are skipped."""
    times = []
    while not stop.is_set():
        t0 = time.perf_counter()
        try:
            if request(port, "GET", "/health", timeout=10)[0] == 200:
                times.append((time.perf_counter() - t0) * 1000)
        except (OSError, http.client.HTTPException):
            pass
        time.sleep(0.02)
    out.put(times)


def make_log(rng: random.Random) -> bytes:
    n = 1500
    t = np.arange(n) / 1000.0
    noise = np.random.default_rng(rng.randrange(2**32)).normal(0, 2e-3, n)
    delta = np.where(t > 0.2, 0.8 * np.exp(-3 * (t - 0.2)) * np.sin(2 * np.pi * 2.2 * (t - 0.2)), 0.0) + noise
    lines = ["# drill log", "time_s,steer_angle_deg"] + [f"{a:.4f},{b:.6f}" for a, b in zip(t, delta)]
    return ("\n".join(lines) + "\n").encode()


class Drill:
    def __init__(self, server: Server, clients: int, duration_s: float, seed: int):
        self.server, self.clients, self.duration_s, self.seed = server, clients, duration_s, seed
        self.lock = threading.Lock()
        self.status = Counter()
        self.errors = Counter()
        self.health_ms: list[float] = []
        self.logs: dict[int, str] = {}          # acknowledged uploads: id -> sha256
        self.vehicles: dict[int, str] = {}      # acknowledged vehicles: id -> name
        self.versions: set[tuple[int, int]] = set()
        self.deleted: set[int] = set()
        self.stop = threading.Event()

    def record(self, status: int) -> None:
        with self.lock:
            self.status[status] += 1

    def client(self, k: int) -> None:
        rng = random.Random(self.seed * 1000 + k)
        port = self.server.port
        while not self.stop.is_set():
            if not self.server.up.wait(1.0):
                continue
            action = rng.choices(["health", "upload", "vehicle", "version", "rl", "rl-bg", "list", "fit", "delete"],
                                 weights=[30, 12, 6, 8, 14, 6, 10, 6, 2])[0]
            try:
                if action == "health":
                    s, _ = request(port, "GET", "/health", timeout=10)
                elif action == "upload":
                    data = make_log(rng)
                    s, body = request(port, "POST", "/logs", files=("drill.csv", data),
                                      form={"speed_kmh": rng.choice([40, 60, 80])})
                    if s == 201:
                        assert body["sha256"] == hashlib.sha256(data).hexdigest()
                        with self.lock:
                            self.logs[body["id"]] = body["sha256"]
                elif action == "vehicle":
                    name = f"drill {uuid.uuid4().hex[:10]}"
                    s, body = request(port, "POST", "/vehicles", {"name": name, "preset": "ttw_ct29"})
                    if s == 201:
                        with self.lock:
                            self.vehicles[body["id"]] = name
                            self.versions.add((body["id"], 1))
                elif action == "version":
                    with self.lock:
                        ids = list(self.vehicles)
                    if not ids:
                        continue
                    vid = rng.choice(ids)
                    s, body = request(port, "POST", f"/vehicles/{vid}/versions",
                                      {"parameters": {"steer_damping_Nms_per_rad": rng.uniform(5, 30)}})
                    if s == 201:
                        with self.lock:
                            self.versions.add((vid, body["version"]))
                elif action in ("rl", "rl-bg"):
                    speeds = sorted(rng.sample(range(20, 121), rng.choice([3, 10, 40])))
                    path = "/analyses/root-locus" + ("?background=true" if action == "rl-bg" else "")
                    s, _ = request(port, "POST", path, {"preset": rng.choice(["ttw_ct15", "ttw_ct29", "ttw_ct46"]),
                                                        "speeds_kmh": speeds})
                elif action == "list":
                    s, _ = request(port, "GET", rng.choice(["/vehicles", "/logs", "/jobs"]))
                elif action == "fit":
                    with self.lock:
                        ids = list(self.logs)
                    if not ids:
                        continue
                    s, _ = request(port, "POST", f"/logs/{rng.choice(ids)}/fit?background=true", {"n_modes": 1})
                elif action == "delete":
                    with self.lock:
                        ids = [i for i in self.logs if i not in self.deleted]
                    if not ids:
                        continue
                    lid = rng.choice(ids)
                    s, _ = request(port, "DELETE", f"/logs/{lid}")
                    if s == 204:
                        with self.lock:
                            self.deleted.add(lid)
                self.record(s)
            except (OSError, http.client.HTTPException) as exc:
                with self.lock:
                    self.errors[type(exc).__name__] += 1

    def killer(self, kills: int) -> None:
        rng = random.Random(self.seed)
        for _ in range(kills):
            if self.stop.wait(rng.uniform(3, 12)):
                return
            self.server.kill()
            time.sleep(rng.uniform(0.1, 1.0))
            self.server.start()

    def run(self, kills: int) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        stop, out = ctx.Event(), ctx.Queue()
        prober = ctx.Process(target=probe_health, args=(self.server.port, stop, out), daemon=True)
        prober.start()
        threads = [threading.Thread(target=self.client, args=(k,), daemon=True) for k in range(self.clients)]
        killer = threading.Thread(target=self.killer, args=(kills,), daemon=True)
        for t in threads:
            t.start()
        killer.start()
        time.sleep(self.duration_s)
        stop.set()
        self.health_ms = out.get(timeout=60)
        prober.join(timeout=10)
        self.stop.set()
        killer.join()
        for t in threads:
            t.join(timeout=90)


def check(db_path: Path, drill: Drill) -> dict:
    con = sqlite3.connect(db_path)
    try:
        integrity = con.execute("PRAGMA integrity_check").fetchone()[0]
        logs = dict(con.execute("SELECT id, sha256 FROM track_logs").fetchall())
        vehicles = {r[0] for r in con.execute("SELECT id FROM vehicles")}
        versions = set(con.execute("SELECT vehicle_id, number FROM vehicle_versions").fetchall())
        unfinished = con.execute("SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')").fetchone()[0]
        jobs = dict(con.execute("SELECT state || CASE WHEN state = 'failed' THEN ' ' || "
                                "json_extract(error, '$.status_code') ELSE '' END, count(*) FROM jobs GROUP BY 1").fetchall())
    finally:
        con.close()
    lost_logs = [i for i, h in drill.logs.items() if i not in drill.deleted and logs.get(i) != h]
    lost_vehicles = [i for i in drill.vehicles if i not in vehicles]
    lost_versions = [v for v in drill.versions if v not in versions]
    return {"integrity": integrity, "lost_logs": lost_logs, "lost_vehicles": lost_vehicles,
            "lost_versions": lost_versions, "unfinished_jobs": unfinished, "jobs": jobs}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--clients", type=int, default=30)
    p.add_argument("--duration-s", type=float, default=90.0)
    p.add_argument("--kills", type=int, default=6)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="ttw-drill-") as tmp:
        data = Path(tmp) / "data"
        data.mkdir()
        server = Server(data, free_port())
        server.start()
        drill = Drill(server, args.clients, args.duration_s, args.seed)
        t0 = time.monotonic()
        drill.run(args.kills)
        server.stop()
        server.start()          # a clean start marks interrupted jobs failed
        server.stop()
        result = check(data / "ttw.sqlite3", drill)
        wall = time.monotonic() - t0
    handled = sum(drill.status.values())
    n5xx = sum(n for s, n in drill.status.items() if s >= 500)
    p50, p99 = (np.percentile(drill.health_ms, [50, 99]) if drill.health_ms else (float("nan"),) * 2)
    print(f"clients {args.clients}, {wall:.0f} s, SIGKILLs {args.kills} (server starts {server.starts})")
    print(f"requests answered {handled}: " + ", ".join(f"{s}: {n}" for s, n in sorted(drill.status.items())))
    print(f"5xx answers {n5xx}; connection errors (cut by a kill) {sum(drill.errors.values())} {dict(drill.errors)}")
    print(f"/health p50 {p50:.1f} ms, p99 {p99:.1f} ms over {len(drill.health_ms)} answers")
    print(f"PRAGMA integrity_check: {result['integrity']}")
    print(f"acknowledged: {len(drill.logs)} uploads ({len(drill.deleted)} deleted since), {len(drill.vehicles)} vehicles, "
          f"{len(drill.versions)} versions")
    print(f"data lost: {len(result['lost_logs'])} uploads, {len(result['lost_vehicles'])} vehicles, "
          f"{len(result['lost_versions'])} versions; jobs left queued/running: {result['unfinished_jobs']} "
          f"(jobs by state and status: {result['jobs']})")
    ok = (result["integrity"] == "ok" and not result["lost_logs"] and not result["lost_vehicles"]
          and not result["lost_versions"] and result["unfinished_jobs"] == 0 and n5xx == 0)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
