"""The per-application service objects (built in the lifespan, kept on ``app.state``), and the
one place that decides and runs a computing request: stored answer, now, or as a job."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable

from sqlalchemy.orm import Session

from ..core.config import Settings
from ..db.session import Database
from .jobs import JobManager
from .outcomes import Outcome
from .results import ResultStore
from .tasks import Task, runs_in_background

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

    def peek(self, task: Task) -> Outcome | None:
        """The stored answer if it is in the in-process LRU (no I/O: safe on the event loop)."""
        body = self.store.peek(self.store.key(task))
        return None if body is None else Outcome(body=body)

    def execute(self, session: Session | None, task: Task, *, background: bool = False, size: float = 0.0,
                precheck: Callable[[], None] | None = None, cost_s: float = float("inf")) -> Outcome:
        """Stored result if any; else run now, or as a job (:func:`.tasks.runs_in_background` decides).

        ``size`` is the request's size in the unit of :data:`.tasks.SYNC_LIMITS`; ``precheck`` runs
        before a job is accepted, so that a request that would fail answers its 422 at once
        rather than as a failed job; ``cost_s`` is the estimated run time [s] (it picks the job
        queue). ``session``, the request's if it has one (else a short one is opened to submit a
        job), is closed before a synchronous computation: no connection is held while computing
        (the computation opens its own short sessions to read and write).
        """
        key = self.store.key(task)
        body = self.store.lookup(key)
        if body is not None:
            return Outcome(body=body)
        if runs_in_background(self.settings, task.kind, size, background):
            if precheck is not None:
                precheck()
            if session is None:
                with self.db.session() as own:
                    return Outcome(job=self.jobs.submit(own, task, cost_s=cost_s))
            return Outcome(job=self.jobs.submit(session, task, cost_s=cost_s))
        if session is not None:
            session.close()
        with self.computing():
            body = self.store.lookup(key)   # computed by a concurrent identical request meanwhile
            if body is not None:
                return Outcome(body=body)
            _, result = self.store.compute(task)
        return Outcome(result=result)
