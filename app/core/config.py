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
``TTW_API_TOKEN_READS`` when true (and a token is set), GETs need a token too
``TTW_API_READ_TOKEN`` a read-only token: GETs and analyses (which write only to the cache)
``TTW_KEEP_ALIVE_S``   idle keep-alive of ``ttw serve`` (default 75 s, above clients' 5-60 s)
``TTW_MAX_COLUMNS``/``TTW_MAX_SAMPLES``/``TTW_MAX_INFLATED_MB``  log parsing limits
``TTW_CORS_ORIGINS``   comma-separated or JSON list of allowed origins (default: none,
                       CORS off)
=====================  ===========================================================
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal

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
    #: With a token set: GETs need a token too (the write token or the read token).
    api_token_reads: bool = False
    #: A read-only token: GETs and analyses (root locus, decay rate, mode shapes, simulations, fits:
    #: they write only to the result cache); never uploads, edits, deletes, comparisons or diagnoses.
    api_read_token: SecretStr | None = None
    #: Idle keep-alive timeout of ``ttw serve`` [s]: well above common client idle expiry (5-60 s),
    #: so the server never closes a connection a client is about to reuse.
    keep_alive_s: float = Field(75.0, gt=0)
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
    job_workers: int = Field(2, ge=1, le=64, description="Threads running long background jobs")
    #: Run job computations in worker processes (spawned once, reused): the server's own process
    #: (event loop, /health, request threads) never waits for a computation's GIL. False: threads.
    job_processes: bool = True
    #: Threads running short jobs (cost below ``short_job_cost``), so they never wait behind diagnoses.
    short_job_workers: int = Field(1, ge=1, le=64)
    #: Jobs whose estimated run time [s] is below this go to the short queue (see ``app.services.jobs``).
    short_job_s: float = Field(5.0, gt=0)
    #: Comparisons of logs with more samples than this in total run as background jobs (202).
    sync_comparison_samples: int = Field(50_000, ge=1)
    #: Most parameter sets one parameter study may analyse (grid points, or samples with the AB rows of
    #: the Saltelli design), and most eigen-analyses (sets x speeds); 422 above, naming the field.
    max_study_points: int = Field(200_000, ge=1)
    max_study_eigen_analyses: int = Field(20_000_000, ge=1)
    #: Request threads that may compute at once (parse an upload, run a synchronous analysis or
    #: comparison); the others wait on a semaphore without holding the GIL, so the event loop and
    #: /health stay responsive under many clients. About the number of cores.
    compute_threads: int = Field(2, ge=1, le=64)
    #: Threads serving synchronous requests (anyio's limiter); the DB pool is sized from it.
    request_threads: int = Field(40, ge=1, le=1000)
    #: Database connections per process (default: request_threads + all job workers + 4).
    db_pool_size: int | None = Field(None, ge=1)
    #: Most columns of a CSV log / variables of a .mat log; most samples of a log.
    max_columns: int = Field(64, ge=2)
    max_samples: int = Field(5_000_000, ge=200)
    #: Most a .mat upload may inflate to [MB] (default 4 x TTW_MAX_UPLOAD_MB).
    max_inflated_mb: float | None = Field(None, gt=0)
    #: Deepest nesting of a JSON body (422 above) and most validation errors listed in a 422.
    max_json_depth: int = Field(32, ge=4)
    max_error_items: int = Field(20, ge=1)
    job_heartbeat_s: float = Field(5.0, gt=0, description="Interval at which running jobs are marked alive")
    #: Where long background jobs run: ``dask`` (default: a Dask LocalCluster started with the service,
    #: or the cluster at ``dask_scheduler``) or ``local`` (the service's own worker processes or threads,
    #: see ``job_processes``). Short jobs always run locally (see ``app.services.jobs``).
    job_engine: Literal["dask", "local"] = "dask"
    #: Address of an existing Dask scheduler (``tcp://host:8786``); unset: a LocalCluster is started.
    dask_scheduler: str | None = None
    #: Worker processes of the LocalCluster (default: the CPUs available / ``workers``, at least 1).
    dask_workers: int | None = Field(None, ge=1, le=256)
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

    @field_validator("api_token", "api_read_token", mode="before")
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

    @property
    def max_inflated_bytes(self) -> int:
        mb = self.max_inflated_mb if self.max_inflated_mb is not None else 4 * self.max_upload_mb
        return int(mb * MB)

    @property
    def resolved_pool_size(self) -> int:
        if self.db_pool_size is not None:
            return self.db_pool_size
        return self.request_threads + self.job_workers + self.short_job_workers + 4


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings, read from the environment once."""
    return Settings()
