"""Dask engine benchmark (issue 16, 1): the same jobs on a LocalCluster of 1 and of 2 worker
processes, through the service's job API (REST, in-process TestClient, a fresh SQLite database per
run so nothing is cached), wall time from the POST to the job's success.

Scenarios:

* ``diagnosis``: one diagnosis of a shipped study (the candidates given by ``--effects`` /
  ``--recalibrate``, default: four recalibrations and three effects). A diagnosis is split over the
  workers only if the core's ``diagnose`` maps its candidates through the job engine
  (``parallel_map``); the line says whether it does;
* ``2 diagnoses``: two diagnoses submitted together (two candidate sets): the job-level parallelism;
* ``grid study``: a trail x steering-damping parameter study of ttw_ct29 (``--grid N`` points a
  side), whose chunks of grid points ``parallel_map`` spreads over the workers.

Run: ``OPENBLAS_NUM_THREADS=1 python bench/bench_dask.py [--study NAME] [--grid 12]``. The ratio
printed is t(1 worker) / t(2 workers), measured in the same run (2 is the ideal on 2 idle cores).
"""

from __future__ import annotations

import argparse
import inspect
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _wait(client, url: str, timeout_s: float = 3600) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        job = client.get(url).json()
        if job["state"] not in ("queued", "running"):
            return job
        if time.monotonic() > deadline:
            raise TimeoutError(url)
        time.sleep(0.05)


def _run(n_workers: int, args) -> dict[str, float]:
    from fastapi.testclient import TestClient

    from app.core.config import Settings
    from app.main import create_app

    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(data_dir=Path(tmp), job_engine="dask", dask_workers=n_workers, job_workers=2,
                            short_job_s=1e-9, job_processes=False, log_level="warning")
        with TestClient(create_app(settings)) as client:
            dask = client.app.state.services.jobs.dask.client
            dask.wait_for_workers(n_workers, timeout=120)
            vid = client.post("/api/v1/studies/" + args.study + "/load", json={}).json()["vehicle_id"]
            body = {"vehicle_id": vid, "effects": args.effects, "recalibrate": args.recalibrate}

            t0 = time.perf_counter()
            job = _wait(client, client.post("/api/v1/diagnoses", json=body).json()["status_url"])
            assert job["state"] == "succeeded", job
            out["diagnosis"] = time.perf_counter() - t0
            out["candidates"] = len(job["result"]["candidates"])

            half = len(args.recalibrate) // 2
            bodies = [{**body, "recalibrate": args.recalibrate[:half], "effects": args.effects[:1]},
                      {**body, "recalibrate": args.recalibrate[half:], "effects": args.effects[1:]}]
            t0 = time.perf_counter()
            urls = [client.post("/api/v1/diagnoses", json=b).json()["status_url"] for b in bodies]
            for url in urls:
                job = _wait(client, url)
                assert job["state"] == "succeeded", job
            out["2 diagnoses"] = time.perf_counter() - t0

            study = {"preset": "ttw_ct29", "kind": "grid", "modes": ["weave", "wobble"],
                     "speeds_kmh": {"start": 20, "stop": 120, "step": 2},
                     "grid": [{"parameter": "castor_trail_m", "start": 0.005, "stop": 0.06, "num": args.grid},
                              {"parameter": "steer_damping_Nms_per_rad", "start": 0, "stop": 40, "num": args.grid}]}
            t0 = time.perf_counter()
            r = client.post("/api/v1/parameter-studies", json=study)
            assert r.status_code == 202, r.text
            job = _wait(client, r.json()["status_url"])
            assert job["state"] == "succeeded", job
            out["grid study"] = time.perf_counter() - t0
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--study", default="hidden_frame_torsional_compliance")
    p.add_argument("--effects", nargs="*", default=["frame_torsional_compliance", "speed_dependent_steering_damping",
                                                    "tyre_relaxation_lag"])
    p.add_argument("--recalibrate", nargs="*", default=["steer_damping_Nms_per_rad", "castor_trail_m",
                                                        "front_relaxation_length_m", "Jx_kgm2"])
    p.add_argument("--grid", type=int, default=30, help="grid points per parameter of the study")
    args = p.parse_args()

    from ttw_core.validation import diagnose

    split = "map_fn" in inspect.signature(diagnose).parameters
    print(f"cpus {os.cpu_count()}, BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS')}, study {args.study}; "
          f"diagnose maps its candidates over the workers: {'yes' if split else 'no (one job = one worker)'}")
    one = _run(1, args)
    two = _run(2, args)
    print(f"{'scenario':14s} {'1 worker s':>11s} {'2 workers s':>12s} {'ratio':>6s}")
    for name in ("diagnosis", "2 diagnoses", "grid study"):
        print(f"{name:14s} {one[name]:11.2f} {two[name]:12.2f} {one[name] / two[name]:6.2f}")
    print(f"(diagnosis: {int(one['candidates'])} candidates; grid study: {args.grid}x{args.grid} points x 51 speeds)")


if __name__ == "__main__":
    main()
