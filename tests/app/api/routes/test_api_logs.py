import io

import pytest

from helpers import API, assert_422_at

LOGS = f"{API}/logs"


def _upload(client, data, filename="run3.csv", **form):
    form.setdefault("speed_kmh", "77")
    return client.post(LOGS, files={"file": (filename, data, "text/csv")}, data={k: str(v) for k, v in form.items()})


def test_upload_parses_and_summarises(client, synthetic_log_csv):
    r = _upload(client, synthetic_log_csv, castor_trail_mm=29, name="CT29 77 km/h")
    assert r.status_code == 201, r.text
    body = r.json()
    assert r.headers["location"] == f"{LOGS}/{body['id']}"
    assert body["name"] == "CT29 77 km/h" and body["format"] == "csv" and body["original_filename"] == "run3.csv"
    s = body["summary"]
    assert s["n_samples"] == 3501 and s["sample_rate_hz"] == pytest.approx(1000.0)
    assert {c["name"] for c in s["channels"]} == {"steer_angle", "tilt_lever_angle"}
    assert all(c["unit"] == "rad" and c["source_unit"] == "deg" for c in s["channels"])
    assert s["impulse"] is not None and 0.0 <= s["impulse"]["time_s"] < 0.1
    assert s["free_decay_window_s"][0] >= s["impulse"]["time_s"]
    assert body["size_bytes"] == len(synthetic_log_csv) and len(body["sha256"]) == 64


def test_list_get_with_data_and_delete(client, synthetic_log_csv):
    lid = _upload(client, synthetic_log_csv).json()["id"]
    page = client.get(LOGS).json()
    assert page["total"] == 1 and page["items"][0]["data"] is None
    full = client.get(f"{LOGS}/{lid}", params={"include_data": "true"}).json()
    assert len(full["data"]["time_s"]) == 3501 and set(full["data"]["channels"]) == {"steer_angle", "tilt_lever_angle"}
    assert client.delete(f"{LOGS}/{lid}").status_code == 204
    assert client.get(f"{LOGS}/{lid}").status_code == 404
    assert client.delete(f"{LOGS}/{lid}").status_code == 404


def test_mat_upload(client, synthetic_log_csv):
    import scipy.io
    from ttw_core.io import read_log

    log = read_log(synthetic_log_csv, format="csv")
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"time_s": log.time_s, "steer_angle_rad": log.channels["steer_angle"], "speed_kmh": 77.0})
    r = client.post(LOGS, files={"file": ("run.mat", buf.getvalue(), "application/octet-stream")})
    assert r.status_code == 201, r.text
    assert r.json()["format"] == "mat" and r.json()["speed_kmh"] == pytest.approx(77.0)


@pytest.mark.parametrize("data, form, loc", [
    (b"time_s,foo_deg\n0,1\n", {}, ("body", "file")),
    (b"\xff\xfe\x00garbage", {}, ("body", "file")),
    (b"", {}, ("body", "file")),
    (b"time_s,steer_angle_deg\n" + b"".join(f"{i / 1000},{i}\n".encode() for i in range(50)), {}, ("body", "file")),
])
def test_bad_files_are_422_naming_the_problem(client, data, form, loc):
    assert_422_at(_upload(client, data, **form), *loc)
    assert client.get(LOGS).json()["total"] == 0


def test_missing_or_bad_speed_is_422(client, synthetic_log_csv):
    no_speed = synthetic_log_csv.replace(b"# speed_kmh: 77.0\n", b"")
    r = client.post(LOGS, files={"file": ("a.csv", no_speed, "text/csv")})
    assert_422_at(r, "body", "speed_kmh")
    assert_422_at(_upload(client, synthetic_log_csv, speed_kmh="nan"), "body", "speed_kmh")
    assert_422_at(_upload(client, synthetic_log_csv, speed_kmh="-3"), "body", "speed_kmh")


def test_missing_file_is_422(client):
    assert_422_at(client.post(LOGS, data={"speed_kmh": "77"}), "body", "file")


def test_upload_above_the_limit_is_413(make_client, synthetic_log_csv):
    client = make_client(max_upload_mb=0.1)
    assert len(synthetic_log_csv) > 0.1 * 2**20
    r = _upload(client, synthetic_log_csv)
    assert r.status_code == 413, r.text
    assert client.get(LOGS).json()["total"] == 0


