"""Track-log readers, validation, writer, impulse detection (ttw_core.io.logs)."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from ttw_core.io import (
    LogFormatError,
    TrackLog,
    detect_impulse,
    example_log_path,
    free_decay_window,
    log_format,
    read_csv,
    read_log,
    read_mat,
    write_csv,
)
from ttw_core.io import check_window

DEG = math.pi / 180.0


def csv_text(n=300, dt=1e-3, header="time_s,steer_angle_deg,tilt_lever_angle_rad", sep=",", decimal=".",
             rows=None, comments=("# a comment",)):
    lines = list(comments) + [header.replace(",", sep)]
    for i in range(n):
        t = i * dt
        vals = [f"{t:.6f}", f"{math.sin(7 * t):.9f}", f"{0.01 * math.cos(3 * t):.9f}"]
        vals = vals[:len(header.split(","))]
        if decimal != ".":
            vals = [v.replace(".", decimal) for v in vals]
        lines.append(sep.join(vals))
    if rows:
        for i, r in rows.items():
            lines[len(comments) + 1 + i] = r
    return "\n".join(lines) + "\n"


def error_of(fn, *args, **kwargs) -> LogFormatError:
    with pytest.raises(LogFormatError) as exc:
        fn(*args, **kwargs)
    return exc.value


# --- reading ---------------------------------------------------------------------------------

def test_read_csv_converts_to_si_and_keeps_metadata():
    log = read_csv(csv_text().encode(), speed_kmh=77, castor_trail_mm=29, notes="run 3", name="r3.csv")
    t = np.arange(300) * 1e-3
    assert_allclose(log.time_s, t, rtol=0, atol=1e-12)
    assert_allclose(log.channels["steer_angle"], np.round(np.sin(7 * t), 9) * DEG, rtol=1e-12, atol=1e-15)
    assert_allclose(log.channels["tilt_lever_angle"], np.round(0.01 * np.cos(3 * t), 9), rtol=0, atol=1e-15)
    assert log.units == {"steer_angle": "rad", "tilt_lever_angle": "rad"}
    assert log.source_units == {"steer_angle": "deg", "tilt_lever_angle": "rad"}
    assert_allclose(log.speed_mps, 77 / 3.6, rtol=1e-15)
    assert_allclose(log.speed_kmh, 77, rtol=1e-15)
    assert_allclose(log.castor_trail_m, 0.029, rtol=1e-15)
    assert log.notes == "run 3" and log.name == "r3.csv"
    assert_allclose(log.sample_rate_hz, 1000.0, rtol=1e-9)
    assert log.metadata["castor_trail_mm"] == pytest.approx(29)
    assert not log.time_s.flags.writeable and not log.channels["steer_angle"].flags.writeable


def test_semicolon_with_decimal_comma_and_bom_and_blank_lines():
    text = "\ufeff" + csv_text(sep=";", decimal=",").replace("\n# a comment", "\n\n# a comment")
    log = read_csv(text.encode("utf-8"), speed_kmh=50)
    ref = read_csv(csv_text().encode(), speed_kmh=50)
    assert_allclose(log.channels["steer_angle"], ref.channels["steer_angle"], rtol=0, atol=0)


def test_path_bytes_and_file_object_give_the_same_log(tmp_path):
    p = tmp_path / "run.csv"
    p.write_text(csv_text())
    a = read_csv(p, speed_kmh=30)
    b = read_csv(p.read_bytes(), speed_kmh=30)
    c = read_csv(io.BytesIO(p.read_bytes()), speed_kmh=30)
    assert a.name == "run.csv" and b.name == "<bytes>"
    for other in (b, c):
        assert_array_equal(a.time_s, other.time_s)
        assert_array_equal(a.channels["steer_angle"], other.channels["steer_angle"])


def test_metadata_from_comments_and_arguments_win():
    text = csv_text(comments=("# speed_kmh: 65", "# castor_trail_mm = 46", "# notes: line one",
                              "# notes: line two", "# name: hit 7"))
    log = read_csv(text.encode())
    assert log.speed_kmh == pytest.approx(65) and log.castor_trail_mm == pytest.approx(46)
    assert log.notes == "line one\nline two" and log.name == "hit 7"
    log2 = read_csv(text.encode(), speed_kmh=20, castor_trail_mm=15, notes="mine", name="x")
    assert log2.speed_kmh == pytest.approx(20) and log2.castor_trail_mm == pytest.approx(15)
    assert log2.notes == "mine" and log2.name == "x"


def test_name_comment_wins_over_the_file_name_and_names_the_upload(tmp_path):
    """Issue 14: an upload passes its file name as ``filename``; the file's own ``# name:`` line names the
    log, the file name is the fallback and the label of error messages."""
    text = csv_text(comments=("# speed_kmh: 65", "# name: hit 7"))
    assert read_csv(text.encode(), filename="upload.csv").name == "hit 7"
    path = tmp_path / "run.csv"
    path.write_text(text)
    assert read_csv(path).name == "hit 7" and read_log(path).name == "hit 7"
    assert read_csv(csv_text(comments=("# speed_kmh: 65",)).encode(), filename="upload.csv").name == "upload.csv"
    assert read_csv(text.encode(), filename="upload.csv", name="mine").name == "mine"
    with pytest.raises(LogFormatError, match="upload.csv has no header row"):
        read_csv(b"# speed_kmh: 65\n", filename="upload.csv")


def test_log_format_from_suffix_then_content():
    assert [log_format(f) for f in ("a.MAT", "a.csv", "a.txt", "a.tsv", "a.bin", None)] == \
        ["mat", "csv", "csv", "csv", None, None]
    assert log_format("a.bin", b"MATLAB 5.0 MAT-file") == "mat" and log_format(None, b"time_s,x") == "csv"
    assert log_format("a.csv", b"MATLAB 5.0") == "csv"            # the suffix decides first


def test_comment_lines_between_data_rows_are_skipped():
    text = csv_text().replace("\n0.100000,", "\n# marker: hit\n0.100000,")
    log = read_csv(text.encode(), speed_kmh=40)
    assert log.n_samples == 300


def test_empty_cells_read_as_nan_outside_the_window_is_fine():
    text = csv_text(rows={10: "0.010000,,0.01"})
    log = read_csv(text.encode(), speed_kmh=40)
    assert math.isnan(log.channels["steer_angle"][10])
    i0, i1 = check_window(log.time_s, log.channels, (0.05, 0.299))
    assert i0 == 50 and i1 == 300


def test_shipped_example_log_is_small_labelled_and_readable():
    path = example_log_path()
    assert path.stat().st_size < 100_000
    head = path.read_text().splitlines()[0]
    assert head.startswith("#") and "SYNTHETIC" in head
    log = read_csv(path)   # speed and trail come from its header comments
    assert log.speed_kmh == pytest.approx(77) and log.castor_trail_mm == pytest.approx(29)
    assert set(log.channels) == {"steer_angle", "tilt_lever_angle"}
    assert log.sample_rate_hz == pytest.approx(1000.0)


# --- malformed files: each names the field, the row and the column -----------------------------

def test_no_time_column():
    e = error_of(read_csv, csv_text(header="t,steer_angle_deg,tilt_lever_angle_rad").encode(), speed_kmh=1)
    assert e.field == "time_s" and e.column == "time_s" and "'t'" in str(e)
    e = error_of(read_csv, csv_text(header="time_ms,steer_angle_deg,tilt_lever_angle_rad").encode(), speed_kmh=1)
    assert "time_ms" in str(e) and "seconds" in str(e)


def test_non_monotonic_time_names_the_row_and_line():
    text = csv_text(rows={120: "0.118000,0.1,0.1"})
    e = error_of(read_csv, text.encode(), speed_kmh=1)
    assert e.field == "time_s" and e.column == "time_s" and e.row == 120
    # line 1 is the comment, line 2 the header: sample i is on line i + 3
    assert e.line == 123 and "not increasing" in str(e) and "line 123" in str(e) and "0.118 s after 0.119 s" in str(e)


def test_repeated_time_is_non_monotonic():
    e = error_of(read_csv, csv_text(rows={5: "0.004000,0.1,0.1"}).encode(), speed_kmh=1)
    assert e.row == 5 and "not increasing" in str(e)


def test_non_uniform_time_states_the_tolerance():
    e = error_of(read_csv, csv_text(rows={200: "0.200050,0.1,0.1"}).encode(), speed_kmh=1)   # 5 % late
    assert e.field == "time_s" and e.row == 200 and "1%" in str(e) and "not uniformly sampled" in str(e)
    # 0.5 % jitter is inside the 1 % tolerance
    read_csv(csv_text(rows={200: "0.200005,0.1,0.1"}).encode(), speed_kmh=1)


def test_nan_time_is_refused():
    e = error_of(read_csv, csv_text(rows={7: "nan,0.1,0.1"}).encode(), speed_kmh=1)
    assert e.field == "time_s" and e.row == 7


def test_fewer_than_200_samples():
    e = error_of(read_csv, csv_text(n=199).encode(), speed_kmh=1)
    assert e.field == "time_s" and "200" in str(e)
    assert read_csv(csv_text(n=200).encode(), speed_kmh=1).n_samples == 200


@pytest.mark.parametrize("col, what", [("steer_angle_mrad", "unknown unit 'mrad'"),
                                        ("steer_angle", "no unit suffix"),
                                        ("steer_torque_deg", "unknown unit 'deg'")])
def test_unknown_units_name_the_column(col, what):
    e = error_of(read_csv, csv_text(header=f"time_s,{col}").encode(), speed_kmh=1)
    assert e.field == "units" and e.column == col and what in str(e)


def test_unknown_column_raises_unless_ignored():
    text = csv_text(header="time_s,steer_angle_deg,gps_speed").encode()
    e = error_of(read_csv, text, speed_kmh=1)
    assert e.field == "column" and e.column == "gps_speed"
    log = read_csv(text, speed_kmh=1, extra_columns="ignore")
    assert list(log.channels) == ["steer_angle"]


def test_duplicate_signal_and_no_signal():
    e = error_of(read_csv, csv_text(header="time_s,steer_angle_deg,steer_angle_rad").encode(), speed_kmh=1)
    assert e.column == "steer_angle_rad" and "twice" in str(e)
    e = error_of(read_csv, "\n".join(["time_s"] + [str(i * 1e-3) for i in range(300)]).encode(), speed_kmh=1)
    assert e.field == "column" and "no signal column" in str(e)


def test_bad_number_and_bad_field_count_name_row_line_and_column():
    e = error_of(read_csv, csv_text(rows={33: "0.033000,abc,0.1"}).encode(), speed_kmh=1)
    assert (e.field, e.row, e.column, e.line) == ("value", 33, "steer_angle_deg", 36) and "'abc'" in str(e)
    e = error_of(read_csv, csv_text(rows={40: "0.040000,0.1"}).encode(), speed_kmh=1)
    assert (e.field, e.row, e.line) == ("value", 40, 43) and "2 fields" in str(e)


def test_size_limit_is_checked_before_reading(tmp_path):
    big = tmp_path / "big.csv"
    with open(big, "wb") as f:           # sparse: 50 MiB + 1 byte without writing them
        f.truncate(50 * 2 ** 20 + 1)
    e = error_of(read_csv, big, speed_kmh=1)
    assert e.field == "file" and "50.0 MiB" in str(e)
    e = error_of(read_csv, csv_text().encode(), speed_kmh=1, max_bytes=1000)
    assert e.field == "file"


@pytest.mark.parametrize("speed", [None, -5, 0, float("nan"), float("inf"), "fast"])
def test_speed_is_required_finite_and_positive(speed):
    e = error_of(read_csv, csv_text().encode(), speed_kmh=speed)
    assert e.field == "speed_kmh"


def test_non_finite_castor_trail_and_non_utf8_and_empty():
    assert error_of(read_csv, csv_text().encode(), speed_kmh=1, castor_trail_mm=float("nan")).field == \
        "castor_trail_mm"
    e = error_of(read_csv, b"time_s,steer_angle_deg\n0.0,\xff\xfe\n", speed_kmh=1)
    assert e.field == "file" and "UTF-8" in str(e)
    assert error_of(read_csv, b"# only a comment\n", speed_kmh=1).field == "file"


def test_log_format_error_is_a_value_error_with_a_json_body():
    e = error_of(read_csv, csv_text(rows={33: "0.033000,abc,0.1"}).encode(), speed_kmh=1)
    assert isinstance(e, ValueError)
    body = json.loads(json.dumps(e.to_dict()))
    assert body["row"] == 33 and body["column"] == "steer_angle_deg" and body["field"] == "value"


def test_nan_inside_the_analysed_window_is_refused():
    log = read_csv(csv_text(rows={150: "0.150000,inf,0.1"}).encode(), speed_kmh=1)
    e = error_of(check_window, log.time_s, log.channels, (0.05, 0.29))
    assert (e.field, e.row, e.column) == ("window", 150, "steer_angle") and "inf" in str(e)
    e = error_of(check_window, log.time_s, log.channels, (0.0, 0.15))
    assert e.field == "window" and "200" in str(e)   # 151 samples


# --- MATLAB files ------------------------------------------------------------------------------

def mat_bytes(**variables):
    from scipy.io import savemat
    buf = io.BytesIO()
    savemat(buf, variables)
    return buf.getvalue()


def test_read_mat_with_metadata_variables():
    t = np.arange(400) * 2e-3
    data = mat_bytes(time_s=t[:, None], steer_angle_deg=np.sin(5 * t)[None, :], roll_angle_rad=0.1 * t,
                     speed_kmh=65.0, castor_trail_mm=29.0, notes="bench run")
    log = read_mat(data)
    assert_allclose(log.time_s, t, rtol=0, atol=0)
    assert_allclose(log.channels["steer_angle"], np.sin(5 * t) * DEG, rtol=1e-15)
    assert_allclose(log.channels["roll_angle"], 0.1 * t, rtol=0, atol=0)
    assert log.speed_kmh == pytest.approx(65) and log.castor_trail_mm == pytest.approx(29)
    assert log.notes == "bench run"
    assert read_log(data).n_samples == 400          # sniffed from the MATLAB header


def test_read_mat_errors():
    t = np.arange(400) * 1e-3
    e = error_of(read_mat, mat_bytes(steer_angle_deg=t), speed_kmh=1)
    assert e.field == "time_s"
    e = error_of(read_mat, mat_bytes(time_s=t, steer_angle_deg=np.ones((400, 2))), speed_kmh=1)
    assert e.field == "column" and e.column == "steer_angle_deg"
    e = error_of(read_mat, mat_bytes(time_s=t, steer_angle_deg=t[:300]), speed_kmh=1)
    assert e.column == "steer_angle_deg" and "300" in str(e)
    e = error_of(read_mat, mat_bytes(time_s=t, steer_angle_mrad=t), speed_kmh=1)
    assert e.field == "units" and e.column == "steer_angle_mrad"
    e = error_of(read_mat, mat_bytes(time_s=t[::-1].copy(), steer_angle_deg=t), speed_kmh=1)
    assert e.field == "time_s" and e.row == 1
    assert error_of(read_mat, mat_bytes(time_s=t, steer_angle_deg=t)).field == "speed_kmh"
    assert error_of(read_mat, b"not a mat file at all" * 10, speed_kmh=1).field == "file"


def test_read_mat_refuses_v73_hdf5_with_advice():
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 ."
    header = header.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    e = error_of(read_mat, header + b"\x00" * 512, speed_kmh=1)
    assert e.field == "file" and "v7.3" in str(e)


def test_read_log_dispatch(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text(csv_text())
    assert read_log(p, speed_kmh=1).n_samples == 300
    q = tmp_path / "a.mat"
    q.write_bytes(mat_bytes(time_s=np.arange(300) * 1e-3, steer_angle_rad=np.zeros(300)))
    assert read_log(q, speed_kmh=1).n_samples == 300
    assert read_log(csv_text().encode(), speed_kmh=1).n_samples == 300
    assert read_log(p.read_bytes(), format="csv", speed_kmh=1).n_samples == 300
    with pytest.raises(ValueError):
        read_log(p, format="xlsx", speed_kmh=1)


# --- TrackLog and the writer -------------------------------------------------------------------

def test_tracklog_validates_like_a_file():
    t = np.arange(300) * 1e-3
    with pytest.raises(LogFormatError, match="unknown channel"):
        TrackLog(t, {"yaw_rate": t}, speed_mps=10.0)
    with pytest.raises(LogFormatError, match="shape"):
        TrackLog(t, {"steer_angle": t[:-1]}, speed_mps=10.0)
    with pytest.raises(LogFormatError):
        TrackLog(t, {"steer_angle": t}, speed_mps=-1.0)
    with pytest.raises(LogFormatError):
        TrackLog(t[::-1], {"steer_angle": t}, speed_mps=1.0)
    log = TrackLog(t, {"steer_angle": t}, speed_mps=10.0)
    w = log.window(0.05, 0.26)
    assert w.n_samples == 211 and w.time_s[0] == pytest.approx(0.05)


def test_write_csv_round_trip_exact(tmp_path):
    log = read_csv(example_log_path())
    p = tmp_path / "copy.csv"
    text = write_csv(log, p)
    back = read_csv(p)
    assert text == p.read_text()
    assert_array_equal(back.time_s, log.time_s)
    for k in log.channels:
        assert_array_equal(back.channels[k], log.channels[k])
    assert (back.speed_mps, back.castor_trail_m, back.notes, back.name) == \
        (pytest.approx(log.speed_mps, rel=1e-15), pytest.approx(log.castor_trail_m, rel=1e-15), log.notes, log.name)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fs=st.floats(50.0, 5000.0), n=st.integers(200, 400), t0=st.floats(-10.0, 100.0),
       unit=st.sampled_from(["rad", "deg"]), seed=st.integers(0, 2 ** 31),
       names=st.sets(st.sampled_from(["steer_angle", "tilt_lever_angle", "roll_angle", "steer_torque"]),
                     min_size=1))
def test_property_csv_round_trip(fs, n, t0, unit, seed, names):
    rng = np.random.default_rng(seed)
    t = t0 + np.arange(n) / fs
    chans = {k: rng.normal(scale=rng.uniform(1e-6, 10.0), size=n) for k in sorted(names)}
    log = TrackLog(t, chans, speed_mps=float(rng.uniform(1, 40)), castor_trail_m=0.029, notes="a\nb", name="p")
    back = read_csv(write_csv(log, angle_unit=unit).encode())
    assert_array_equal(back.time_s, log.time_s)
    for k in chans:
        # rad round-trips exactly; deg goes through one multiply and one divide
        assert_allclose(back.channels[k], log.channels[k], rtol=0 if unit == "rad" else 1e-15, atol=0)
    assert back.source_units == {k: (unit if k != "steer_torque" else "Nm") for k in chans}


# --- impulse and free-decay window -------------------------------------------------------------

def impulse_log(with_torque: bool, seed=0, pre=1.0, pulse=0.03, noise=0.02):
    rng = np.random.default_rng(seed)
    dt = 1e-3
    t = np.arange(int(5.0 / dt)) * dt
    torque = np.where((t >= pre) & (t < pre + pulse), 20.0 * np.sin(np.pi * (t - pre) / pulse), 0.0)
    y = np.zeros_like(t)
    for f, s, g in ((2.0, 1.5, 0.04), (8.0, 6.0, 0.06)):
        h = g * np.exp(-s * t) * np.sin(2 * np.pi * f * t)
        y += np.convolve(torque, h)[:t.size] * dt
    y = y + noise * np.abs(y).max() * rng.standard_normal(t.size) + 0.001
    chans = {"steer_angle": y}
    if with_torque:
        chans["steer_torque"] = torque + 0.2 * rng.standard_normal(t.size)
    return TrackLog(t, chans, speed_mps=20.0)


def test_detect_impulse_from_torque():
    log = impulse_log(True)
    imp = detect_impulse(log)
    assert imp.method == "torque_peak" and imp.source_channel == "steer_torque"
    assert imp.time_s == pytest.approx(1.015, abs=0.003)          # half-sine peak at pre + pulse/2
    assert 1.027 <= imp.end_time_s <= 1.031                        # pulse ends at 1.030 s
    start, stop = free_decay_window(log)
    assert start == imp.end_time_s and stop > start + 2.0


def test_detect_impulse_from_the_signal_without_torque():
    for seed in range(5):
        log = impulse_log(False, seed)
        imp = detect_impulse(log)
        assert imp.method == "signal_onset" and imp.source_channel == "steer_angle"
        assert 1.0 <= imp.time_s <= 1.03                       # response onset, within the 30 ms hit
        assert 1.03 <= imp.end_time_s <= 1.1                   # first extremum, after the hit ended
        start, stop = free_decay_window(log)
        assert start == imp.end_time_s and 2.5 < stop <= log.time_s[-1]


def test_detect_impulse_needs_a_response():
    t = np.arange(1000) * 1e-3
    quiet = TrackLog(t, {"steer_angle": 1e-4 * np.random.default_rng(1).standard_normal(1000)}, speed_mps=5.0)
    with pytest.raises(ValueError, match="no response"):
        detect_impulse(quiet)


def test_a_drift_is_not_an_impulse():
    t = np.arange(5000) * 1e-3
    rng = np.random.default_rng(4)
    drifting = TrackLog(t, {"steer_angle": 1e-3 * t + 1e-4 * rng.standard_normal(t.size)}, speed_mps=5.0)
    with pytest.raises(ValueError, match="no response"):
        detect_impulse(drifting)


def test_free_decay_window_needs_the_decay_in_the_record():
    log = impulse_log(False)
    late = log.window(0.0, 1.1)               # the record stops 0.1 s after the hit
    with pytest.raises(ValueError, match="free decay"):
        free_decay_window(late)


def test_detect_impulse_accepts_arrays():
    log = impulse_log(False)
    a = detect_impulse(log.time_s, {"steer_angle": log.channels["steer_angle"]})
    assert a == detect_impulse(log)
    with pytest.raises(ValueError, match="channels"):
        detect_impulse(log.time_s)


def test_speed_and_trail_in_display_units_carry_no_float_noise():
    """30 km/h stored as 30 / 3.6 m/s reads back as 30.0, not 30.000000000000004 (headers, study metadata and stored
    rows all take the property)."""
    from ttw_core.io import TrackLog, write_csv

    t = np.arange(300) * 1e-3
    log = TrackLog(t, {"steer_angle": np.zeros(300)}, speed_mps=30 / 3.6, castor_trail_m=0.0029 * 10)
    assert 30 / 3.6 * 3.6 != 30.0 and log.speed_kmh == 30.0 and log.castor_trail_mm == 29.0
    assert "# speed_kmh: 30.0\n" in write_csv(log) and "# castor_trail_mm: 29.0\n" in write_csv(log)
