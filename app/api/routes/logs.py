"""Track logs: upload (multipart), list, read, delete, Eq. 9 fit.

Deleting a log never orphans anything (its cached fits are content-addressed and stay).
"""

from __future__ import annotations

import itertools
from typing import Annotated, Literal

from fastapi import APIRouter, File, Form, Path, Query, Request, Response, UploadFile, status
from fastapi.responses import StreamingResponse

from ...schemas.common import MAX_ID, NAME_PATTERN, responses
from ...schemas.jobs import JobAccepted
from ...schemas.logs import FitOut, FitRequest, LogOut, LogPage
from ...services import logs as service
from ..deps import PageDep, ServicesDep, SessionDep, WriteAccess
from ..outcome import BACKGROUND_DOC, outcome_response

router = APIRouter(prefix="/logs", tags=["logs"])

LogId = Annotated[int, Path(ge=1, le=MAX_ID)]


@router.post("", response_model=LogOut, status_code=status.HTTP_201_CREATED, dependencies=[WriteAccess],
             summary="Upload a track log (CSV or MAT); parsed and summarised (409 if the same file is stored)",
             responses=responses(401, 404, 409, 413))
def upload_log(
    session: SessionDep, services: ServicesDep, response: Response,
    file: Annotated[UploadFile, File(description="CSV or MATLAB .mat log (see ttw_core.io for the format)")],
    speed_kmh: Annotated[float | None, Form(gt=0, le=1000, allow_inf_nan=False,
                                            description="Vehicle speed [km/h] (required unless the file has it)")] = None,
    castor_trail_mm: Annotated[float | None, Form(ge=-200, le=500, allow_inf_nan=False, description="Castor trail [mm]")] = None,
    vehicle_id: Annotated[int | None, Form(ge=1, le=MAX_ID, description="Attach to a stored vehicle")] = None,
    name: Annotated[str | None, Form(max_length=200, pattern=NAME_PATTERN,
                                     description="Label, no control characters (default: from the file)")] = None,
    extra_columns: Annotated[Literal["raise", "ignore"], Form(description="What to do with unknown columns")] = "raise",
    allow_duplicate: Annotated[bool, Form(description=(
        "Store the file even when the same bytes are stored already (otherwise 409 naming that log)"))] = False,
):
    out = service.create_log(session, services, stream=file.file, filename=file.filename, speed_kmh=speed_kmh,
                             castor_trail_mm=castor_trail_mm, vehicle_id=vehicle_id, name=name,
                             extra_columns=extra_columns, allow_duplicate=allow_duplicate)
    response.headers["Location"] = f"/api/v1/logs/{out.id}"
    return out


@router.get("", response_model=LogPage, summary="List logs (summaries, no data)")
def list_logs(session: SessionDep, page: PageDep, vehicle_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None):
    items, total = service.list_logs(session, vehicle_id=vehicle_id, limit=page.limit, offset=page.offset)
    return LogPage(items=items, total=total, limit=page.limit, offset=page.offset)


@router.get("/{log_id}", response_model=LogOut, summary="One log; with include_data=true its samples (SI)",
            responses=responses(404))
def get_log(log_id: LogId, session: SessionDep, services: ServicesDep,
            include_data: Annotated[bool, Query(description="Include time_s and every channel (streamed)")] = False):
    if include_data:
        session.close()
        first, rest = service.stream_log(services, log_id)
        return StreamingResponse(itertools.chain([first], rest), media_type="application/json")
    return service.get_log(session, services, log_id)


@router.delete("/{log_id}", status_code=status.HTTP_204_NO_CONTENT, dependencies=[WriteAccess],
               summary="Delete a log", responses=responses(401, 404))
def delete_log(log_id: LogId, session: SessionDep, services: ServicesDep):
    service.delete_log(session, log_id, store=services.store)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post("/{log_id}/fit", response_model=FitOut, dependencies=[WriteAccess],
             summary="Eq. 9 fit of the log's free decay (cached; long logs become jobs)",
             responses=responses(401, 404, 413, extra={202: {"model": JobAccepted, "description": "Accepted as a job"}}))
def fit_log(request: Request, log_id: LogId, session: SessionDep, services: ServicesDep,
            body: FitRequest | None = None,
            background: Annotated[bool, Query(description=BACKGROUND_DOC)] = False):
    return outcome_response(request, service.run_fit(session, services, log_id, body or FitRequest(),
                                                     background=background))
