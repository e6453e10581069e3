"""Design advice (a job): the smallest weighted change that keeps chosen modes damped."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Request, status

from ...schemas.common import Page, responses
from ...schemas.design_advice import DesignAdviceItem, DesignAdviceOut, DesignAdviceRequest
from ...services import design_advice as service
from ..deps import PageDep, ServicesDep, SessionDep, WriteAccess
from ..outcome import ACCEPTED, outcome_response

router = APIRouter(prefix="/design-advice", tags=["design advice"])

AdviceId = Annotated[str, Path(min_length=64, max_length=64, pattern=r"^[0-9a-f]{64}$")]


@router.post("", dependencies=[WriteAccess], status_code=status.HTTP_202_ACCEPTED,
             summary="Ask for design advice (a job: follow its status_url; 200 when the identical advice is stored)",
             responses=responses(401, 404, extra={**ACCEPTED, 200: {"model": DesignAdviceOut,
                                                                    "description": "The identical advice, already made"}}))
def create_design_advice(request: Request, data: DesignAdviceRequest, session: SessionDep, services: ServicesDep):
    return outcome_response(request, service.submit(session, services, data))


@router.get("", response_model=Page[DesignAdviceItem], summary="Design advice, newest first")
def list_design_advice(session: SessionDep, page: PageDep):
    items, total = service.list_advice(session, limit=page.limit, offset=page.offset)
    return Page[DesignAdviceItem](items=items, total=total, limit=page.limit, offset=page.offset)


@router.get("/{advice_id}", response_model=DesignAdviceOut, summary="One design advice (202 while its job runs)",
            responses=responses(404, extra=ACCEPTED))
def get_design_advice(request: Request, advice_id: AdviceId, session: SessionDep, services: ServicesDep):
    return outcome_response(request, service.get(session, services, advice_id))
