"""Fixtures of the service tests: each test gets its own data directory and SQLite file.

A database migrated once per session (from empty, by Alembic) is copied for each test, so
every test starts from the real schema without paying for the migration again; the
migration tests themselves start from empty databases.
"""

from __future__ import annotations

import os
import shutil
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pytest

warnings.filterwarnings("ignore", message=".*httpx2.*")

from fastapi.testclient import TestClient  # noqa: E402

from app.core.config import Settings, get_settings  # noqa: E402
from app.main import create_app  # noqa: E402
from pg import new_test_database, postgres_server, postgres_template  # noqa: E402,F401  (fixtures)

from helpers import TOKEN  # noqa: E402


@pytest.fixture(autouse=True)
def _isolated_environment(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """No TTW_* variable of the developer's shell leaks into a test."""
    for key in list(os.environ):
        if key.startswith("TTW_"):
            monkeypatch.delenv(key, raising=False)
    get_settings.cache_clear()
    yield
    get_settings.cache_clear()


@pytest.fixture(scope="session")
def migrated_template(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from app.db import migrate
    from app.db.session import create_database

    path = tmp_path_factory.mktemp("template") / "ttw.sqlite3"
    db = create_database(f"sqlite:///{path}")
    migrate.upgrade(db.engine)
    with db.engine.connect() as conn:  # fold the WAL into the main file before copying it
        conn.exec_driver_sql("PRAGMA wal_checkpoint(TRUNCATE)")
    db.dispose()
    return path


@pytest.fixture
def make_settings(tmp_path: Path, migrated_template: Path, new_test_database) -> Callable[..., Settings]:
    counter = iter(range(1000))

    def make(**overrides: Any) -> Settings:
        data_dir = tmp_path / f"data{next(counter)}"
        data_dir.mkdir()
        values: dict[str, Any] = {}
        url = new_test_database()   # PostgreSQL with TTW_TEST_POSTGRES=1 (tests/app/pg.py), else SQLite
        if url is None:
            shutil.copy(migrated_template, data_dir / "ttw.sqlite3")
        else:
            values["database_url"] = url
        # Jobs run in threads here (tests monkeypatch computations); the real-server tests use processes,
        # the Dask tests (tests/app/services/test_dask*.py) a LocalCluster of their own.
        values.update({"data_dir": data_dir, "job_workers": 2, "job_heartbeat_s": 0.5,
                       "job_processes": False, "job_engine": "local"})
        values.update(overrides)
        return Settings(**values)
    return make


@pytest.fixture
def make_client(make_settings) -> Iterator[Callable[..., TestClient]]:
    """``make_client(**settings)``: a TestClient with its lifespan running, on a fresh database."""
    clients: list[TestClient] = []

    def make(settings: Settings | None = None, **overrides: Any) -> TestClient:
        client = TestClient(create_app(settings or make_settings(**overrides)), raise_server_exceptions=False)
        client.__enter__()
        clients.append(client)
        return client
    yield make
    for client in clients:
        client.__exit__(None, None, None)


@pytest.fixture
def client(make_client) -> TestClient:
    return make_client()


@pytest.fixture
def token_client(make_client) -> TestClient:
    """Writes need ``Authorization: Bearer TOKEN``."""
    return make_client(api_token=TOKEN)


@pytest.fixture
def count_core_calls(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Counts calls of the core functions the services use (eigen_sweep, mode_shapes, simulate, fit_log)."""
    import ttw_core.fitting as fitting
    import ttw_core.simulation as simulation
    from ttw_core import stability

    counts = {"eigen_sweep": 0, "mode_shapes": 0, "simulate": 0, "fit_log": 0}

    def counting(module, name):
        original = getattr(module, name)

        def wrapper(*args, **kwargs):
            counts[name] += 1
            return original(*args, **kwargs)
        monkeypatch.setattr(module, name, wrapper)

    counting(stability, "eigen_sweep")
    counting(stability, "mode_shapes")
    counting(simulation, "simulate")
    counting(fitting, "fit_log")
    return counts


@pytest.fixture(scope="session")
def synthetic_log_csv() -> bytes:
    """A steering-impulse log made with the core: CT29 at 77 km/h, 0.5 s pre-trigger, noise 1e-4 rad."""
    from ttw_core.io import TrackLog, write_csv
    from ttw_core.models import build_model
    from ttw_core.params.presets import get_preset
    from ttw_core.simulation import HalfSinePulse, simulate

    preset = get_preset("ttw_ct29")
    model = build_model(preset.model, preset.params)
    res = simulate(model, 77 / 3.6, HalfSinePulse(20.0, 0.05), duration_s=3.0, pre_trigger_s=0.5)
    rng = np.random.default_rng(0)
    t = res.time_s
    channels = {"steer_angle": res.outputs["steer_angle"] + rng.normal(0, 1e-4, t.size),
                "tilt_lever_angle": res.outputs["tilt_lever_angle"] + rng.normal(0, 1e-4, t.size)}
    log = TrackLog(t, channels, 77 / 3.6, 0.029, name="synthetic ct29 77 km/h")
    return write_csv(log, angle_unit="deg").encode()
