"""Exception handlers: service errors -> their status; validation -> 422 with the field path.

FastAPI's default 422 echoes the offending ``input``, which can be NaN (not JSON) or huge;
ours gives ``loc``, ``msg`` and ``type`` only. Anything unexpected is logged and answered
500 without internals.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError

from ..services.errors import InvalidRequest, ServiceError, pydantic_errors

log = logging.getLogger("app.errors")


def _clean_loc(loc: Any) -> list[str | int]:
    return [p if isinstance(p, (str, int)) else str(p) for p in (loc or ())]


#: Most error items listed in a 422 (the rest are counted in a last item); the settings override it.
MAX_ITEMS = 20


def _items(errors: Any, limit: int = MAX_ITEMS) -> list[dict[str, Any]]:
    """FastAPI-style items (loc, msg, type): the first ``limit``, then one ``too_many_errors`` item
    with the count of the others (a body with 100 k unknown keys answers a short 422)."""
    errors = list(errors)
    out = []
    for err in errors[:limit]:
        msg = err.get("msg", "invalid value")
        if isinstance(msg, float) and not math.isfinite(msg):
            msg = str(msg)
        out.append({"loc": _clean_loc(err.get("loc")), "msg": str(msg), "type": str(err.get("type", "value_error"))})
    if len(errors) > limit:
        out.append({"loc": ["body"], "msg": f"{len(errors) - limit} more errors not listed ({len(errors)} in all)",
                    "type": "too_many_errors"})
    return out


def _limit(request: Request) -> int:
    settings = getattr(request.app.state, "settings", None)
    return getattr(settings, "max_error_items", MAX_ITEMS)


def register_exception_handlers(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _request_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse({"detail": _items(exc.errors(), _limit(request))}, status_code=422)

    @app.exception_handler(InvalidRequest)
    async def _invalid(request: Request, exc: InvalidRequest) -> JSONResponse:
        return JSONResponse({"detail": _items(exc.errors, _limit(request))}, status_code=422)

    @app.exception_handler(ValidationError)
    async def _pydantic(request: Request, exc: ValidationError) -> JSONResponse:
        # A pydantic error escaping a service is still about the client's data.
        return JSONResponse({"detail": _items(pydantic_errors(exc, ["body"]), _limit(request))}, status_code=422)

    @app.exception_handler(ServiceError)
    async def _service(request: Request, exc: ServiceError) -> JSONResponse:
        return JSONResponse({"detail": str(exc.detail)}, status_code=exc.status_code)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return JSONResponse({"detail": "internal server error"}, status_code=500)
