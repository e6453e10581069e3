import subprocess
import sys
import textwrap
from pathlib import Path

from app.core.config import Settings, get_settings

ROOT = Path(__file__).resolve().parents[3]


def test_defaults():
    s = Settings()
    assert s.max_upload_mb == 50 and s.workers == 1 and s.api_token is None and s.cors_origins == []
    assert s.resolved_database_url == f"sqlite:///{Path('data').resolve() / 'ttw.sqlite3'}"


def test_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("TTW_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("TTW_MAX_UPLOAD_MB", "7.5")
    monkeypatch.setenv("TTW_API_TOKEN", "abc")
    monkeypatch.setenv("TTW_CORS_ORIGINS", "https://a.example, https://b.example")
    monkeypatch.setenv("TTW_WORKERS", "3")
    s = Settings()
    assert s.resolved_database_url == f"sqlite:///{tmp_path / 'ttw.sqlite3'}"
    assert s.max_upload_bytes == int(7.5 * 2**20)
    assert s.api_token.get_secret_value() == "abc" and "abc" not in repr(s)
    assert s.cors_origins == ["https://a.example", "https://b.example"]
    monkeypatch.setenv("TTW_CORS_ORIGINS", '["https://c.example"]')
    monkeypatch.setenv("TTW_DATABASE_URL", "postgresql+psycopg://u:p@db/ttw")
    monkeypatch.setenv("TTW_API_TOKEN", "")
    s = Settings()
    assert s.cors_origins == ["https://c.example"] and s.api_token is None
    assert s.resolved_database_url == "postgresql+psycopg://u:p@db/ttw"


def test_get_settings_is_cached(monkeypatch):
    assert get_settings() is get_settings()
    monkeypatch.setenv("TTW_PORT", "9999")
    assert get_settings().port != 9999
    get_settings.cache_clear()
    assert get_settings().port == 9999


def test_importing_the_app_builds_no_engine_and_touches_no_file(tmp_path):
    code = textwrap.dedent(f"""
        import os, sys
        os.chdir({str(tmp_path)!r})
        import sqlalchemy.engine.create as c
        calls = []
        real = c.create_engine
        c.create_engine = lambda *a, **k: calls.append(a) or real(*a, **k)
        import sqlalchemy
        sqlalchemy.create_engine = c.create_engine
        import app.main
        assert app.main.app.state.services is None
        assert calls == [], calls
        assert os.listdir('.') == [], os.listdir('.')
        print("ok")
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
