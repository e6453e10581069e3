"""Helpers shared by the routers."""

from __future__ import annotations

from fastapi import Request, Response
from fastapi.responses import JSONResponse

from ...schemas.jobs import JobAccepted
from ...services.container import Outcome
from ...services.results import with_cached_flag

JSON = "application/json"


def outcome_response(request: Request, outcome: Outcome) -> Response:
    """200 with the (possibly cached) result, or 202 pointing at the job."""
    if outcome.job is not None:
        job = outcome.job
        url = request.app.url_path_for("get_job", job_id=job.id)
        body = JobAccepted(job_id=job.id, kind=job.kind, state=job.state, status_url=str(url))
        return JSONResponse(body.model_dump(mode="json"), status_code=202, headers={"Location": str(url)})
    assert outcome.body is not None
    return Response(with_cached_flag(outcome.body, outcome.cached), media_type=JSON)


BACKGROUND_DOC = ("Run as a background job and answer 202 with its id (long requests become jobs anyway: "
                  "sweeps above TTW_SYNC_SPEEDS_LIMIT speeds, simulations above TTW_SYNC_SIMULATION_SAMPLES samples, "
                  "fits of logs above TTW_SYNC_FIT_SAMPLES samples)")
