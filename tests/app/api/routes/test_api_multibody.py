"""The 16-DOF multibody model ``ttw_multibody`` through the REST API, in every endpoint that takes
a model: root locus, decay rate, mode shapes, steering-impulse time histories (linear and
nonlinear), comparisons with logs and the validation loop (Amati et al. 2011, Sect. 3.1-3.2, 4).

The numbers checked come from the core called directly (``ttw_core``), or from the paper's
description: the tilting-lever angle is measured relative to the front body and follows the
roll by the fixed ratio 5/6 when the shock absorbers do not deform (Sect. 4).
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import API, wait_for_job

RL = f"{API}/analyses/root-locus"
DR = f"{API}/analyses/decay-rate"
MS = f"{API}/analyses/mode-shapes"
SI = f"{API}/simulations/steer-impulse"

#: The Fig. 13 labels (issue 15) every trail must carry over the sweep.
FIG13 = {"weave", "wobble", "front_lateral", "front_torsion", "rear_wobble", "front_vertical_antiphase",
         "rear_vertical", "front_vertical_inphase"}


def _core(preset: str = "ttw16_ct29"):
    from ttw_core.models import build_model
    from ttw_core.params.presets import get_preset

    p = get_preset(preset)
    return build_model(p.model, p.params)


def test_catalogue_names_the_sixteen_coordinates(client):
    r = client.get(f"{API}/models/ttw_multibody")
    assert r.status_code == 200, r.text
    dofs = [d["name"] for d in r.json()["degrees_of_freedom"]]
    assert len(dofs) == 15          # Table 2's 16 less the longitudinal motion (constant speed)
    assert {"phi", "delta", "tilt_lever", "front_twist", "front_lateral", "rear_z"} <= set(dofs)
    presets = {p["name"] for p in client.get(f"{API}/presets", params={"model": "ttw_multibody"}).json()["items"]}
    assert presets == {"ttw16_ct15", "ttw16_ct29", "ttw16_ct46"}


@pytest.mark.parametrize("preset", ["ttw16_ct15", "ttw16_ct29", "ttw16_ct46"])
def test_root_locus_has_the_fig13_labels_and_matches_the_core(client, preset):
    from ttw_core import stability

    speeds = list(range(5, 121, 5))
    r = client.post(RL, json={"preset": preset, "speeds_kmh": {"start": 5, "stop": 120, "step": 5}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["model"] == "ttw_multibody" and body["speeds_kmh"] == speeds
    labels = [m["label"] for m in body["modes"]]
    assert FIG13 | {"capsize"} <= set(labels), labels
    assert len(labels) == len(set(labels))
    ref = stability.eigen_sweep(_core(preset), [v / 3.6 for v in speeds])
    for mode in body["modes"]:
        if mode["label"] in FIG13:
            z = ref.mode(mode["label"]).eigenvalues
            got = np.array([complex(e["re"], e["im"]) for e in mode["eigenvalues"]])
            np.testing.assert_allclose(got, z, rtol=1e-10, atol=1e-10)


def test_decay_rate_over_the_fig16_range(client):
    r = client.post(DR, json={"preset": "ttw16_ct29", "speeds_kmh": {"start": 5, "stop": 50, "step": 1}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert len(body["speeds_kmh"]) == 46
    capsize = next(m for m in body["modes"] if m["label"] == "capsize")
    re = capsize.get("real_part_per_s") or [e["re"] for e in capsize["eigenvalues"]]
    # the README's Fig. 16 figures for 29 mm: capsize +3.23 1/s at 5 km/h, +0.30 at 50 km/h
    assert re[0] == pytest.approx(3.23, abs=0.01) and re[-1] == pytest.approx(0.30, abs=0.01)


def test_mode_shapes_name_every_coordinate(client):
    r = client.post(MS, json={"preset": "ttw16_ct29", "speed_kmh": 65})
    assert r.status_code == 200, r.text
    body = r.json()
    names = body["state_names"]
    model = _core()
    assert names == list(model.state_names) and len(names) == 33
    wobble = next(m for m in body["modes"] if m["label"] == "wobble")
    shape = {s["state"]: s["magnitude"] for s in wobble["shape"]}
    assert set(model.all_dof_names) <= set(shape)
    # the wobble is a steering mode: delta dominates among the angles (normalised shape)
    angles = {k: shape[k] for k in ("phi", "psi", "delta", "front_twist", "tilt_lever")}
    assert max(angles, key=angles.get) == "delta", angles
    assert wobble["frequency_hz"] == pytest.approx(3.77, abs=0.01)   # README, 29 mm at 65 km/h


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_steer_impulse_outputs_delta_and_the_lever_relative_to_the_front_body(client, method):
    req = {"preset": "ttw16_ct29", "speed_kmh": 65, "duration_s": 1.0, "pre_trigger_s": 0.1, "method": method,
           "torque": {"type": "half_sine", "peak_Nm": 20, "duration_s": 0.05}, "include_states": True}
    r = client.post(SI, json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["model"] == "ttw_multibody" and body["n_samples"] == 1101
    out, st = body["outputs"], body["states"]
    np.testing.assert_allclose(out["steer_angle"], st["delta"], rtol=0, atol=0)
    np.testing.assert_allclose(out["tilt_lever_angle"], st["tilt_lever"], rtol=0, atol=0)
    phi = np.array(out["roll_angle"])
    lever = np.array(out["tilt_lever_angle"])
    k = int(np.argmax(np.abs(phi)))
    assert abs(phi[k]) > 1e-3
    # Sect. 4: phi_l / phi = 5/6 while the shock absorbers do not deform (free lever); here the
    # ratio comes out of the geometry (half track over lever arm), not from a fixed factor
    assert lever[k] / phi[k] == pytest.approx(5 / 6, rel=0.01)
    assert max(out["steer_angle"]) == pytest.approx(0.01098, rel=0.01)   # linear and nonlinear agree at 20 N m


def test_linear_path_agrees_with_the_core(client):
    from ttw_core.simulation import HalfSinePulse, simulate

    req = {"preset": "ttw16_ct29", "speed_kmh": 40, "duration_s": 0.5, "pre_trigger_s": 0.0,
           "torque": {"type": "half_sine", "peak_Nm": 10, "duration_s": 0.04}}
    body = client.post(SI, json=req).json()
    ref = simulate(_core(), 40 / 3.6, HalfSinePulse(10, 0.04), duration_s=0.5)
    np.testing.assert_allclose(body["outputs"]["steer_angle"], ref.outputs["steer_angle"], rtol=0, atol=1e-15)


def _multibody_log_csv(speed_kmh: float, seed: int) -> bytes:
    """A noisy steering-impulse log of the multibody model itself (the vehicle's own truth)."""
    from ttw_core.io import TrackLog, write_csv
    from ttw_core.simulation import HalfSinePulse, simulate

    res = simulate(_core(), speed_kmh / 3.6, HalfSinePulse(18.0, 0.05, start_s=0.04), duration_s=2.5,
                   pre_trigger_s=0.4, method="nonlinear")
    rng = np.random.default_rng(seed)
    t = res.time_s
    ch = {}
    for name in ("steer_angle", "tilt_lever_angle"):
        y = res.outputs[name]
        ch[name] = y + 0.002 + 1e-4 * t + rng.normal(0.0, 0.015 * np.max(np.abs(y)), t.size)
    return write_csv(TrackLog(t, ch, speed_kmh / 3.6, 0.029, name=f"mb {speed_kmh} km/h"), angle_unit="deg").encode()


def test_comparison_and_diagnosis_of_a_multibody_vehicle(client):
    """An ttw_multibody vehicle compared with logs of itself: the error sits at the noise floor,
    the Eq. 9 poles of the logs agree with its eigenvalues, and a diagnosis runs and finds
    nothing to add."""
    r = client.post(f"{API}/vehicles", json={"name": "mb", "preset": "ttw16_ct29"})
    assert r.status_code == 201, r.text
    vid = r.json()["id"]
    ids = []
    for i, v in enumerate((45.0, 70.0)):
        r = client.post(f"{API}/logs", files={"file": (f"mb{i}.csv", _multibody_log_csv(v, i), "text/csv")},
                        data={"speed_kmh": str(v), "vehicle_id": str(vid)})
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    r = client.post(f"{API}/comparisons", json={"vehicle_id": vid})
    assert r.status_code == 201, r.text
    cmp_ = r.json()
    assert cmp_["total_error"] < 1.35 * cmp_["result"]["noise_floor"], cmp_["total_error"]
    r = client.post(f"{API}/diagnoses", json={"vehicle_id": vid, "effects": [],
                                               "recalibrate": ["steer_damping_Nms_per_rad"]})
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=300)
    assert job["state"] == "succeeded", job
    diag = job["result"]
    assert diag["verdict"] == "adequate", diag["explanation"]
    fit = diag["candidates"][0]
    assert fit["values"]["steer_damping_Nms_per_rad"] == pytest.approx(17.0, rel=0.1)


