"""Background jobs: persisted records, run in a thread pool.

States: ``queued -> running -> succeeded | failed``. A job's record holds its task
(self-contained: model, parameters, inputs), its progress and, when done, the key of
its stored result (or the error the synchronous request would have answered).

Restarts: with one server process (``TTW_WORKERS=1``), every job still queued or running
at start-up was interrupted and is marked failed. With several worker processes sharing
a database, each process marks its own jobs alive every ``TTW_JOB_HEARTBEAT_S`` seconds;
a queued/running job whose heartbeat is older than three intervals is marked failed at
start-up, by the heartbeat thread, and whenever it is read. So no job stays 'running'.
"""

from __future__ import annotations

import datetime as dt
import logging
import os
import socket
import threading
import uuid
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from sqlalchemy import or_, select, update
from sqlalchemy.orm import Session

from ..db.base import utcnow
from ..db.models import Job
from ..db.session import Database
from .errors import NotFound, ServiceError
from .results import ResultStore, Task, TaskContext

log = logging.getLogger(__name__)

UNFINISHED = ("queued", "running")


def _error(status_code: int, detail: Any) -> dict[str, Any]:
    return {"status_code": int(status_code), "detail": detail}


class JobManager:
    def __init__(self, db: Database, store: ResultStore, *, workers: int = 2, heartbeat_s: float = 5.0,
                 exclusive: bool = True):
        self.db = db
        self.store = store
        self.heartbeat_s = float(heartbeat_s)
        self.exclusive = exclusive
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self._executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ttw-job")
        self._active: set[str] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._heartbeat: threading.Thread | None = None

    # -- lifecycle -------------------------------------------------------------------
    def start(self) -> None:
        self.recover()
        self._heartbeat = threading.Thread(target=self._beat, name="ttw-job-heartbeat", daemon=True)
        self._heartbeat.start()

    def shutdown(self) -> None:
        """Stop taking work; jobs not finished are marked failed (they will not finish)."""
        self._stop.set()
        self._executor.shutdown(wait=False, cancel_futures=True)
        with self.db.session() as session:
            session.execute(
                update(Job).where(Job.owner == self.owner, Job.state.in_(UNFINISHED))
                .values(state="failed", finished_at=utcnow(),
                        error=_error(503, "the server shut down before this job finished; submit it again")))
            session.commit()

    def _stale_before(self) -> dt.datetime:
        return utcnow() - dt.timedelta(seconds=3 * self.heartbeat_s)

    def recover(self) -> int:
        """Mark interrupted jobs failed (all unfinished ones when this process is the only one)."""
        cond = Job.state.in_(UNFINISHED)
        if not self.exclusive:
            cond = cond & or_(Job.heartbeat_at.is_(None), Job.heartbeat_at < self._stale_before())
        with self.db.session() as session:
            n = session.execute(
                update(Job).where(cond, or_(Job.owner.is_(None), Job.owner != self.owner))
                .values(state="failed", finished_at=utcnow(),
                        error=_error(503, "interrupted: the server stopped while this job was unfinished; submit it again"))
            ).rowcount
            session.commit()
        if n:
            log.warning("marked %d interrupted job(s) failed", n)
        return int(n or 0)

    def _beat(self) -> None:
        while not self._stop.wait(self.heartbeat_s):
            try:
                with self._lock:
                    active = list(self._active)
                with self.db.session() as session:
                    if active:
                        session.execute(update(Job).where(Job.id.in_(active), Job.owner == self.owner)
                                        .values(heartbeat_at=utcnow()))
                    session.commit()
                if not self.exclusive:
                    self.recover()
            except Exception:  # pragma: no cover - keep beating
                log.exception("job heartbeat failed")

    # -- submit and run --------------------------------------------------------------
    def submit(self, session: Session, task: Task) -> Job:
        """Persist a queued job (committed) and hand it to the pool."""
        now = utcnow()
        job = Job(id=uuid.uuid4().hex, kind=task.kind, state="queued", progress=0.0, request=task.to_record(),
                  owner=self.owner, heartbeat_at=now, created_at=now)
        session.add(job)
        session.commit()
        with self._lock:
            self._active.add(job.id)
        try:
            self._executor.submit(self._run, job.id)
        except RuntimeError:  # executor shut down
            with self._lock:
                self._active.discard(job.id)
            self._finish(job.id, state="failed", error=_error(503, "the server is shutting down"))
        return job

    def _set(self, job_id: str, *, only_if: tuple[str, ...] = UNFINISHED, **values: Any) -> bool:
        with self.db.session() as session:
            n = session.execute(update(Job).where(Job.id == job_id, Job.owner == self.owner, Job.state.in_(only_if))
                                .values(**values)).rowcount
            session.commit()
        return bool(n)

    def _finish(self, job_id: str, **values: Any) -> None:
        self._set(job_id, finished_at=utcnow(), **values)

    def _progress(self, job_id: str):
        last = [0.0]

        def report(fraction: float) -> None:
            fraction = min(max(float(fraction), 0.0), 0.99)
            if fraction - last[0] >= 0.01:
                last[0] = fraction
                self._set(job_id, only_if=("running",), progress=fraction, heartbeat_at=utcnow())
        return report

    def _run(self, job_id: str) -> None:
        try:
            if not self._set(job_id, only_if=("queued",), state="running", started_at=utcnow(),
                             heartbeat_at=utcnow(), progress=0.01):
                return
            with self.db.session() as session:
                record = session.execute(select(Job.request).where(Job.id == job_id)).scalar_one()
            task = Task.from_record(record)
            key = self.store.key(task)
            if self.store.lookup(key) is None:
                key, _ = self.store.compute(task, TaskContext(db=self.db, progress=self._progress(job_id)))
            self._finish(job_id, state="succeeded", progress=1.0, result_key=key)
        except ServiceError as exc:
            detail = getattr(exc, "errors", None) or exc.detail
            self._finish(job_id, state="failed", error=_error(exc.status_code, detail))
        except Exception:
            log.exception("job %s failed", job_id)
            self._finish(job_id, state="failed", error=_error(500, "internal error while running the job"))
        finally:
            with self._lock:
                self._active.discard(job_id)

    # -- read ------------------------------------------------------------------------
    def get(self, session: Session, job_id: str) -> tuple[Job, str | None]:
        """The job and, when it succeeded, its result body. Stale unfinished jobs are failed here."""
        job = session.get(Job, job_id)
        if job is None:
            raise NotFound("job", job_id)
        if job.state in UNFINISHED and job.owner != self.owner and (
                job.heartbeat_at is None or job.heartbeat_at < self._stale_before()):
            job.state, job.finished_at = "failed", utcnow()
            job.error = _error(503, "interrupted: the process running this job stopped; submit it again")
            session.commit()
        body = None
        if job.state == "succeeded" and job.result_key:
            body = self.store.lookup(job.result_key)
            if body is None:
                job.state = "failed"
                job.error = _error(410, "the stored result has been purged (package upgrade); submit again")
                session.commit()
        return job, body

    def list(self, session: Session, *, state: str | None = None, limit: int = 50, offset: int = 0) -> tuple[list[Job], int]:
        from sqlalchemy import func

        stmt = select(Job)
        count = select(func.count()).select_from(Job)
        if state is not None:
            stmt, count = stmt.where(Job.state == state), count.where(Job.state == state)
        jobs = list(session.execute(stmt.order_by(Job.created_at.desc()).limit(limit).offset(offset)).scalars())
        return jobs, int(session.execute(count).scalar_one())
