#!/usr/bin/env python
"""Benchmark of the REST service over loopback: a real ``ttw serve`` (uvicorn) process and
concurrent keep-alive clients.

Scenarios (20 concurrent clients by default):

* ``health``            GET /api/v1/health - the framework floor (baseline, same run)
* ``root-locus cached`` the same 100-speed root locus again and again (served from the cache)
* ``root-locus uncached`` a different 100-speed root locus every request (computed)

and, as the baseline of the uncached case, the core's ``eigen_sweep`` on 100 speeds called
in-process. Prints p50/p95 latency, requests per second and ratios to the baselines.
Targets (issue 5): cached p50 < 5 ms, uncached p50 < 30 ms.

Usage::

    python bench/bench_api.py [--clients 20] [--workers 1] [--requests 2000] [--uncached-requests 400]

Not collected by pytest (no ``test_`` prefix); prints and exits 0.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
N_SPEEDS = 100


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Connection:
    """A minimal HTTP/1.1 keep-alive client on asyncio streams (little client-side overhead)."""

    def __init__(self, host: str, port: int):
        self.host, self.port = host, port
        self.reader = self.writer = None

    async def open(self) -> None:
        self.reader, self.writer = await asyncio.open_connection(self.host, self.port)

    async def request(self, method: str, path: str, body: bytes | None = None) -> tuple[int, bytes]:
        head = f"{method} {path} HTTP/1.1\r\nHost: {self.host}:{self.port}\r\nConnection: keep-alive\r\n"
        if body is not None:
            head += f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n"
        self.writer.write(head.encode() + b"\r\n" + (body or b""))
        await self.writer.drain()
        status_line = await self.reader.readline()
        status = int(status_line.split()[1])
        length = 0
        while True:
            line = await self.reader.readline()
            if line in (b"\r\n", b""):
                break
            name, _, value = line.decode().partition(":")
            if name.lower() == "content-length":
                length = int(value)
        data = await self.reader.readexactly(length)
        return status, data

    async def close(self) -> None:
        self.writer.close()
        try:
            await self.writer.wait_closed()
        except Exception:
            pass


async def run_load(port: int, clients: int, total: int, make_request) -> tuple[list[float], float]:
    """``total`` requests spread over ``clients`` connections; returns latencies [s] and wall time [s]."""
    latencies: list[float] = []
    counter = iter(range(total))
    conns = [Connection("127.0.0.1", port) for _ in range(clients)]
    await asyncio.gather(*(c.open() for c in conns))

    async def worker(conn: Connection) -> None:
        for i in counter:
            method, path, body = make_request(i)
            t0 = time.perf_counter()
            status, data = await conn.request(method, path, body)
            latencies.append(time.perf_counter() - t0)
            if status >= 400:
                raise RuntimeError(f"{method} {path}: {status} {data[:200]!r}")

    t0 = time.perf_counter()
    await asyncio.gather(*(worker(c) for c in conns))
    wall = time.perf_counter() - t0
    await asyncio.gather(*(c.close() for c in conns))
    return latencies, wall


def percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    k = (len(values) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(values) - 1)
    return values[lo] + (values[hi] - values[lo]) * (k - lo)


def core_baseline(repeats: int = 30) -> float:
    """p50 [s] of the core's eigen_sweep on 100 speeds, in-process."""
    import numpy as np

    from ttw_core import stability
    from ttw_core.models import build_model
    from ttw_core.params.presets import get_preset

    p = get_preset("ttw_ct29")
    times = []
    for i in range(repeats):
        model = build_model(p.model, p.params)
        v = np.linspace(15 + i * 1e-3, 120, N_SPEEDS) / 3.6
        t0 = time.perf_counter()
        stability.eigen_sweep(model, v)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def sweep_body(i: int | None) -> bytes:
    start = 15.0 if i is None else 15.0 + (i + 1) * 1e-4  # a new grid, hence a new cache key, per request
    return json.dumps({"preset": "ttw_ct29",
                       "speeds_kmh": {"start": start, "stop": start + 99.0, "step": 1.0}}).encode()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--requests", type=int, default=2000, help="requests per cached/health scenario")
    ap.add_argument("--uncached-requests", type=int, default=400)
    args = ap.parse_args(argv)

    port = _free_port()
    data_dir = tempfile.mkdtemp(prefix="ttw-bench-")
    env = {k: v for k, v in os.environ.items() if not k.startswith("TTW_")}
    env.update({"TTW_DATA_DIR": data_dir, "TTW_LOG_LEVEL": "warning", "PYTHONPATH": str(ROOT)})
    server = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
                               "--workers", str(args.workers)], env=env, cwd=data_dir,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    break
            except OSError:
                if server.poll() is not None or time.monotonic() > deadline:
                    print(server.stderr.read().decode() if server.poll() is not None else "server did not start")
                    return 1
                time.sleep(0.1)
        time.sleep(0.5 if args.workers > 1 else 0.1)
        rl = "/api/v1/analyses/root-locus"
        cached_body = sweep_body(None)

        async def scenarios():
            out = {}
            # warm up: every worker process imports, the cached entry exists
            await run_load(port, args.clients, 200, lambda i: ("GET", "/api/v1/health", None))
            await run_load(port, 1, 1, lambda i: ("POST", rl, cached_body))
            await run_load(port, args.clients, 200, lambda i: ("POST", rl, cached_body))
            await run_load(port, 4, 20, lambda i: ("POST", rl, sweep_body(10**6 + i)))
            for name, clients, total, make in (
                ("health (floor)", 1, args.requests // 4, lambda i: ("GET", "/api/v1/health", None)),
                ("health (floor)", args.clients, args.requests, lambda i: ("GET", "/api/v1/health", None)),
                ("root-locus cached", 1, args.requests // 4, lambda i: ("POST", rl, cached_body)),
                ("root-locus cached", args.clients, args.requests, lambda i: ("POST", rl, cached_body)),
                ("root-locus uncached", 1, args.uncached_requests // 4, lambda i: ("POST", rl, sweep_body(i))),
                ("root-locus uncached", args.clients, args.uncached_requests,
                 lambda i: ("POST", rl, sweep_body(10**5 + i))),
            ):
                lat, wall = await run_load(port, clients, total, make)
                out[(name, clients)] = (lat, wall, total)
            return out

        results = asyncio.run(scenarios())
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()

    core_s = core_baseline()
    targets = {"root-locus cached": 5.0, "root-locus uncached": 30.0}
    print(f"ttw REST benchmark: uvicorn on 127.0.0.1, {args.workers} worker(s), {os.cpu_count()} CPU(s), "
          f"{N_SPEEDS}-speed root locus of ttw_ct29")
    header = f"{'scenario':<22}{'clients':>8}{'requests':>9}{'p50 ms':>9}{'p95 ms':>9}{'req/s':>9}{'target p50':>12}"
    print(header)
    print("-" * len(header))
    floor = {}
    for (name, clients), (lat, wall, total) in results.items():
        p50, p95 = percentile(lat, 0.5) * 1e3, percentile(lat, 0.95) * 1e3
        if name.startswith("health"):
            floor[clients] = p50
        target = targets.get(name)
        mark = "" if target is None else f"< {target:g} {'ok' if p50 < target else 'MISSED'}"
        print(f"{name:<22}{clients:>8}{total:>9}{p50:>9.2f}{p95:>9.2f}{total / wall:>9.0f}{mark:>12}")
    print(f"\nbaselines measured in this run:")
    print(f"  core eigen_sweep, {N_SPEEDS} speeds, in-process: p50 {core_s * 1e3:.2f} ms")
    for clients in sorted(floor):
        c_lat = percentile(results[("root-locus cached", clients)][0], 0.5) * 1e3
        u_lat = percentile(results[("root-locus uncached", clients)][0], 0.5) * 1e3
        print(f"  {clients:>2} client(s): cached / health p50 = {c_lat / floor[clients]:.2f}, "
              f"uncached / core p50 = {u_lat / (core_s * 1e3):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