@pytest.mark.slow
def test_move_to_the_multibody_model_end_to_end(client):
    """The shipped study ``multibody_truth``: logs of the 16-DOF model (nonlinear, Radau), the vehicle
    under test the equivalent model. Load -> compare -> diagnose -> the move to ttw_multibody ranks
    first -> accept -> the vehicle is a multibody vehicle and the error in the history falls.

    Reduced diagnosis: the move (and its rigid-frame variant) against the strongest rivals of the
    full diagnosis (README: rider_arms, C1alpha_per_load). Slow set (28 s of worker time); in the default run
    the same study's reduced diagnosis names the move (tests/core/validation/test_diagnose_studies.py) and
    ``test_comparison_and_diagnosis_of_a_multibody_vehicle`` takes a multibody vehicle through the API."""
    from ttw_core.validation.studies import load_study_meta

    meta = load_study_meta("multibody_truth")
    assert meta["preset"] == "ttw_ct29" and meta["truth_preset"] == "ttw16_ct29"
    r = client.post(f"{API}/studies/multibody_truth/load", json={})
    assert r.status_code == 201, r.text
    vid = r.json()["vehicle_id"]
    assert client.get(f"{API}/vehicles/{vid}").json()["model"] == "sharp71_equivalent"
    r = client.post(f"{API}/comparisons", json={"vehicle_id": vid})
    assert r.status_code == 201, r.text
    before, floor = r.json()["total_error"], r.json()["result"]["noise_floor"]
    assert before > 2.0 * floor, (before, floor)     # the equivalent model fails visibly
    r = client.post(f"{API}/diagnoses", json={"vehicle_id": vid, "effects": ["rider_arms"],
                                               "recalibrate": ["C1alpha_per_load"],
                                               "models": ["ttw_multibody", "ttw_multibody.rigid_frame"]})
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=300)
    assert job["state"] == "succeeded", job
    diag = job["result"]
    ranking = [(c["name"], round(c["criterion_difference"], 1), round(c["error_after"], 4)) for c in diag["candidates"]]
    assert diag["verdict"] == "change_model", (diag["explanation"], ranking)
    best = diag["candidates"][0]
    assert best["kind"] == "model" and best["name"].startswith("ttw_multibody"), ranking
    # the steering damping refitted with the move is the truth's (17 N m s/rad, Sect. 4)
    assert best["values"]["steer_damping_Nms_per_rad"] == pytest.approx(17.0, rel=0.05)
    acc = client.post(f"{API}/diagnoses/{diag['id']}/accept", json={"candidate": "ttw_multibody"})
    assert acc.status_code == 201, acc.text
    assert acc.json()["version"]["model"] == "ttw_multibody"
    assert client.get(f"{API}/vehicles/{vid}").json()["model"] == "ttw_multibody"
    hist = client.get(f"{API}/vehicles/{vid}/history").json()
    assert [h["model"] for h in hist["versions"]] == ["sharp71_equivalent", "ttw_multibody"]
    errors = [h["total_error"] for h in hist["versions"]]
    assert errors[1] < 0.5 * errors[0], errors
    # the analyses of the accepted version are the multibody model's
    shapes = client.post(MS, json={"vehicle_id": vid, "speed_kmh": 65}).json()
    assert "tilt_lever" in shapes["state_names"]
