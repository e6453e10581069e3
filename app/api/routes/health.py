from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from sqlalchemy import text

from ...schemas.health import Health
from ...services.features import available_features
from ...services.results import package_version

router = APIRouter(tags=["service"])


@router.get("/health", response_model=Health, summary="Status and version",
            responses={503: {"model": Health, "description": "Database unreachable"}})
def health(request: Request):
    database = "unavailable"
    services = getattr(request.app.state, "services", None)
    if services is not None:
        try:
            with services.db.engine.connect() as conn:
                conn.execute(text("SELECT 1"))
            database = "ok"
        except Exception:
            database = "unavailable"
    body = Health(status="ok" if database == "ok" else "degraded", version=package_version(), database=database,
                  features=available_features())
    return JSONResponse(body.model_dump(mode="json"), status_code=200 if database == "ok" else 503)
