"""Parameter studies (a job): grids over named parameters x speed, uncertainty studies."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query, Request, Response, status

from ...schemas.common import Page, responses
from ...schemas.parameter_studies import ParameterStudyItem, ParameterStudyOut, ParameterStudyRequest
from ...services import parameter_studies as service
from ...services.errors import NotFound
from ..deps import PageDep, ServicesDep, SessionDep, WriteAccess
from ..outcome import ACCEPTED, outcome_response

router = APIRouter(prefix="/parameter-studies", tags=["parameter studies"])

StudyId = Annotated[str, Path(min_length=64, max_length=64, pattern=r"^[0-9a-f]{64}$")]


@router.post("", dependencies=[WriteAccess], status_code=status.HTTP_202_ACCEPTED,
             summary="Submit a parameter study (a job: follow its status_url; 200 when the identical study is stored)",
             responses=responses(401, 404, extra={**ACCEPTED, 200: {"model": ParameterStudyOut,
                                                                    "description": "The identical study, already made"}}))
def create_parameter_study(request: Request, data: ParameterStudyRequest, session: SessionDep, services: ServicesDep):
    return outcome_response(request, service.submit(session, services, data))


@router.get("", response_model=Page[ParameterStudyItem], summary="Parameter studies, newest first")
def list_parameter_studies(session: SessionDep, page: PageDep):
    items, total = service.list_studies(session, limit=page.limit, offset=page.offset)
    return Page[ParameterStudyItem](items=items, total=total, limit=page.limit, offset=page.offset)


@router.get("/{study_id}", response_model=ParameterStudyOut, summary="A parameter study (202 while its job runs)",
            responses=responses(404, extra=ACCEPTED))
def get_parameter_study(request: Request, study_id: StudyId, session: SessionDep, services: ServicesDep):
    return outcome_response(request, service.get(session, services, study_id))


@router.get("/{study_id}/download", summary="A finished parameter study as a file (CSV: one row per grid point "
                                            "or sample; JSON: the result)",
            responses=responses(404, extra={200: {"content": {"text/csv": {}, "application/json": {}}}}))
def download_parameter_study(study_id: StudyId, session: SessionDep, services: ServicesDep,
                   format: Annotated[Literal["csv", "json"], Query(description="File format")] = "csv"):
    outcome = service.get(session, services, study_id)
    if outcome.body is None:
        raise NotFound("finished parameter study", study_id)
    name = f"parameter-study-{study_id[:12]}.{format}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if format == "json":
        return Response(outcome.body, media_type="application/json", headers=headers)
    return Response(service.to_csv(outcome.body), media_type="text/csv", headers=headers)
