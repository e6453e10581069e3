"""Hardening, in process: MAT bombs never stored, parsed samples stored once and streamed,
read tokens, nested bodies, capped error lists, the NUL byte in a static path, ids never reused,
cache rows deleted with their sources, plausibility warnings on vehicles."""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import scipy.io as sio
from sqlalchemy import text

from helpers import API, TOKEN, assert_422_at, wait_for_job

AUTH = {"Authorization": f"Bearer {TOKEN}"}
READ_TOKEN = "read-only-token-for-tests"
MiB = 2 ** 20


def _mat_bytes(extra: dict | None = None, n: int = 1500) -> bytes:
    t = np.arange(n) / 1000.0
    rng = np.random.default_rng(3)
    values = {"time_s": t, "steer_angle_rad": 1e-3 * np.exp(-2 * t) * np.sin(12 * t) + rng.normal(0, 1e-5, n),
              "speed_kmh": 60.0}
    buf = io.BytesIO()
    sio.savemat(buf, {**values, **(extra or {})}, do_compression=True)
    return buf.getvalue()


def _bomb_element(name: str, n_doubles: int) -> bytes:
    """A miCOMPRESSED element (type 15) around a 1 x n double miMATRIX of zeros, made with zlib."""
    nm = name.encode()
    body = (struct.pack("<IIII", 6, 8, 6, 0) + struct.pack("<IIii", 5, 8, 1, n_doubles)
            + struct.pack("<II", 1, len(nm)) + nm + b"\0" * (-len(nm) % 8)
            + struct.pack("<II", 9, 8 * n_doubles) + bytes(8 * n_doubles))
    z = zlib.compress(struct.pack("<II", 14, len(body)) + body, 6)
    return struct.pack("<II", 15, len(z)) + z


def _upload(client, data: bytes, filename: str, **form):
    return client.post(f"{API}/logs", files={"file": (filename, data, "application/octet-stream")},
                       data={k: str(v) for k, v in form.items()})


def test_a_mat_bomb_in_an_ignored_variable_is_refused_and_not_stored(make_client):
    client = make_client(max_upload_mb=1)
    bomb = _mat_bytes() + _bomb_element("junk", 8 * MiB)   # 64 MiB inflated, 0.1 MiB on the wire
    assert len(bomb) < 0.2 * MiB
    r = _upload(client, bomb, "bomb.mat", extra_columns="ignore")
    detail = assert_422_at(r, "body", "file")["detail"]
    assert "junk" in detail[0]["msg"] and "inflate" in detail[0]["msg"]
    assert client.get(f"{API}/logs").json()["total"] == 0
    ok = _upload(client, _mat_bytes(), "fine.mat")
    assert ok.status_code == 201, ok.text and ok.json()["summary"]["n_samples"] == 1500


def test_csv_column_and_sample_caps_are_422s(make_client, synthetic_log_csv):
    client = make_client(max_samples=1000)
    assert_422_at(_upload(client, synthetic_log_csv, "a.csv"), "body", "file")
    client = make_client(max_columns=2)
    r = _upload(client, synthetic_log_csv, "a.csv")
    assert "columns" in assert_422_at(r, "body", "file")["detail"][0]["msg"]
    assert client.get(f"{API}/logs").json()["total"] == 0


def test_samples_are_stored_once_and_streamed_back(client, synthetic_log_csv):
    from ttw_core.io import read_csv

    r = _upload(client, synthetic_log_csv, "s.csv")
    assert r.status_code == 201, r.text
    lid = r.json()["id"]
    ref = read_csv(synthetic_log_csv)
    got = client.get(f"{API}/logs/{lid}", params={"include_data": True})
    assert got.status_code == 200 and got.headers.get("content-length") is None   # streamed (chunked)
    body = got.json()
    np.testing.assert_array_equal(np.array(body["data"]["time_s"]), ref.time_s)
    np.testing.assert_array_equal(np.array(body["data"]["channels"]["steer_angle"]), ref.channels["steer_angle"])
    assert body["summary"]["n_samples"] == ref.n_samples
    # fits read the stored arrays: the raw bytes are not parsed again (garble them and fit)
    db = client.app.state.services.db
    with db.engine.begin() as conn:
        conn.execute(text("UPDATE track_logs SET content = :c WHERE id = :i"), {"c": b"garbage", "i": lid})
    fit = client.post(f"{API}/logs/{lid}/fit", json={"n_modes": 2})
    assert fit.status_code == 200, fit.text
    assert client.get(f"{API}/logs/987654").status_code == 404
    assert client.get(f"{API}/logs/987654", params={"include_data": True}).status_code == 404


