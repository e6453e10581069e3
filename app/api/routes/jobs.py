"""Background jobs: state, progress and, when done, the result."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Response

from ...schemas.common import responses
from ...schemas.jobs import JobOut, JobPage, JobState
from ..deps import ServicesDep, SessionDep, WriteAccess

router = APIRouter(prefix="/jobs", tags=["jobs"])


def _job_out(job, body: str | None = None) -> str:
    out = JobOut(id=job.id, kind=job.kind, state=job.state, progress=job.progress, created_at=job.created_at,
                 started_at=job.started_at, finished_at=job.finished_at, error=job.error, result=None)
    text = out.model_dump_json(exclude={"result"})
    if body is None:
        return text[:-1] + ',"result":null}'
    from ...services.results import with_cached_flag

    return text[:-1] + ',"result":' + with_cached_flag(body, False).decode() + "}"


@router.get("", response_model=JobPage, summary="Recent jobs (newest first, without results)")
def list_jobs(session: SessionDep, services: ServicesDep,
              state: Annotated[JobState | None, Query()] = None,
              limit: Annotated[int, Query(ge=1, le=500)] = 50,
              offset: Annotated[int, Query(ge=0, le=10**12)] = 0):
    jobs, total = services.jobs.list(session, state=state, limit=limit, offset=offset)
    items = ",".join(_job_out(j) for j in jobs)
    return Response(f'{{"items":[{items}],"total":{total}}}', media_type="application/json")


@router.get("/{job_id}", response_model=JobOut, summary="A job: state, progress 0-1, result when succeeded",
            responses=responses(404))
def get_job(job_id: Annotated[str, Path(max_length=64)], session: SessionDep, services: ServicesDep):
    job, body = services.jobs.get(session, job_id)
    return Response(_job_out(job, body), media_type="application/json")


@router.delete("/{job_id}", response_model=JobOut, dependencies=[WriteAccess],
               summary="Cancel a queued or running job (409 when it has finished)",
               responses=responses(401, 404, 409))
def cancel_job(job_id: Annotated[str, Path(max_length=64)], session: SessionDep, services: ServicesDep):
    """The job, now ``cancelled``: a queued job never starts; a running one stops at its next progress
    report. Jobs are shared by identical requests, so this cancels it for every client waiting on it."""
    job = services.jobs.cancel(session, job_id)
    return Response(_job_out(job), media_type="application/json")