def test_client_file_name_is_a_label_never_a_path(client, synthetic_log_csv, tmp_path):
    r = _upload(client, synthetic_log_csv, filename="../../../../tmp/evil.csv")
    assert r.status_code == 201, r.text
    assert r.json()["original_filename"] == "evil.csv"
    data_dir = client.app.state.settings.resolved_data_dir
    assert sorted(p.name for p in data_dir.iterdir() if not p.name.startswith("ttw.sqlite3")) == []


def test_log_attached_to_vehicle_blocks_delete_unless_cascade(client, synthetic_log_csv):
    vid = client.post(f"{API}/vehicles", json={"name": "v", "preset": "ttw_ct29"}).json()["id"]
    assert _upload(client, synthetic_log_csv, vehicle_id=999).status_code == 404
    lid = _upload(client, synthetic_log_csv, vehicle_id=vid).json()["id"]
    assert client.get(f"{API}/vehicles/{vid}").json()["log_count"] == 1
    assert client.get(LOGS, params={"vehicle_id": vid}).json()["total"] == 1
    r = client.delete(f"{API}/vehicles/{vid}")
    assert r.status_code == 409 and "cascade" in r.json()["detail"]
    assert client.get(f"{LOGS}/{lid}").status_code == 200
    assert client.delete(f"{API}/vehicles/{vid}", params={"cascade": "true"}).status_code == 204
    assert client.get(f"{LOGS}/{lid}").status_code == 404


def test_fit_is_cached_and_shared_by_identical_logs(client, synthetic_log_csv, count_core_calls):
    lid = _upload(client, synthetic_log_csv).json()["id"]
    r = client.post(f"{LOGS}/{lid}/fit", json={"n_modes": 2})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["cached"] is False and len(body["modes"]) == 2 and body["window_method"] == "auto"
    freqs = sorted(m["frequency_hz"] for m in body["modes"])
    assert 1.0 < freqs[0] < 2.0  # the CT29 weave at 77 km/h, about 1.5 Hz (model used to make the log)
    dup = _upload(client, synthetic_log_csv, name="same bytes")   # the same file again: 409 naming the stored log
    assert dup.status_code == 409 and f"log {lid}" in dup.json()["detail"] and dup.headers["Location"] == f"{LOGS}/{lid}"
    twin = _upload(client, synthetic_log_csv, name="same bytes", allow_duplicate="true").json()["id"]
    assert twin != lid
    again = client.post(f"{LOGS}/{twin}/fit", json={"n_modes": 2})
    assert again.json()["cached"] is True
    assert count_core_calls["fit_log"] == 1
    series = client.post(f"{LOGS}/{lid}/fit", json={"n_modes": 2, "include_series": True}).json()
    assert len(series["time_s"]) == series["n_samples"]


def test_fit_without_body_and_invalid_options(client, synthetic_log_csv):
    lid = _upload(client, synthetic_log_csv).json()["id"]
    assert client.post(f"{LOGS}/{lid}/fit").status_code == 200
    assert_422_at(client.post(f"{LOGS}/{lid}/fit", json={"n_modes": 0}), "body", "n_modes")
    assert_422_at(client.post(f"{LOGS}/{lid}/fit", json={"channels": ["steer_torque"]}), "body", "channels")
    assert_422_at(client.post(f"{LOGS}/{lid}/fit", json={"window": {"start_s": 2, "stop_s": 1}}), "body", "window")
    assert_422_at(client.post(f"{LOGS}/{lid}/fit", json={"window": {"start_s": 50, "stop_s": 60}}), "body", "window")
    assert_422_at(client.post(f"{LOGS}/{lid}/fit", json={"real_terms": "many"}), "body", "real_terms")
    # The rule is part of the request: the BIC's choice is another result, and its note says how R was chosen.
    bic = client.post(f"{LOGS}/{lid}/fit", json={"real_terms": "bic"}).json()
    nuisance = client.post(f"{LOGS}/{lid}/fit", json={}).json()
    assert "real_terms='all_valid'" in nuisance["order"]["note"]
    assert "real_terms='all_valid'" not in bic["order"]["note"]
    assert client.post(f"{LOGS}/999/fit", json={}).status_code == 404


