from __future__ import annotations

import anyio
import anyio.to_thread
from fastapi import APIRouter, Request, Response
from sqlalchemy import text

from ...schemas.health import Health
from ...services.tasks import package_version

router = APIRouter(tags=["service"])

_LIMITER: list = []


def _limiter():
    if not _LIMITER:
        _LIMITER.append(anyio.CapacityLimiter(2))
    return _LIMITER[0]


def _probe(db) -> str:
    with db.engine.connect() as conn:
        conn.execute(text("SELECT 1"))
    return "ok"


@router.get("/health", response_model=Health, summary="Status and version",
            responses={503: {"model": Health, "description": "Database unreachable"}})
async def health(request: Request, response: Response) -> Health:
    """Async, with its own two-thread limiter for the database probe: it never queues behind the
    request threads or the job workers (a full job queue leaves it fast)."""
    database = "unavailable"
    services = getattr(request.app.state, "services", None)
    if services is not None:
        try:
            database = await anyio.to_thread.run_sync(_probe, services.db, limiter=_limiter())
        except Exception:
            database = "unavailable"
    response.status_code = 200 if database == "ok" else 503
    return Health(status="ok" if database == "ok" else "degraded", version=package_version(), database=database)
