import csv
import io
import json

import pytest

from app.cli import main, parse_overrides, parse_speeds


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
    assert "weave f_Hz" in out and "critical speeds" in out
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
    assert lines[0].startswith("time_s,steer_torque_nm,steer_angle") and len(lines) == 502


def test_fit_a_file(tmp_path, synthetic_log_csv, capsys):
    path = tmp_path / "run.csv"
    path.write_bytes(synthetic_log_csv)
    assert main(["fit", str(path), "--n-modes", "2"]) == 0
    assert "f_Hz" in capsys.readouterr().out


def test_models_and_presets(capsys):
    assert main(["models"]) == 0 and "sharp71_equivalent" in capsys.readouterr().out
    assert main(["presets"]) == 0 and "ttw_ct15" in capsys.readouterr().out
    assert main(["presets", "ttw_ct29"]) == 0
    assert json.loads(capsys.readouterr().out)["parameters"]["castor_trail_m"] == 0.029


@pytest.mark.parametrize("argv, words", [
    (["root-locus", "--preset", "ttw_ct29", "--set", "castor_trail_m=9", "--speeds", "20"], "parameters.castor_trail_m"),
    (["root-locus", "--preset", "nope", "--speeds", "20"], "preset"),
    (["root-locus", "--preset", "ttw_ct29", "--speeds", "a:b"], "--speeds"),
    (["root-locus", "--speeds", "20"], "--preset"),
    (["mode-shapes", "--preset", "ttw_ct29", "--speed", "1"], "speed_kmh"),
    (["presets", "nope"], "not found"),
])
def test_errors_exit_2_naming_the_field(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_db_upgrade(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TTW_DATA_DIR", str(tmp_path / "d"))
    assert main(["db", "upgrade"]) == 0
    out = capsys.readouterr().out
    assert "revision 0003 (head 0003)" in out
    assert (tmp_path / "d" / "ttw.sqlite3").exists()