def test_fit_errors_robust_to_a_weak_real_term_unless_asked_for_wald(client):
    """A record whose fast real term (30 1/s) is about a third of the noise: the default fit widens the modes'
    errors and says why; ``robust_intervals: false`` answers the Wald errors at the estimate (ttw_core.fitting.weakid)."""
    import math

    import numpy as np

    from ttw_core.io import TrackLog, write_csv

    t = np.arange(3000) * 1e-3
    y = (0.02 * np.exp(-2.0 * t) * np.cos(2 * math.pi * 1.4 * t + 0.4)
         + 0.015 * np.exp(-13.0 * t) * np.cos(2 * math.pi * 6.2 * t - 1.1) + 1.5e-4 * np.exp(-30.0 * t) + 0.003
         + np.random.default_rng(3).normal(0.0, 4e-4, t.size))
    text = write_csv(TrackLog(t, {"steer_angle": y}, 70 / 3.6, None, "", "faint fast root"))
    lid = _upload(client, text.encode(), speed_kmh=70).json()["id"]
    body = {"n_modes": 2, "n_real": 1, "baseline": "offset", "window": {"start_s": 0.0, "stop_s": 2.999}}
    robust = client.post(f"{LOGS}/{lid}/fit", json=body).json()
    wald = client.post(f"{LOGS}/{lid}/fit", json={**body, "robust_intervals": False}).json()
    assert any("weakly identified" in n for n in robust["notes"])
    assert not any("weakly identified" in n for n in wald["notes"])
    pairs = list(zip(robust["modes"], wald["modes"]))
    assert all(a["frequency_hz"] == b["frequency_hz"] for a, b in pairs)
    assert all(a["decay_rate_per_s_se"] >= b["decay_rate_per_s_se"] for a, b in pairs)
    assert any(a["decay_rate_per_s_se"] > 1.05 * b["decay_rate_per_s_se"] for a, b in pairs)
    assert_422_at(client.post(f"{LOGS}/{lid}/fit", json={**body, "robust_intervals": "sometimes"}), "body",
                  "robust_intervals")


def test_fit_of_a_long_log_becomes_a_job(make_client, synthetic_log_csv):
    from helpers import wait_for_job

    client = make_client(sync_fit_samples=1000)
    lid = _upload(client, synthetic_log_csv).json()["id"]
    r = client.post(f"{LOGS}/{lid}/fit", json={"n_modes": 2})
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"])
    assert job["state"] == "succeeded" and len(job["result"]["modes"]) == 2


def test_stored_speeds_carry_no_float_noise(client, synthetic_log_csv):
    """30 km/h goes in as 30 / 3.6 m/s; it must come out as 30.0, not 30.000000000000004."""
    assert 30 / 3.6 * 3.6 != 30.0   # the noise this guards against
    body = synthetic_log_csv.replace(b"# speed_kmh: 77.0\n", b"")
    r = _upload(client, body, speed_kmh=30, castor_trail_mm=29)
    assert r.status_code == 201, r.text
    out = r.json()
    assert out["speed_kmh"] == 30.0 and out["summary"]["speed_kmh"] == 30.0
    assert out["castor_trail_mm"] == 29.0
    fit = client.post(f"{LOGS}/{out['id']}/fit", json={"n_modes": 2}).json()
    assert fit["speed_kmh"] == 30.0 and "speed_mps" not in fit and fit["castor_trail_mm"] == 29.0


def test_the_files_name_line_names_the_log_unless_a_name_is_given(client, synthetic_log_csv):
    """Issue 14: the CSV's ``# name:`` header line is read like its other header lines."""
    assert b"# name: synthetic ct29 77 km/h" in synthetic_log_csv
    r = _upload(client, synthetic_log_csv, filename="run.csv")
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "synthetic ct29 77 km/h" and r.json()["original_filename"] == "run.csv"
    unnamed = synthetic_log_csv.replace(b"# name: synthetic ct29 77 km/h\n", b"")
    r = _upload(client, unnamed, filename="run7.csv")
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "run7.csv"
    r = _upload(client, synthetic_log_csv + b"\n", filename="run.csv", name="given")
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "given"
