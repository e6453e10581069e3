"""Routes of a resource that a job makes and the database keeps, by its 64-hex content key.

Parameter studies and design advice have the same three routes: ``POST`` submits (202 with a job, or 200 when
the identical resource is stored), ``GET`` lists (the ``{items, total, limit, offset}`` page, newest first) and
``GET /{id}`` reads one (202 while its job runs). :func:`job_resource_router` writes them once; a service module
gives ``submit``, ``get`` and ``list_<plural>``.

This module deliberately has no ``from __future__ import annotations``: FastAPI reads the endpoints' annotations
at definition time, and they name the request and response models passed in.
"""

import inspect
from typing import Annotated, Any

from fastapi import APIRouter, Path, Request, status

from ..schemas.common import Page, responses
from .deps import PageDep, ServicesDep, SessionDep, WriteAccess
from .outcome import ACCEPTED, outcome_response

#: A content key: the SHA-256 of the canonical request (64 lower-case hex digits).
ContentKey = Annotated[str, Path(min_length=64, max_length=64, pattern=r"^[0-9a-f]{64}$")]


def job_resource_router(*, prefix: str, tag: str, service: Any, lister: str, request_model: type,
                        item_model: type, out_model: type, noun: str, names: tuple[str, str, str], id_name: str,
                        summaries: tuple[str, str, str]) -> APIRouter:
    """An APIRouter with the submit / list / read routes of one job-made resource.

    ``noun`` names one resource in the OpenAPI text, ``names`` are the route names (OpenAPI operation ids and ``url_path_for`` names) of the three routes,
    ``summaries`` their OpenAPI summaries, ``id_name`` the path parameter of the read route, ``lister`` the
    service's list function (``(session, limit=, offset=) -> (items, total)``).
    """
    router = APIRouter(prefix=prefix, tags=[tag])
    list_items = getattr(service, lister)

    def submit(request: Request, data: request_model, session: SessionDep, services: ServicesDep):
        return outcome_response(request, service.submit(session, services, data))

    def listing(session: SessionDep, page: PageDep):
        items, total = list_items(session, limit=page.limit, offset=page.offset)
        return Page[item_model](items=items, total=total, limit=page.limit, offset=page.offset)

    def read(request: Request, session: SessionDep, services: ServicesDep, **path: str):
        return outcome_response(request, service.get(session, services, path[id_name]))

    # The read route's path parameter is named per resource (``study_id``, ``advice_id``).
    read.__signature__ = _with_path_parameter(read, id_name)
    router.add_api_route("", submit, methods=["POST"], name=names[0], dependencies=[WriteAccess],
                         status_code=status.HTTP_202_ACCEPTED, summary=summaries[0],
                         responses=responses(401, 404, extra={
                             **ACCEPTED, 200: {"model": out_model, "description": f"The identical {noun}, already made"}}))
    router.add_api_route("", listing, methods=["GET"], name=names[1], response_model=Page[item_model],
                         summary=summaries[1])
    router.add_api_route(f"/{{{id_name}}}", read, methods=["GET"], name=names[2], response_model=out_model,
                         summary=summaries[2], responses=responses(404, extra=ACCEPTED))
    return router


def _with_path_parameter(func, name: str):
    """``func``'s signature with its ``**path`` replaced by one keyword ``name: ContentKey``."""
    sig = inspect.signature(func)
    params = [p for p in sig.parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    params.insert(1, inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=ContentKey))
    return sig.replace(parameters=params)
