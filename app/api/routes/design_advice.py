"""Design advice (a job): the smallest weighted change that keeps chosen modes damped."""

from __future__ import annotations

from ...schemas.design_advice import DesignAdviceItem, DesignAdviceOut, DesignAdviceRequest
from ...services import design_advice as service
from ..job_resources import job_resource_router

router = job_resource_router(
    prefix="/design-advice", tag="design advice", service=service, lister="list_advice",
    request_model=DesignAdviceRequest, item_model=DesignAdviceItem, out_model=DesignAdviceOut, noun="advice",
    names=("create_design_advice", "list_design_advice", "get_design_advice"), id_name="advice_id",
    summaries=("Ask for design advice (a job: follow its status_url; 200 when the identical advice is stored)",
               "Design advice, newest first", "One design advice (202 while its job runs)"))
