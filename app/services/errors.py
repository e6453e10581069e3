"""Errors raised by services, mapped to HTTP statuses by ``app.api.errors``.

Each carries what the client needs: 404 which resource, 409 why, 422 the field path
(``loc``, FastAPI's format: ``["body", "parameters", "castor_trail_m"]``).
"""

from __future__ import annotations

from typing import Any, Sequence


class ServiceError(Exception):
    status_code = 500

    def __init__(self, detail: Any):
        super().__init__(detail if isinstance(detail, str) else repr(detail))
        self.detail = detail


class NotFound(ServiceError):
    status_code = 404

    def __init__(self, resource: str, ident: Any):
        super().__init__(f"{resource} {ident!r} not found")
        self.resource, self.ident = resource, ident


class Conflict(ServiceError):
    """409: why; ``location`` the existing resource the request collides with, if any (sent as the
    ``Location`` header)."""

    status_code = 409

    def __init__(self, detail: Any, *, location: str | None = None):
        super().__init__(detail)
        self.location = location


class PayloadTooLarge(ServiceError):
    status_code = 413


class InvalidRequest(ServiceError):
    """A request that parsed but makes no sense (422), with FastAPI-style error items."""

    status_code = 422

    def __init__(self, errors: Sequence[dict[str, Any]]):
        self.errors = [dict(e) for e in errors]
        super().__init__(self.errors)

    @classmethod
    def at(cls, loc: Sequence[str | int], msg: str, type_: str = "value_error") -> "InvalidRequest":
        return cls([{"loc": list(loc), "msg": msg, "type": type_}])


def pydantic_errors(exc: Any, prefix: Sequence[str | int]) -> list[dict[str, Any]]:
    """FastAPI-style items (loc, msg, type) from a pydantic ValidationError, under ``prefix``.

    ``input`` and ``ctx`` are dropped: they can hold values that are not JSON (NaN, exceptions).
    """
    out = []
    for err in exc.errors(include_url=False):
        loc = [*prefix, *[p if isinstance(p, (int, str)) else str(p) for p in err.get("loc", ())]]
        out.append({"loc": loc, "msg": str(err.get("msg", "invalid value")), "type": str(err.get("type", "value_error"))})
    return out or [{"loc": list(prefix), "msg": str(exc), "type": "value_error"}]
