"""The command line (app/cli): every study command, its units and the README's examples' defaults."""

import csv
import io
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from app.cli import DEFAULT_PRESET, main, parse_overrides, parse_speeds
from app.cli.args import expand_speeds_kmh
from app.cli.output import pm_text
from app.cli.studies import shown_rows


def test_parse_speeds():
    assert parse_speeds("5:120:5") == {"start": 5.0, "stop": 120.0, "step": 5.0}
    assert parse_speeds("10,20, 30") == [10.0, 20.0, 30.0]
    assert parse_speeds("60") == [60.0]


def test_parse_overrides_nested_and_json_values():
    assert parse_overrides(["castor_trail_m=0.046", "tyre_shape.side_force_shape=1.2", "notes=abc"], None) == {
        "castor_trail_m": 0.046, "tyre_shape": {"side_force_shape": 1.2}, "notes": "abc"}


def test_root_locus_table(capsys):
    assert main(["root-locus", "--preset", "ttw_ct29", "--speeds", "5:120:5"]) == 0
    out, err = capsys.readouterr()
    assert "weave Re_1/s" in out and "weave f_Hz" in out and "weave zeta" in out and "critical speeds" in out
    assert "left out" in err  # 5 and 10 km/h are below the equivalent model's range (12.63 km/h)
    rows = [l for l in out.splitlines() if l.strip() and l.split()[0].replace(".", "").isdigit()]
    assert len(rows) == 22