def test_read_token_and_token_reads(make_client):
    c = make_client(api_token=TOKEN, api_token_reads=True, api_read_token=READ_TOKEN)
    read = {"Authorization": f"Bearer {READ_TOKEN}"}
    assert c.get(f"{API}/vehicles").status_code == 401
    assert c.get(f"{API}/health").status_code == 200          # probes stay open
    assert c.get("/").status_code == 200                        # the dashboard page holds no data
    assert c.get(f"{API}/vehicles", headers=read).status_code == 200
    assert c.get(f"{API}/vehicles", headers=AUTH).status_code == 200
    rl = {"preset": "ttw_ct29", "speeds_kmh": [30, 60]}
    assert c.post(f"{API}/analyses/root-locus", json=rl).status_code == 401
    assert c.post(f"{API}/analyses/root-locus", json=rl, headers=read).status_code == 200
    r = c.post(f"{API}/vehicles", json={"name": "v", "preset": "ttw_ct29"}, headers=read)
    assert r.status_code == 403 and "only read" in r.json()["detail"]
    assert c.post(f"{API}/vehicles", json={"name": "v", "preset": "ttw_ct29"}, headers=AUTH).status_code == 201
    # without TTW_API_TOKEN_READS, reads stay open
    c2 = make_client(api_token=TOKEN)
    assert c2.get(f"{API}/vehicles").status_code == 200


def test_a_deeply_nested_body_is_a_422_naming_where(client):
    deep: dict = {"x": 1}
    for _ in range(40):
        deep = {"a": deep}
    r = client.post(f"{API}/vehicles", json={"name": "n", "preset": "ttw_ct29", "parameters": deep})
    item = assert_422_at(r, "body", "parameters")["detail"][0]
    assert item["type"] == "json_too_deep" and "32" in item["msg"]
    r = client.post(f"{API}/vehicles", content=b"[" * 100_000 + b"]" * 100_000,
                    headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][0] == "body"
    # brackets inside strings do not count
    ok = client.post(f"{API}/vehicles", json={"name": "[" * 200, "preset": "ttw_ct29"})
    assert ok.status_code == 201, ok.text


def test_the_list_of_errors_is_capped(client):
    params = {f"unknown_{k}": 1.0 for k in range(200)}
    r = client.post(f"{API}/vehicles", json={"name": "n", "preset": "ttw_ct29", "parameters": params})
    detail = r.json()["detail"]
    assert r.status_code == 422 and len(detail) == 21
    assert detail[-1]["type"] == "too_many_errors" and "180 more" in detail[-1]["msg"]
    huge = {f"k{k}": 1.0 for k in range(100_000)}
    r = client.post(f"{API}/analyses/root-locus", json={"preset": "ttw_ct29", "speeds_kmh": [30], "parameters": huge})
    assert_422_at(r, "body", "parameters")
    assert len(r.content) < 10_000


def test_a_nul_byte_in_a_static_path_is_404(client):
    assert client.get("/static/js/api.js").status_code == 200
    assert client.get("/static/js/api.js%00.png").status_code == 404
    assert client.get("/static/%00").status_code == 404


def test_ids_are_never_reused_after_a_delete(client):
    a = client.post(f"{API}/vehicles", json={"name": "a", "preset": "ttw_ct29"}).json()["id"]
    b = client.post(f"{API}/vehicles", json={"name": "b", "preset": "ttw_ct29"}).json()["id"]
    assert client.delete(f"{API}/vehicles/{b}").status_code == 204
    c = client.post(f"{API}/vehicles", json={"name": "c", "preset": "ttw_ct29"}).json()["id"]
    assert c > b > a


