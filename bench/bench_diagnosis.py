"""Diagnosis benchmark (validation issue): every candidate on the 5 logs of a shipped study.

Prints the total wall time (target < 30 s on one core) and the time per candidate.
Run: ``python bench/bench_diagnosis.py [study]`` (default: hidden_frame_torsional_compliance).
BLAS is limited to one thread (one core), as the target says.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import sys  # noqa: E402
import time  # noqa: E402

from ttw_core.validation import diagnose  # noqa: E402
from ttw_core.validation.studies import STUDIES, load_study, vehicle_model  # noqa: E402


def main(name: str = "hidden_frame_torsional_compliance") -> None:
    meta, logs = load_study(name)
    model = vehicle_model(STUDIES[name])
    t0 = time.perf_counter()
    d = diagnose(model, logs)
    total = time.perf_counter() - t0
    print(f"study {name}: {len(logs)} logs, {d.n_samples} samples, verdict {d.verdict} "
          f"(expected {meta['expected_verdict']}, {meta['expected_candidate']})")
    print(f"total wall time {total:.1f} s (target < 30 s on one core), {len(d.candidates)} candidates")
    print(f"{'candidate':45s} {'kind':9s} {'fit s':>6s} {'dBIC':>10s} {'error after':>11s}")
    for c in d.candidates:
        print(f"{c.name:45s} {c.kind:9s} {c.fit_seconds:6.2f} {c.delta_bic:10.1f} {c.error_after:11.4f}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
