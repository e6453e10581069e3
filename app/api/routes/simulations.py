"""Time histories (cached; long runs become jobs)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request

from ...schemas.common import responses
from ...schemas.jobs import JobAccepted
from ...schemas.simulations import SimulationOut, SteerImpulseRequest
from ...services import simulations as service
from ..deps import ServicesDep, SessionDep, WriteAccess
from ..outcome import BACKGROUND_DOC, outcome_response

router = APIRouter(prefix="/simulations", tags=["simulations"])


@router.post("/steer-impulse", response_model=SimulationOut, dependencies=[WriteAccess],
             summary="Steering-impulse track test: torque pulse, then free response (Sect. 4)",
             responses=responses(401, 404, 413, extra={202: {"model": JobAccepted, "description": "Accepted as a job"}}))
def steer_impulse(request: Request, body: SteerImpulseRequest, session: SessionDep, services: ServicesDep,
                  background: Annotated[bool, Query(description=BACKGROUND_DOC)] = False):
    return outcome_response(request, service.run_steer_impulse(session, services, body, background=background))