def test_root_locus_csv_and_json_files(tmp_path, capsys):
    out_csv = tmp_path / "rl.csv"
    assert main(["root-locus", "--preset", "meijaard2007_benchmark", "--speeds", "10,20", "--format", "csv",
                 "-o", str(out_csv)]) == 0
    rows = list(csv.DictReader(io.StringIO(out_csv.read_text())))
    assert {r["mode"] for r in rows} >= {"capsize"} and {r["speed_kmh"] for r in rows} == {"10.0", "20.0"}
    assert main(["decay-rate", "--preset", "ttw_ct46", "--speeds", "20:40:10", "--format", "json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert body["speeds_kmh"] == [20.0, 30.0, 40.0] and "cached" not in body


def test_mode_shapes_and_simulate(capsys):
    assert main(["mode-shapes", "--preset", "ttw_ct29", "--speed", "60"]) == 0
    assert "weave" in capsys.readouterr().out
    assert main(["simulate", "--preset", "ttw_ct29", "--speed", "65", "--duration", "0.5", "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("time_s,steer_torque_Nm,steer_angle_deg,") and len(lines) == 502


def test_simulate_takes_the_peak_in_Nm_and_refuses_the_old_option(capsys):
    assert main(["simulate", "--speed", "65", "--duration", "0.2", "--peak-Nm", "10", "--format", "json"]) == 0
    assert max(json.loads(capsys.readouterr().out)["series"]["steer_torque_Nm"]) == pytest.approx(10.0, rel=1e-3)
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--speed", "65", "--peak-nm", "10"])
    assert info.value.code == 2 and "--peak-nm was renamed to --peak-Nm" in capsys.readouterr().err


def _core_run(speed_kmh=65.0, duration_s=3.0):
    from ttw_core.models import build_model
    from ttw_core.params.presets import get_preset
    from ttw_core.simulation import HalfSinePulse, simulate

    p = get_preset(DEFAULT_PRESET)
    return simulate(build_model(p.model, p.params), speed_kmh / 3.6, HalfSinePulse(20.0, 0.05),
                    duration_s=duration_s)


def test_the_readme_examples_use_the_default_vehicle(capsys):
    # Issue 14: `ttw mode-shapes --speed 60` and `ttw simulate --speed 65` exited 2 ("give --preset or --model").
    assert main(["mode-shapes", "--speed", "60"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{DEFAULT_PRESET} (sharp71_equivalent) at 60 km/h")
    assert main(["simulate", "--speed", "65"]) == 0
    assert capsys.readouterr().out.startswith(f"{DEFAULT_PRESET} (sharp71_equivalent) at 65 km/h")


def test_simulate_table_shows_the_peak_and_the_pulse_in_degrees(capsys):
    """The default table holds the steer peak and the pulse's start, peak and end (every 75th sample did not)."""
    assert main(["simulate", "--speed", "65"]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = next(i for i, l in enumerate(lines) if l.startswith("time_s"))
    assert lines[head].split()[:3] == ["time_s", "steer_torque_Nm", "steer_angle_deg"]
    rows = [l.split(None, 7) for l in lines[head + 1:]]
    assert 30 <= len(rows) <= 60
    notes = {r[7] if len(r) > 7 else "": r for r in rows}
    res = _core_run()
    delta_deg = np.degrees(res.outputs["steer_angle"])
    k = int(np.argmax(np.abs(delta_deg)))
    peak_row = next(r for note, r in notes.items() if "steer_angle_deg max" in note and float(r[0]) == pytest.approx(res.time_s[k]))
    assert float(peak_row[2]) == pytest.approx(delta_deg[k], rel=1e-3)
    assert 0.5 < delta_deg[k] < 2.0  # degrees, not radians (0.89 deg in the README)
    pulse = {note: float(r[1]) for note, r in notes.items() if note.startswith("pulse")}
    assert set(pulse) == {"pulse start", "pulse peak", "pulse end"} and pulse["pulse peak"] == pytest.approx(20.0, rel=1e-2)
    assert f"peak |steer_angle_deg| {abs(delta_deg[k]):.4g} at t = {res.time_s[k]:.4g} s" in "\n".join(lines)


def test_simulate_every(capsys):
    assert main(["simulate", "--speed", "65", "--duration", "1", "--every", "100", "--format", "table"]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = next(i for i, l in enumerate(lines) if l.startswith("time_s"))
    assert [float(l.split()[0]) for l in lines[head + 1:]] == pytest.approx(np.arange(0, 1.001, 0.1))
    assert main(["simulate", "--speed", "65", "--every", "0"]) == 2


def test_shown_rows_keeps_pulse_and_extrema():
    t = np.arange(3000) / 1000.0
    torque = np.where((t > 0.5) & (t < 0.55), 20 * np.sin(np.pi * (t - 0.5) / 0.05), 0.0)
    x = np.where(t > 0.5, np.exp(-3 * (t - 0.5)) * np.sin(2 * np.pi * 7.3 * (t - 0.5)), 0.0)
    rows, notes = shown_rows(t, torque, {"x": x}, even_rows=10, extrema_per_channel=3)
    assert int(np.argmax(x)) in rows and int(np.argmin(x)) in rows
    assert notes[int(np.argmax(x))] == "x max" and notes[int(np.argmin(x))] == "x min"
    assert int(np.argmax(torque)) in rows and "pulse peak" in notes[int(np.argmax(torque))]
    assert rows == sorted(set(rows)) and rows[0] == 0 and rows[-1] == len(t) - 1
    assert len(rows) <= 10 + 3 + 3


def test_root_locus_shows_the_real_part(capsys):
    """Issue 14: the capsize read "0 Hz, zeta -1" with no Re(lambda); the table and CSV now carry it."""
    from ttw_core.models import build_model
    from ttw_core.params.presets import get_preset
    from ttw_core.stability import eigen_sweep

    assert main(["root-locus", "--speeds", "30,60,90", "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    p = get_preset(DEFAULT_PRESET)
    sweep = eigen_sweep(build_model(p.model, p.params), np.array([30.0, 60.0, 90.0]) / 3.6)
    capsize = [float(r["real_part_per_s"]) for r in rows if r["mode"] == "capsize"]
    assert capsize == pytest.approx(sweep.mode("capsize").real_part_per_s, rel=1e-9)
    assert all(c > 0 for c in capsize)  # unstable, as the README says (no rider)


def test_expand_speeds_has_no_float_noise():
    assert expand_speeds_kmh({"start": 15, "stop": 120, "step": 2.5})[-1] == 120.0
    assert expand_speeds_kmh({"start": 0.1, "stop": 0.7, "step": 0.1}) == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    with pytest.raises(Exception, match="--speeds"):
        expand_speeds_kmh({"start": 1, "stop": 1e9, "step": 1e-3})


@pytest.mark.parametrize("x, se, text", [(2.1, 5e-4, "2.1000 ± 0.0005"), (2.099, 0.0012, "2.0990 ± 0.0012"),
                                         (11.0, 0.021, "11.000 ± 0.021"), (21690.0, 62.0, "21690 ± 60"),
                                         (1.398, math.inf, "1.398"), (-0.109, 0.02, "-0.109 ± 0.020")])
def test_pm_text_rounds_to_the_standard_error(x, se, text):
    assert pm_text(x, se) == text


def test_study_commands_do_not_import_the_web_stack():
    code = ("import sys; from app.cli import main; main(['models']); "
            "print(sorted(m for m in ('fastapi', 'sqlalchemy', 'uvicorn', 'app.services') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_fit_a_file(tmp_path, synthetic_log_csv, capsys):
    path = tmp_path / "run.csv"
    path.write_bytes(synthetic_log_csv)
    assert main(["fit", str(path), "--n-modes", "2"]) == 0
    out = capsys.readouterr().out
    assert "f [Hz]" in out and out.count(" ± ") >= 6  # frequency, decay rate and damping ratio of each mode
    assert main(["fit", str(path), "--n-modes", "2", "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(rows) == 2 and all(0 < float(r["frequency_hz_se"]) < 0.05 * float(r["frequency_hz"]) for r in rows)


def test_models_and_presets(capsys):
    assert main(["models"]) == 0 and "sharp71_equivalent" in capsys.readouterr().out
    assert main(["presets"]) == 0 and "ttw_ct15" in capsys.readouterr().out
    assert main(["presets", "ttw_ct29"]) == 0
    assert json.loads(capsys.readouterr().out)["parameters"]["castor_trail_m"] == 0.029


@pytest.mark.parametrize("argv, words", [
    (["root-locus", "--preset", "ttw_ct29", "--set", "castor_trail_m=9", "--speeds", "20"], "parameters.castor_trail_m"),
    (["root-locus", "--preset", "nope", "--speeds", "20"], "preset"),
    (["root-locus", "--preset", "ttw_ct29", "--speeds", "a:b"], "--speeds"),
    (["root-locus", "--model", "nope", "--speeds", "20"], "--model"),
    (["root-locus", "--preset", "ttw_ct29", "--model", "whipple_benchmark", "--speeds", "20"], "--model"),
    (["simulate", "--speed", "65", "--duration", "1000", "--rate", "1000"], "--duration"),
    (["fit", "no_such_file.csv"], "no such file"),
    (["mode-shapes", "--preset", "ttw_ct29", "--speed", "1"], "--speed"),
    (["presets", "nope"], "not found"),
])
def test_errors_exit_2_naming_the_field(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_fit_of_a_bad_file_names_the_problem(tmp_path, capsys):
    path = tmp_path / "junk.csv"
    path.write_text("a,b\n1,2\n")
    assert main(["fit", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: junk.csv: ") and "time_s" in err


def test_db_upgrade(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TTW_DATA_DIR", str(tmp_path / "d"))
    assert main(["db", "upgrade"]) == 0
    out = capsys.readouterr().out
    assert "revision 0004 (head 0004)" in out
    assert (tmp_path / "d" / "ttw.sqlite3").exists()


@pytest.mark.parametrize("module", ["app.cli.args", "app.cli.output", "app.cli.studies"])
def test_cli_doctests(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module))
    assert result.attempted > 0 and result.failed == 0
