"""The service commands: ``ttw serve`` (uvicorn on ``app.main:app``) and ``ttw db`` (Alembic)."""

from __future__ import annotations

import math
import os
import sys

import uvicorn
from sqlalchemy import select

from ttw_core.params.presets import PRESETS

from ..core.config import Settings, get_settings
from ..db import migrate
from ..db.models import Vehicle
from ..db.session import create_database
from ..services.jobs import JobManager
from ..services.parameters import resolve_parameters
from ..services.results import ResultStore


def prepare_database(settings: Settings) -> str:
    """Create the data directory, upgrade the schema, mark interrupted jobs failed (before any worker starts)."""
    settings.resolved_data_dir.mkdir(parents=True, exist_ok=True)
    db = create_database(settings.resolved_database_url)
    try:
        migrate.upgrade(db.engine)
        jobs = JobManager(db, ResultStore(db, memory_entries=0), workers=1, exclusive=True)
        jobs.recover()
        jobs.shutdown()
        return db.url
    finally:
        db.dispose()


def seed_demo(settings: Settings) -> int:
    """One vehicle per preset (named after it) unless a vehicle of that name exists."""
    db = create_database(settings.resolved_database_url)
    n = 0
    try:
        with db.session() as session:
            for name in sorted(PRESETS):
                if session.execute(select(Vehicle.id).where(Vehicle.name == name)).first() is None:
                    r = resolve_parameters(None, name, None)
                    session.add(Vehicle(name=name, model=r.model, preset=name, overrides={}, parameters=r.parameters_json))
                    n += 1
            session.commit()
    finally:
        db.dispose()
    return n


def cmd_serve(args) -> None:
    if args.workers is not None:
        os.environ["TTW_WORKERS"] = str(args.workers)
    # Requests and jobs run in parallel already; multi-threaded BLAS on 8x8 matrices only contends.
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    get_settings.cache_clear()
    settings = get_settings()
    host = args.host or settings.host
    port = args.port if args.port is not None else settings.port
    url = prepare_database(settings)
    if args.seed_demo:
        n = seed_demo(settings)
        print(f"seeded {n} demo vehicle(s)", file=sys.stderr)
    print(f"ttw: database {url}; API on http://{host}:{port}/api/v1 (docs at /docs)", file=sys.stderr)
    uvicorn.run("app.main:app", host=host, port=port, workers=settings.workers, log_level=settings.log_level,
                proxy_headers=args.proxy_headers, timeout_keep_alive=int(math.ceil(settings.keep_alive_s)))


def cmd_db(args) -> None:
    settings = get_settings()
    settings.resolved_data_dir.mkdir(parents=True, exist_ok=True)
    db = create_database(settings.resolved_database_url)
    try:
        if args.action == "upgrade":
            migrate.upgrade(db.engine, args.revision or "head")
        elif args.action == "downgrade":
            migrate.downgrade(db.engine, args.revision or "base")
        print(f"{db.url}: revision {migrate.current_revision(db.engine)} (head {migrate.head_revision()})")
    finally:
        db.dispose()
