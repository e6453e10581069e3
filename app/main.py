"""The ASGI application: ``app.main:app`` (``create_app()`` builds one).

Importing this module builds no engine and touches no database: the lifespan creates the
data directory, the engine, upgrades the schema to head (Alembic), purges cached results of
other package versions, marks interrupted jobs failed and starts the job pool.
``/`` and ``/static`` are the dashboard, ``/docs`` the API documentation.
"""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from .api.errors import register_exception_handlers
from .api.middleware import AccessMiddleware, BodySizeLimitMiddleware, JsonDepthMiddleware
from .api.router import API_PREFIX, api_router
from .api.routes import docs as api_docs
from .api.routes import ui as dashboard_ui
from .core.config import MB, Settings, get_settings
from .services.tasks import package_version

log = logging.getLogger("app")

DESCRIPTION = """\
Stability and validation studies of tilting vehicles (Amati et al. 2011, VSD 49(6)) over HTTP.

* Speeds are km/h in every request and response; everything else is SI (names carry units).
* Every analysis, simulation and fit is stored, keyed by a content hash of (model, parameters,
  request, package version): an identical request answers `cached: true` without recomputing.
* Long work answers **202** with a job id (always with `?background=true`; without it, above the documented size
  of a synchronous answer); poll `GET /api/v1/jobs/{id}`, whose `result` has the schema of the 200 answer.
* Every collection answers `{items, total, limit, offset}` (`?limit=&offset=`). Ids: stored records (vehicles,
  logs, comparisons) are integers; jobs 32 hex digits; content-addressed results (diagnoses, studies) 64.
* When the server has `TTW_API_TOKEN` set, POST/PUT/DELETE need `Authorization: Bearer <token>` (checked
  before the body is read: 401 comes before 413/422). With `TTW_API_TOKEN_READS=true` GETs need a token too;
  a read-only token (`TTW_API_READ_TOKEN`) may GET and run analyses (root locus, decay rate, mode shapes,
  simulations, fits), which write only to the result cache.
* Errors: 422 with the field path in `detail[].loc` (at most the first 20 listed, then a count);
  404 unknown id; 409 conflict; 413 too large.
* Jobs: `DELETE /api/v1/jobs/{id}` cancels a queued or running job; identical unfinished jobs are shared.
"""

TAGS = [
    {"name": "service", "description": "Health and version"},
    {"name": "catalog", "description": "Models and presets of the core"},
    {"name": "vehicles", "description": "Stored parameter sets"},
    {"name": "analyses", "description": "Root locus, decay rate, mode shapes"},
    {"name": "simulations", "description": "Time histories"},
    {"name": "logs", "description": "Track logs and the Eq. 9 fit"},
    {"name": "jobs", "description": "Background work"},
]


def _build_services(settings: Settings):
    from .db import migrate
    from .db.session import create_database
    from .services.container import Services
    from .services.jobs import JobManager, default_dask_workers
    from .services.results import ResultStore

    settings.resolved_data_dir.mkdir(parents=True, exist_ok=True)
    db = create_database(settings.resolved_database_url, pool_size=settings.resolved_pool_size)
    try:
        if settings.migrate_on_start:
            migrate.upgrade(db.engine)
        store = ResultStore(db, memory_entries=settings.memory_cache_entries,
                            memory_bytes=int(settings.memory_cache_mb * MB))
        store.purge_other_versions()
        jobs = JobManager(db, store, workers=settings.job_workers, short_workers=settings.short_job_workers,
                          short_s=settings.short_job_s, heartbeat_s=settings.job_heartbeat_s,
                          exclusive=settings.workers == 1, processes=settings.job_processes,
                          engine=settings.job_engine, dask_scheduler=settings.dask_scheduler,
                          dask_workers=settings.dask_workers or default_dask_workers(settings.workers))
        jobs.start()
    except Exception:
        db.dispose()
        raise
    import threading

    return Services(settings=settings, db=db, store=store, jobs=jobs,
                    compute_slots=threading.BoundedSemaphore(settings.compute_threads))


@asynccontextmanager
async def lifespan(app: FastAPI):
    import anyio.to_thread

    anyio.to_thread.current_default_thread_limiter().total_tokens = app.state.settings.request_threads
    services = await anyio.to_thread.run_sync(_build_services, app.state.settings)
    app.state.services = services
    log.info("ttw %s serving with database %s", package_version(), services.db.url)
    try:
        yield
    finally:
        await anyio.to_thread.run_sync(services.jobs.shutdown)
        services.db.dispose()
        app.state.services = None


def _operation_id(route) -> str:
    """OpenAPI operationId = the route function's name (``root_locus``, ``get_vehicle``): unique, readable."""
    return route.name


def create_app(settings: Settings | None = None) -> FastAPI:
    """A configured application (no I/O until its lifespan starts)."""
    settings = settings or get_settings()
    app = FastAPI(title="ttw", version=package_version(), description=DESCRIPTION, openapi_tags=TAGS,
                  lifespan=lifespan, generate_unique_id_function=_operation_id,
                  docs_url=None, redoc_url=None)   # /docs is served offline by app.api.routes.docs
    app.state.settings = settings
    app.state.services = None
    register_exception_handlers(app)
    upload_limit = settings.max_upload_bytes + 1 * MB  # multipart framing and form fields

    def limit_for(path: str) -> int:
        if path.rstrip("/") == f"{API_PREFIX}/logs":
            return upload_limit
        return settings.max_request_bytes

    app.add_middleware(JsonDepthMiddleware, limit=settings.max_json_depth)
    app.add_middleware(BodySizeLimitMiddleware, limit_for=limit_for)
    app.add_middleware(AccessMiddleware, settings=settings)   # outside the body limit: 401 before 413/422
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"],
                           allow_headers=["Authorization", "Content-Type"])
    app.include_router(api_router)
    app.include_router(api_docs.router)   # /docs with Swagger UI's assets from a package, never a CDN
    app.include_router(dashboard_ui.router)   # the dashboard: `/` and `/static`
    return app


app = create_app()
