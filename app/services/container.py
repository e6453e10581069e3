"""The per-application service objects (built in the lifespan, kept on ``app.state``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from sqlalchemy.orm import Session

from ..core.config import Settings
from ..db.models import Job
from ..db.session import Database
from .jobs import JobManager
from .results import ResultStore, Task


@dataclass
class Outcome:
    """What a computing endpoint answers: a result body (200) or an accepted job (202)."""

    body: str | None = None
    cached: bool = False
    job: Job | None = None


@dataclass
class Services:
    settings: Settings
    db: Database
    store: ResultStore
    jobs: JobManager

    def execute(self, session: Session, task: Task, *, background: bool,
                precheck: Callable[[], None] | None = None) -> Outcome:
        """Stored result if any; else run now, or as a job when ``background``.

        ``precheck`` runs before a job is accepted, so that a request that would fail
        answers its 422 at once rather than as a failed job.
        """
        body = self.store.lookup(self.store.key(task))
        if body is not None:
            return Outcome(body=body, cached=True)
        if background:
            if precheck is not None:
                precheck()
            return Outcome(job=self.jobs.submit(session, task))
        body, cached = self.store.get_or_compute(task)
        return Outcome(body=body, cached=cached)
