"""Background jobs: state, progress and, when done, the result."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Path, Query

from ...schemas.common import responses
from ...schemas.jobs import JobOut, JobPage, JobState
from ..deps import PageDep, ServicesDep, SessionDep, WriteAccess

router = APIRouter(prefix="/jobs", tags=["jobs"])

#: A job id: 32 lowercase hex digits (a random UUID).
JobId = Annotated[str, Path(min_length=32, max_length=32, pattern=r"^[0-9a-f]{32}$", description="32 hex digits")]


def _job_out(job, body: str | None = None) -> JobOut:
    """The job; with ``body`` (the stored result, :func:`app.services.outcomes.stored_body`) its result."""
    return JobOut(id=job.id, kind=job.kind, state=job.state, progress=job.progress, created_at=job.created_at,
                  started_at=job.started_at, finished_at=job.finished_at, error=job.error,
                  result=None if body is None else json.loads(body))


@router.get("", response_model=JobPage, summary="Recent jobs (newest first, without results)")
def list_jobs(session: SessionDep, services: ServicesDep, page: PageDep,
              state: Annotated[JobState | None, Query()] = None):
    jobs, total = services.jobs.list(session, state=state, limit=page.limit, offset=page.offset)
    return JobPage(items=[_job_out(j) for j in jobs], total=total, limit=page.limit, offset=page.offset)


@router.get("/{job_id}", response_model=JobOut, summary="A job: state, progress 0-1, result when succeeded",
            responses=responses(404))
def get_job(job_id: JobId, session: SessionDep, services: ServicesDep):
    job, body = services.jobs.get(session, job_id)
    return _job_out(job, body)


@router.delete("/{job_id}", response_model=JobOut, dependencies=[WriteAccess],
               summary="Cancel a queued or running job (409 when it has finished)",
               responses=responses(401, 404, 409))
def cancel_job(job_id: JobId, session: SessionDep, services: ServicesDep):
    """The job, now ``cancelled``: a queued job never starts; a running one stops at its next progress
    report. Jobs are shared by identical requests, so this cancels it for every client waiting on it."""
    return _job_out(services.jobs.cancel(session, job_id))