def test_vehicle_responses_carry_plausibility_warnings(client, monkeypatch):
    from ttw_core.models import get_model_class
    from ttw_core.params.base import PlausibilityWarning

    cls = get_model_class("sharp71_equivalent").parameter_class
    monkeypatch.setattr(cls, "plausibility", lambda self: (
        PlausibilityWarning(("castor_trail_m",), f"castor trail {self.castor_trail_m * 1000:.0f} mm is unusual"),))
    r = client.post(f"{API}/vehicles", json={"name": "w", "preset": "ttw_ct29"})
    assert r.status_code == 201
    assert r.json()["warnings"] == [{"fields": ["castor_trail_m"], "message": "castor trail 29 mm is unusual"}]
    vid = r.json()["id"]
    assert client.get(f"{API}/vehicles/{vid}").json()["warnings"][0]["fields"] == ["castor_trail_m"]
    v = client.post(f"{API}/vehicles/{vid}/versions", json={"parameters": {"castor_trail_m": 0.046}})
    assert v.status_code == 201, v.text
    assert v.json()["warnings"] == [{"fields": ["castor_trail_m"], "message": "castor trail 46 mm is unusual"}]
    # impossible sets stay 422s naming the field
    assert_422_at(client.post(f"{API}/vehicles", json={"name": "x", "preset": "ttw_ct29",
                                                       "parameters": {"castor_trail_m": 99.0}}),
                  "body", "parameters", "castor_trail_m")


def _load_and_diagnose(client, name: str = "control") -> tuple[int, dict]:
    vid = client.post(f"{API}/studies/{name}/load", json={}).json()["vehicle_id"]
    r = client.post(f"{API}/diagnoses", json={"vehicle_id": vid, "effects": [], "recalibrate": ["steer_damping_Nms_per_rad"]})
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=120)
    assert job["state"] == "succeeded", job
    return vid, job["result"]


def test_a_diagnosis_after_delete_and_reload_is_made_again_and_can_be_accepted(client):
    """The cached diagnosis of a deleted study used to answer for the reloaded one."""
    vid, diag = _load_and_diagnose(client)
    again = client.post(f"{API}/diagnoses", json={"vehicle_id": vid, "effects": [],
                                                   "recalibrate": ["steer_damping_Nms_per_rad"]})
    assert again.status_code == 200 and again.json()["cached"] is True
    assert client.delete(f"{API}/vehicles/{vid}", params={"cascade": True}).status_code == 204
    with client.app.state.services.db.engine.connect() as conn:
        left = conn.execute(text("SELECT count(*) FROM cached_results WHERE key = :k"), {"k": diag["id"]}).scalar()
    assert left == 0
    vid2, diag2 = _load_and_diagnose(client)
    assert vid2 != vid and diag2["id"] != diag["id"]
    assert client.get(f"{API}/diagnoses/{diag2['id']}").status_code == 200
    cand = diag2["candidates"][0]
    # the control study needs no recalibration: the candidate makes the criterion worse, so it is rejected
    assert cand["rejected"] is True and "worse" in cand["rejection_reason"]
    assert_422_at(client.post(f"{API}/diagnoses/{diag2['id']}/accept", json={"candidate": cand["name"]}),
                  "body", "confirm")
    ok = client.post(f"{API}/diagnoses/{diag2['id']}/accept", json={"candidate": cand["name"], "confirm": True})
    assert ok.status_code == 201, ok.text
    # a repeated POST shows the diagnosis as it is now: accepted
    now = client.post(f"{API}/diagnoses", json={"vehicle_id": vid2, "version": 1, "effects": [],
                                                 "recalibrate": ["steer_damping_Nms_per_rad"]})
    assert now.status_code == 200 and now.json()["cached"] is True
    assert now.json()["accepted_candidate"] == cand["name"] and now.json()["accepted_version"] == 2


def test_a_large_comparison_is_a_job(make_client):
    client = make_client(sync_comparison_samples=1000)
    vid = client.post(f"{API}/studies/control/load", json={}).json()["vehicle_id"]
    r = client.post(f"{API}/comparisons", json={"vehicle_id": vid})
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=120)
    assert job["state"] == "succeeded", job
    cid = job["result"]["id"]
    assert client.get(f"{API}/comparisons/{cid}").json()["vehicle_id"] == vid
