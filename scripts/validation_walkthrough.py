"""The validation loop on a shipped study, through the REST API (an in-process server).

Run: ``python scripts/validation_walkthrough.py [study]`` (default
hidden_frame_torsional_compliance). Prints what the README's walkthrough shows: the error
before, the verdict and its explanation, the error after accepting, and the history.
"""

from __future__ import annotations

import sys
import tempfile
import time

from fastapi.testclient import TestClient

from app.core.config import Settings
from app.main import create_app

API = "/api/v1"


def main(study: str = "hidden_frame_torsional_compliance") -> None:
    with tempfile.TemporaryDirectory() as tmp, TestClient(create_app(Settings(data_dir=tmp))) as client:
        loaded = client.post(f"{API}/studies/{study}/load", json={}).json()
        vid = loaded["vehicle_id"]
        print(f"POST /studies/{study}/load -> vehicle {vid}, logs {loaded['log_ids']}")
        before = client.post(f"{API}/comparisons", json={"vehicle_id": vid}).json()
        print(f"POST /comparisons -> total_error {before['total_error']:.3f} "
              f"(noise floor {before['result']['noise_floor']:.3f})")
        for line in before["result"]["failures"][:3]:
            print("   where it fails:", line)
        job = client.post(f"{API}/diagnoses", json={"vehicle_id": vid}).json()
        t0 = time.perf_counter()
        while True:
            state = client.get(job["status_url"]).json()
            if state["state"] in ("succeeded", "failed"):
                break
            time.sleep(0.5)
        diag = state["result"]
        print(f"POST /diagnoses -> job {job['job_id'][:8]}..., {time.perf_counter() - t0:.0f} s, "
              f"verdict {diag['verdict']!r}")
        print("   ", diag["explanation"])
        for c in diag["candidates"][:4]:
            print(f"    {c['kind']:9s} {c['name']:36s} dBIC {c['criterion_difference']:10.1f}  error after {c['error_after']:.3f}")
        best = diag["candidates"][0]["name"]
        acc = client.post(f"{API}/diagnoses/{diag['id']}/accept", json={"candidate": best}).json()
        print(f"POST /diagnoses/{{id}}/accept {{'candidate': {best!r}}} -> version {acc['version']['version']}, "
              f"total_error {acc['comparison']['total_error']:.3f}")
        hist = client.get(f"{API}/vehicles/{vid}/history").json()
        for h in hist["versions"]:
            effects = ", ".join(e["name"] for e in h["effects"]) or "-"
            print(f"GET /vehicles/{vid}/history: version {h['version']}  effects [{effects}]  "
                  f"total_error {h['total_error']:.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
