"""The validation loop: compare, diagnose (a job), accept a candidate, versions, history,
effects catalogue and the shipped synthetic studies."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Request, Response, status

from ...schemas.common import MAX_ID, responses
from ...schemas.effects import EffectPage, effect_catalogue
from ...schemas.jobs import JobAccepted
from ...schemas.validation import (AcceptOut, AcceptRequest, ComparisonOut, ComparisonPage, ComparisonRequest,
                                   DiagnosisOut, DiagnosisRequest, HistoryOut, StudyLoadOut, StudyLoadRequest,
                                   StudyPage, VersionIn, VersionOut, VersionPage)
from ...services import studies
from ...services import validation as service
from ..deps import PageDep, ServicesDep, SessionDep, WriteAccess
from ..outcome import outcome_response

router = APIRouter(tags=["validation"])

VehicleId = Annotated[int, Path(ge=1, le=MAX_ID)]
#: A diagnosis id: the 64-hex content hash of its task (the same request is the same diagnosis).
DiagnosisId = Annotated[str, Path(min_length=64, max_length=64, pattern=r"^[0-9a-f]{64}$", description="64 hex digits")]
StudyName = Annotated[str, Path(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_]+$")]


@router.get("/effects", response_model=EffectPage, summary="Physical effects a vehicle can enable")
def list_effects(page: PageDep):
    items = effect_catalogue()
    return EffectPage(items=page.slice(items), total=len(items), limit=page.limit, offset=page.offset)


@router.post("/comparisons", response_model=ComparisonOut, status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess],
             summary="Compare a vehicle version with track logs (stored; a job above TTW_SYNC_COMPARISON_SAMPLES)",
             responses=responses(401, 404, extra={202: {"model": JobAccepted, "description": "Accepted as a job"}}))
def create_comparison(request: Request, data: ComparisonRequest, services: ServicesDep, response: Response):
    out = service.run_comparison(services, data)
    if not isinstance(out, ComparisonOut):
        return outcome_response(request, out)
    response.headers["Location"] = f"/api/v1/comparisons/{out.id}"
    return out


@router.get("/comparisons/{comparison_id}", response_model=ComparisonOut, summary="One comparison",
            responses=responses(404))
def get_comparison(comparison_id: Annotated[int, Path(ge=1, le=MAX_ID)], session: SessionDep):
    return service.get_comparison(session, comparison_id)


@router.get("/vehicles/{vehicle_id}/comparisons", response_model=ComparisonPage,
            summary="Comparisons of a vehicle, oldest first", responses=responses(404))
def list_comparisons(vehicle_id: VehicleId, session: SessionDep, page: PageDep):
    items = service.list_comparisons(session, vehicle_id)
    return ComparisonPage(items=page.slice(items), total=len(items), limit=page.limit, offset=page.offset)


@router.post("/diagnoses", dependencies=[WriteAccess], status_code=status.HTTP_202_ACCEPTED,
             summary="Diagnose what the vehicle's model is missing (a job: follow its status_url)",
             responses=responses(401, 404, extra={
                 202: {"model": JobAccepted, "description": "Accepted as a job"},
                 200: {"model": DiagnosisOut, "description": "The identical diagnosis, already made"}}))
def create_diagnosis(request: Request, data: DiagnosisRequest, session: SessionDep, services: ServicesDep):
    return outcome_response(request, service.submit_diagnosis(session, services, data))


@router.get("/diagnoses/{diagnosis_id}", response_model=DiagnosisOut, summary="A finished diagnosis",
            responses=responses(404))
def get_diagnosis(diagnosis_id: DiagnosisId, session: SessionDep):
    return service.get_diagnosis(session, diagnosis_id)


@router.post("/diagnoses/{diagnosis_id}/accept", response_model=AcceptOut, status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess],
             summary="Accept a candidate: a new vehicle version and its comparison against the same logs",
             responses=responses(401, 404, 409))
def accept_candidate(diagnosis_id: DiagnosisId, data: AcceptRequest, services: ServicesDep):
    return service.accept(services, diagnosis_id, data)


@router.post("/vehicles/{vehicle_id}/versions", response_model=VersionOut, status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess], summary="Add a version (effects and/or parameter changes)",
             responses=responses(401, 404, 409))
def create_version(vehicle_id: VehicleId, data: VersionIn, services: ServicesDep):
    return service.create_version(services, vehicle_id, data)


@router.get("/vehicles/{vehicle_id}/versions", response_model=VersionPage, summary="Versions of a vehicle, in order",
            responses=responses(404))
def list_versions(vehicle_id: VehicleId, session: SessionDep, page: PageDep):
    items = service.list_versions(session, vehicle_id)
    return VersionPage(items=page.slice(items), total=len(items), limit=page.limit, offset=page.offset)


@router.get("/vehicles/{vehicle_id}/history", response_model=HistoryOut,
            summary="Error history: versions in order with their errors against the same logs",
            responses=responses(404))
def get_history(vehicle_id: VehicleId, session: SessionDep):
    return service.history(session, vehicle_id)


@router.get("/studies", response_model=StudyPage, summary="Shipped synthetic validation studies")
def list_studies(page: PageDep):
    items = studies.list_studies()
    return StudyPage(items=page.slice(items), total=len(items), limit=page.limit, offset=page.offset)


@router.post("/studies/{name}/load", response_model=StudyLoadOut, status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess], summary="Create a vehicle for a shipped study with its logs attached",
             responses=responses(401, 404, 409))
def load_study(name: StudyName, session: SessionDep, data: StudyLoadRequest | None = None):
    return studies.load_study(session, name, data or StudyLoadRequest())
