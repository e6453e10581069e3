"""Dependencies: settings, database session, services, write access, paging."""

from __future__ import annotations

import secrets
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Query, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from ..core.config import Settings
from ..schemas.common import LIMIT_DOC, OFFSET_DOC
from ..services.container import Services


# Light dependencies are ``async def`` so that FastAPI runs them on the event loop instead of
# hopping to the thread pool for each (they do no I/O).

async def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


async def get_services(request: Request) -> Services:
    services = getattr(request.app.state, "services", None)
    if services is None:  # the lifespan has not run (e.g. a TestClient used without `with`)
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE, "the service is starting")
    return services


async def get_db(services: Annotated[Services, Depends(get_services)]) -> AsyncIterator[Session]:
    """One session per request; rolled back unless the service committed.

    Creating a Session does no I/O (it connects on first use, in the route's thread).
    """
    session = services.db.sessionmaker()
    try:
        yield session
    finally:
        session.close()


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
ServicesDep = Annotated[Services, Depends(get_services)]
SessionDep = Annotated[Session, Depends(get_db)]

_bearer = HTTPBearer(auto_error=False, description="Required for POST/PUT/DELETE when TTW_API_TOKEN is set")


async def require_write_access(request: Request, settings: SettingsDep,
                         credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
    """401 unless the bearer token matches TTW_API_TOKEN (constant-time); open when it is unset.

    :class:`app.api.middleware.AccessMiddleware` has already decided (before the body was read)
    when it ran: it sets ``scope["ttw.access"]`` (a read-only token reaches analyses that way).
    The check here stays for apps mounted without it, and documents the scheme in OpenAPI."""
    if settings.api_token is None or request.scope.get("ttw.access") in ("write", "read"):
        return
    expected = settings.api_token.get_secret_value().encode()
    given = credentials.credentials.encode() if credentials is not None else b""
    if credentials is None or credentials.scheme.lower() != "bearer" or not secrets.compare_digest(given, expected):
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "missing or invalid bearer token",
                            headers={"WWW-Authenticate": "Bearer"})


WriteAccess = Depends(require_write_access)


@dataclass(frozen=True)
class PageQuery:
    """``limit`` and ``offset`` of a collection request (the same on every collection)."""

    limit: int
    offset: int

    def slice(self, items: list) -> list:
        """This page of an in-memory list (the catalogues)."""
        return items[self.offset:self.offset + self.limit]


async def page_query(limit: Annotated[int, Query(ge=1, le=1000, description=LIMIT_DOC)] = 100,
                     offset: Annotated[int, Query(ge=0, le=10**12, description=OFFSET_DOC)] = 0) -> PageQuery:
    return PageQuery(limit, offset)


PageDep = Annotated[PageQuery, Depends(page_query)]
