"""Parameter studies (a job): grids over named parameters x speed, uncertainty studies."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Query, Response

from ...schemas.common import responses
from ...schemas.parameter_studies import ParameterStudyItem, ParameterStudyOut, ParameterStudyRequest
from ...services import parameter_studies as service
from ...services.errors import NotFound
from ..deps import ServicesDep, SessionDep
from ..job_resources import ContentKey, job_resource_router

router = job_resource_router(
    prefix="/parameter-studies", tag="parameter studies", service=service, lister="list_studies",
    request_model=ParameterStudyRequest, item_model=ParameterStudyItem, out_model=ParameterStudyOut, noun="study",
    names=("create_parameter_study", "list_parameter_studies", "get_parameter_study"), id_name="study_id",
    summaries=("Submit a parameter study (a job: follow its status_url; 200 when the identical study is stored)",
               "Parameter studies, newest first", "A parameter study (202 while its job runs)"))


@router.get("/{study_id}/download", summary="A finished parameter study as a file (CSV: one row per grid point "
                                            "or sample; JSON: the result)",
            responses=responses(404, extra={200: {"content": {"text/csv": {}, "application/json": {}}}}))
def download_parameter_study(study_id: ContentKey, session: SessionDep, services: ServicesDep,
                   format: Annotated[Literal["csv", "json"], Query(description="File format")] = "csv"):
    outcome = service.get(session, services, study_id)
    if outcome.body is None:
        raise NotFound("finished parameter study", study_id)
    name = f"parameter-study-{study_id[:12]}.{format}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if format == "json":
        return Response(outcome.body, media_type="application/json", headers=headers)
    return Response(service.to_csv(outcome.body), media_type="text/csv", headers=headers)
