"""Eigen-analyses (cached; long sweeps become jobs). Async: a cached answer never leaves the event loop."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request

from ...schemas.analyses import DecayRateResult, ModeShapesRequest, ModeShapesResult, RootLocusResult, SweepRequest
from ...schemas.common import responses
from ...schemas.jobs import JobAccepted
from ...services import analyses as service
from ..deps import ServicesDep, WriteAccess
from ..outcome import BACKGROUND_DOC, outcome_response

router = APIRouter(prefix="/analyses", tags=["analyses"])

Background = Annotated[bool, Query(description=BACKGROUND_DOC)]
ACCEPTED = {202: {"model": JobAccepted, "description": "Accepted as a background job"}}


@router.post("/root-locus", response_model=RootLocusResult, dependencies=[WriteAccess],
             summary="Eigenvalues, frequencies, damping and critical speeds over speed",
             responses=responses(401, 404, 413, extra=ACCEPTED))
async def root_locus(request: Request, body: SweepRequest, services: ServicesDep, background: Background = False):
    return outcome_response(request, await service.sweep(services, "root-locus", body, background=background))


@router.post("/decay-rate", response_model=DecayRateResult, dependencies=[WriteAccess],
             summary="Real part of each mode's eigenvalue over speed (Fig. 16)",
             responses=responses(401, 404, 413, extra=ACCEPTED))
async def decay_rate(request: Request, body: SweepRequest, services: ServicesDep, background: Background = False):
    return outcome_response(request, await service.sweep(services, "decay-rate", body, background=background))


@router.post("/mode-shapes", response_model=ModeShapesResult, dependencies=[WriteAccess],
             summary="Eigenvalue and normalised shape of each mode at one speed",
             responses=responses(401, 404, 413, extra=ACCEPTED))
async def mode_shapes(request: Request, body: ModeShapesRequest, services: ServicesDep, background: Background = False):
    return outcome_response(request, await service.mode_shapes(services, body, background=background))
