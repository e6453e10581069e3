"""What a computing route answers, in one place: a fresh result, a stored one, or a job.

* a fresh result is returned as its schema instance (``cached: false``): FastAPI validates it
  against the route's response model;
* a stored result is the byte-level fast path: its bytes, written once by
  :func:`app.services.outcomes.stored_body` (the response schema with ``cached: true``), go out
  unchanged (``tests/app/services/test_results.py`` checks that they equal the validated model);
* a job answers 202 with :class:`JobAccepted` and a ``Location`` header.
"""

from __future__ import annotations

from typing import Any

from fastapi import Request, Response
from fastapi.responses import JSONResponse

from ..schemas.jobs import JobAccepted
from ..services.outcomes import Outcome

JSON = "application/json"

#: OpenAPI entry of the 202 answer of a computing route.
ACCEPTED = {202: {"model": JobAccepted, "description": "Accepted as a background job: poll status_url"}}

BACKGROUND_DOC = ("Run as a background job and answer 202 with its id. Without it the answer is 200 with the result, "
                  "except above the documented size of a synchronous answer (sweeps above TTW_SYNC_SPEEDS_LIMIT speeds, "
                  "simulations above TTW_SYNC_SIMULATION_SAMPLES samples, fits of logs above TTW_SYNC_FIT_SAMPLES "
                  "samples), which are jobs too. A job's result (GET /jobs/{id}) has the schema of the 200 answer.")


def outcome_response(request: Request, outcome: Outcome) -> Any:
    """200 with the result (fresh: the schema instance; stored: its bytes), or 202 pointing at the job."""
    if outcome.job is not None:
        job = outcome.job
        url = str(request.app.url_path_for("get_job", job_id=job.id))
        body = JobAccepted(job_id=job.id, kind=job.kind, state=job.state, status_url=url)
        return JSONResponse(body.model_dump(mode="json"), status_code=202, headers={"Location": url})
    if outcome.body is not None:
        return Response(outcome.body, media_type=JSON)
    return outcome.result
