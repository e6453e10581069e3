"""Exception handlers: service errors -> their status; validation -> 422 with the field path.

FastAPI's default 422 echoes the offending ``input``, which can be NaN (not JSON) or huge;
ours gives ``loc``, ``msg`` and ``type`` only. Anything unexpected is logged and answered
500 without internals.
"""

from __future__ import annotations

import logging
import math
import re
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError

from ..services.errors import InvalidRequest, ServiceError, pydantic_errors

log = logging.getLogger("app.errors")


#: A segment pydantic adds to a location for the member of a union it tried (``list[constrained-float]``,
#: ``function-after[_ordered(), SpeedRange]``, ``constrained-float``): not a name the client sent.
_UNION_TAG = re.compile(r"^(?:[a-z][a-z0-9_-]*\[.*\]|constrained-[a-z]+|[A-Z][A-Za-z0-9]*(?:In|Range|Request|Ref)|"
                        r"str|int|float|bool|dict|list|none)$")
#: Error types that only say "the input is not of this union member's type".
_WRONG_MEMBER = {"model_type", "list_type", "dict_type", "float_type", "int_type", "string_type", "bool_type",
                 "model_attributes_type"}


def _clean_loc(loc: Any) -> list[str | int]:
    return [p if isinstance(p, (str, int)) else str(p) for p in (loc or ())]


def client_errors(errors: Any) -> list[dict[str, Any]]:
    """Request-validation errors in the client's terms: union-member tags left out of ``loc``, and
    of a union the errors of the members whose type the input does not have are dropped when
    another member has a more telling error at the same place."""
    items = []
    for err in errors:
        raw = _clean_loc(err.get("loc"))
        loc = [p for p in raw if not (isinstance(p, str) and _UNION_TAG.match(p))]
        items.append((len(loc) != len(raw), loc, err))
    out = []
    for tagged, loc, err in items:
        if tagged and err.get("type") in _WRONG_MEMBER and any(
                other is not err and o_loc[:len(loc)] == loc and other.get("type") not in _WRONG_MEMBER
                for _, o_loc, other in items):
            continue
        out.append({**err, "loc": loc})
    return out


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
        return JSONResponse({"detail": _items(client_errors(exc.errors()), _limit(request))}, status_code=422)

    @app.exception_handler(InvalidRequest)
    async def _invalid(request: Request, exc: InvalidRequest) -> JSONResponse:
        return JSONResponse({"detail": _items(exc.errors, _limit(request))}, status_code=422)

    @app.exception_handler(ValidationError)
    async def _pydantic(request: Request, exc: ValidationError) -> JSONResponse:
        # A pydantic error escaping a service is still about the client's data.
        return JSONResponse({"detail": _items(pydantic_errors(exc, ["body"]), _limit(request))}, status_code=422)

    @app.exception_handler(ServiceError)
    async def _service(request: Request, exc: ServiceError) -> JSONResponse:
        location = getattr(exc, "location", None)
        return JSONResponse({"detail": str(exc.detail)}, status_code=exc.status_code,
                            headers={"Location": location} if location else None)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return JSONResponse({"detail": "internal server error"}, status_code=500)
