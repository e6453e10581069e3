"""Service settings (pydantic-settings, environment variables prefixed ``TTW_``).

Nothing is read at import time: call :func:`get_settings` (cached) or build a
:class:`Settings` explicitly (tests pass their own to ``create_app``).

=====================  ===========================================================
``TTW_DATABASE_URL``   any SQLAlchemy URL (``postgresql+psycopg://...`` included);
                       default ``sqlite:///<TTW_DATA_DIR>/ttw.sqlite3``
``TTW_DATA_DIR``       data directory, created on first start (default ``./data``)
``TTW_MAX_UPLOAD_MB``  largest accepted log upload (default 50)
``TTW_MAX_REQUEST_MB`` largest accepted JSON body (default 5)
``TTW_HOST``/``PORT``  bind address of ``ttw serve`` (default 127.0.0.1:8000)
``TTW_WORKERS``        uvicorn worker processes (default 1)
``TTW_API_TOKEN``      when set, every POST/PUT/DELETE needs ``Authorization: Bearer``
``TTW_CORS_ORIGINS``   comma-separated or JSON list of allowed origins (default: none,
                       CORS off)
=====================  ===========================================================
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

MB = 1024 * 1024


class Settings(BaseSettings):
    """All knobs of the service. Units in the names (``_mb``, ``_s``)."""

    model_config = SettingsConfigDict(env_prefix="TTW_", env_file=None, extra="ignore")

    database_url: str | None = Field(None, description="SQLAlchemy URL; default: SQLite file in data_dir")
    data_dir: Path = Field(Path("data"), description="Data directory (created on first start)")
    max_upload_mb: float = Field(50.0, gt=0, description="Largest accepted log upload [MB]")
    max_request_mb: float = Field(5.0, gt=0, description="Largest accepted JSON request body [MB]")
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    workers: int = Field(1, ge=1, le=64, description="uvicorn worker processes")
    log_level: str = "info"

    api_token: SecretStr | None = Field(None, description="Bearer token required for writes when set")
    cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)

    migrate_on_start: bool = Field(True, description="Upgrade the schema to head in the lifespan")
    #: Most speeds one sweep may have (422 above).
    max_speeds_per_sweep: int = Field(20_000, ge=1)
    #: Sweeps with more speeds than this run as background jobs (202).
    sync_speeds_limit: int = Field(2_000, ge=1)
    #: Most samples (duration x rate) one simulation may produce (422 above).
    max_simulation_samples: int = Field(200_000, ge=1)
    #: Simulations with more samples than this run as background jobs (202).
    sync_simulation_samples: int = Field(50_000, ge=1)
    #: Fits of logs with more samples than this run as background jobs (202).
    sync_fit_samples: int = Field(100_000, ge=1)
    job_workers: int = Field(2, ge=1, le=64, description="Threads running background jobs")
    job_heartbeat_s: float = Field(5.0, gt=0, description="Interval at which running jobs are marked alive")
    #: In-process LRU in front of the result table: entries (0 disables it) and size [MB].
    memory_cache_entries: int = Field(256, ge=0)
    memory_cache_mb: float = Field(64.0, ge=0)

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _split_origins(cls, value: Any) -> Any:
        if isinstance(value, str):
            text = value.strip()
            if not text:
                return []
            if text.startswith("["):
                return json.loads(text)
            return [part.strip() for part in text.split(",") if part.strip()]
        return value

    @field_validator("api_token", mode="before")
    @classmethod
    def _empty_token_is_none(cls, value: Any) -> Any:
        if isinstance(value, str) and not value.strip():
            return None
        return value

    @property
    def resolved_data_dir(self) -> Path:
        return self.data_dir.expanduser().resolve()

    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{self.resolved_data_dir / 'ttw.sqlite3'}"

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * MB)

    @property
    def max_request_bytes(self) -> int:
        return int(self.max_request_mb * MB)


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings, read from the environment once."""
    return Settings()
