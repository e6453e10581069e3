"""The per-application service objects (built in the lifespan, kept on ``app.state``)."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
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
    #: Bounds the request threads computing at once (``TTW_COMPUTE_THREADS``): ``with services.computing():``.
    compute_slots: threading.BoundedSemaphore = field(default_factory=lambda: threading.BoundedSemaphore(2))

    def computing(self) -> threading.BoundedSemaphore:
        """The semaphore to hold around CPU work done in a request thread (not around I/O)."""
        return self.compute_slots

    def execute(self, session: Session, task: Task, *, background: bool,
                precheck: Callable[[], None] | None = None, cost_s: float = float("inf")) -> Outcome:
        """Stored result if any; else run now, or as a job when ``background``.

        ``precheck`` runs before a job is accepted, so that a request that would fail
        answers its 422 at once rather than as a failed job. ``cost_s`` is the estimated run
        time [s] (it picks the job queue). The session is closed before a synchronous
        computation: no connection is held while computing (the computation opens its own
        short sessions to read and write).
        """
        body = self.store.lookup(self.store.key(task))
        if body is not None:
            return Outcome(body=body, cached=True)
        if background:
            if precheck is not None:
                precheck()
            return Outcome(job=self.jobs.submit(session, task, cost_s=cost_s))
        session.close()
        with self.computing():
            body, cached = self.store.get_or_compute(task)
        return Outcome(body=body, cached=cached)
