"""Background jobs: persisted records, run in a thread pool.

States: ``queued -> running -> succeeded | failed``, and ``cancelled`` from queued or running
(``DELETE /jobs/{id}``). A job's record holds its task
(self-contained: model, parameters, inputs), its progress and, when done, the key of
its stored result (or the error the synchronous request would have answered).

Restarts: with one server process (``TTW_WORKERS=1``), every job still queued or running
at start-up was interrupted and is marked failed. With several worker processes sharing
a database, each process marks its own jobs alive every ``TTW_JOB_HEARTBEAT_S`` seconds;
a queued/running job whose heartbeat is older than three intervals is marked failed at
start-up, by the heartbeat thread, and whenever it is read. So no job stays 'running'.

Sharing: a job's ``result_key`` is its task's content hash from the start, and submitting a
task identical to an unfinished job returns that job (no new row, no second computation).

Fairness: two pools. A job whose estimated run time (``cost_s``, given by the submitter) is
below ``short_s`` goes to the short pool (``TTW_SHORT_JOB_WORKERS`` threads), anything else to
the long pool (``TTW_JOB_WORKERS``), so a 50 ms sweep never waits behind 20 diagnoses.

Engines (``TTW_JOB_ENGINE``): ``dask`` (the service's default) runs every long job on Dask
distributed, a ``LocalCluster`` of worker processes started with the service (one per CPU) or the
cluster whose scheduler ``TTW_DASK_SCHEDULER`` names; ``local`` runs them in this service's own
worker processes (``TTW_JOB_PROCESSES``) or threads. Short jobs always run locally: they gain
nothing from a cluster and must never queue behind long work there. The database stays the one
record of state, progress and results in both: the Dask task is :meth:`JobRunner.run` itself,
which opens its own connections in the worker (so a remote cluster needs a database it can reach,
e.g. PostgreSQL). A job whose worker dies is run again by Dask on another worker (the attempt resumes
the ``running`` row), at most :data:`DASK_ALLOWED_FAILURES` times, then it fails with a message
saying so. Inside a job, :func:`app.services.parallel.parallel_map` spreads independent pieces (a diagnosis's candidates,
a study's grid points or samples, chunks of speeds) over the cluster's workers; outside a Dask
job it is a plain loop, so the same computation runs unchanged on every engine.

Cancellation is cooperative: a cancelled queued job never starts; a running one stops at its
next progress report (the computation's ``ctx.progress`` raises :class:`JobCancelled`; the
report is a conditional UPDATE on ``state = 'running'``, so a cancel made by another process
is seen too). A result finished after the cancel is kept in the cache but the job stays cancelled.
"""

from __future__ import annotations

import datetime as dt
import logging
import os
import socket
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from sqlalchemy import or_, select, update
from sqlalchemy.orm import Session

from ..db.base import utcnow
from ..db.models import Job
from ..db.session import Database
from .errors import Conflict, NotFound, ServiceError
from .results import ResultStore
from .tasks import Task, TaskContext

log = logging.getLogger(__name__)

UNFINISHED = ("queued", "running")
#: Worker deaths a job may survive on the service's LocalCluster (Dask reschedules the task on
#: another worker each time); one more and the job fails saying that its workers died.
DASK_ALLOWED_FAILURES = 2
#: Most error items kept in a failed job's error (as in a 422).
MAX_ERROR_ITEMS = 20


class JobCancelled(Exception):
    """Raised inside a computation (from its progress callback) when its job was cancelled."""


def _error(status_code: int, detail: Any) -> dict[str, Any]:
    return {"status_code": int(status_code), "detail": detail}


class JobManager:
    def __init__(self, db: Database, store: ResultStore, *, workers: int = 2, short_workers: int = 1,
                 short_s: float = 5.0, heartbeat_s: float = 5.0, exclusive: bool = True, processes: bool = False,
                 engine: str = "local", dask_scheduler: str | None = None, dask_workers: int | None = None):
        """``workers``: long jobs run at once (threads that run them, or wait on the engine for them);
        ``engine``: ``"local"`` or ``"dask"`` (see the module docstring); ``dask_scheduler``: the
        address of an existing scheduler (else a LocalCluster of ``dask_workers`` processes,
        default one per CPU, is started by :meth:`start`)."""
        if engine not in ("local", "dask"):
            raise ValueError(f"engine must be 'local' or 'dask', not {engine!r}")
        self.engine = engine
        self.dask: DaskEngine | None = (DaskEngine(db, store, dask_scheduler, dask_workers)
                                        if engine == "dask" else None)
        self.db = db
        self.store = store
        self.heartbeat_s = float(heartbeat_s)
        self.exclusive = exclusive
        self.short_s = float(short_s)
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self._executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ttw-job")
        self._short = ThreadPoolExecutor(max_workers=short_workers, thread_name_prefix="ttw-job-short")
        self._active: set[str] = set()
        self._cancelled: set[str] = set()
        self._short_ids: set[str] = set()
        self._submit_lock = threading.Lock()
        self.runner = JobRunner(db, store, self.owner)
        #: Process mode: (long, short) process pools; the threads above only wait on them, so the
        #: computations never hold this process's GIL (the event loop, /health, stay responsive).
        self._processes = None
        if processes:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            ctx = multiprocessing.get_context("spawn")
            args = (db.engine.url.render_as_string(hide_password=False), store.version, self.owner, os.getpid())
            self._processes = (   # with Dask, long jobs run on the cluster: no local pool for them
                None if engine == "dask" else
                ProcessPoolExecutor(workers, mp_context=ctx, initializer=_child_init, initargs=args),
                ProcessPoolExecutor(short_workers, mp_context=ctx, initializer=_child_init, initargs=args))
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._heartbeat: threading.Thread | None = None

    # -- lifecycle -------------------------------------------------------------------
    def start(self) -> None:
        self.recover()
        if self.dask is not None:
            try:
                self.dask.start(self.owner)
            except Exception:
                self.dask.close()
                raise
        self._heartbeat = threading.Thread(target=self._beat, name="ttw-job-heartbeat", daemon=True)
        self._heartbeat.start()

    def shutdown(self) -> None:
        """Stop taking work; jobs not finished are marked failed (they will not finish)."""
        self._stop.set()
        self._executor.shutdown(wait=False, cancel_futures=True)
        self._short.shutdown(wait=False, cancel_futures=True)
        if self._processes is not None:
            for pool in self._processes:
                if pool is not None:
                    pool.shutdown(wait=False, cancel_futures=True)
        if self.dask is not None:
            self.dask.close()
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
    def submit(self, session: Session, task: Task, *, cost_s: float = float("inf")) -> Job:
        """Persist a queued job (committed) and hand it to a pool; an identical unfinished job
        (same content hash) is returned instead. ``cost_s``: the estimated run time [s]."""
        key = self.store.key(task)
        with self._submit_lock:
            existing = session.execute(select(Job).where(Job.result_key == key, Job.state.in_(UNFINISHED))
                                       .order_by(Job.created_at).limit(1)).scalar_one_or_none()
            if existing is None and self.store.lookup(key) is not None:
                # The identical job finished between the caller's cache lookup and now: that job
                # (its result is stored) answers this request too, rather than a second job.
                existing = session.execute(select(Job).where(Job.result_key == key, Job.state == "succeeded")
                                           .order_by(Job.finished_at.desc()).limit(1)).scalar_one_or_none()
            if existing is not None:
                return existing
            now = utcnow()
            job = Job(id=uuid.uuid4().hex, kind=task.kind, state="queued", progress=0.0, request=task.to_record(),
                      result_key=key, owner=self.owner, heartbeat_at=now, created_at=now)
            session.add(job)
            session.commit()
        with self._lock:
            self._active.add(job.id)
        short = cost_s < self.short_s
        pool = self._short if short else self._executor
        if short:
            with self._lock:
                self._short_ids.add(job.id)
        try:
            pool.submit(self._run, job.id)
        except RuntimeError:  # executor shut down
            with self._lock:
                self._active.discard(job.id)
            self._finish(job.id, state="failed", error=_error(503, "the server is shutting down"))
        return job

    def cancel(self, session: Session, job_id: str) -> Job:
        """Cancel a queued or running job (409 when it has finished already)."""
        job = session.get(Job, job_id)
        if job is None:
            raise NotFound("job", job_id)
        n = session.execute(update(Job).where(Job.id == job_id, Job.state.in_(UNFINISHED))
                            .values(state="cancelled", finished_at=utcnow(),
                                    error=_error(499, "cancelled by a client (DELETE /jobs/{id})"))).rowcount
        session.commit()
        session.refresh(job)
        if not n:
            raise Conflict(f"job {job_id} has already {job.state}; only queued or running jobs can be cancelled")
        with self._lock:
            if job_id in self._active:
                self._cancelled.add(job_id)
        return job

    def _set(self, job_id: str, **kw: Any) -> bool:
        return self.runner.set(job_id, **kw)

    def _finish(self, job_id: str, **kw: Any) -> None:
        self.runner.finish(job_id, **kw)

    def _run(self, job_id: str) -> None:
        """Thread mode: run here. Process mode: run in a worker process (see :class:`JobRunner`).
        Dask: long jobs run on the cluster, this thread waits for them."""
        short = job_id in self._short_ids
        try:
            if self.dask is not None and not short:
                if job_id not in self._cancelled:
                    self.dask.run(job_id)
            elif self._processes is None:
                self.runner.run(job_id, cancelled=lambda: job_id in self._cancelled)
            else:
                pool = self._processes[1] if short else self._processes[0]
                pool.submit(_child_run, job_id).result()
        except WorkersDied as exc:
            log.error("job %s: %s", job_id, exc)
            self._finish(job_id, state="failed", error=_error(500, str(exc)))
        except Exception:  # pragma: no cover - a worker process died (OOM killer, SIGKILL)
            log.exception("job %s: worker process failed", job_id)
            self._finish(job_id, state="failed", error=_error(500, "the worker process running this job died"))
        finally:
            with self._lock:
                self._active.discard(job_id)
                self._cancelled.discard(job_id)
                self._short_ids.discard(job_id)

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


class JobRunner:
    """Runs one job's computation and records its state; the same code in a job thread or in a
    worker process (which has its own Database and ResultStore, and the parent's owner id).

    Cancellation: ``cancelled()`` (the parent's in-process flag, thread mode) is checked at every
    progress report, and the job row is re-read at most every ``CHECK_S`` seconds (a conditional
    UPDATE on ``state = 'running'``), so a cancel made by any process stops the computation at
    its next report. In a worker process a dead parent ends the computation too.
    """

    CHECK_S = 0.25

    def __init__(self, db: Database, store: ResultStore, owner: str, parent_pid: int | None = None):
        self.db, self.store, self.owner, self.parent_pid = db, store, owner, parent_pid

    def set(self, job_id: str, *, only_if: tuple[str, ...] = UNFINISHED, **values: Any) -> bool:
        with self.db.session() as session:
            n = session.execute(update(Job).where(Job.id == job_id, Job.owner == self.owner, Job.state.in_(only_if))
                                .values(**values)).rowcount
            session.commit()
        return bool(n)

    def finish(self, job_id: str, *, only_if: tuple[str, ...] = UNFINISHED, **values: Any) -> None:
        self.set(job_id, only_if=only_if, finished_at=utcnow(), **values)

    def progress(self, job_id: str, cancelled=lambda: False):
        import time

        last = [0.0, time.monotonic()]

        def report(fraction: float) -> None:
            if cancelled():
                raise JobCancelled(job_id)
            if self.parent_pid is not None and os.getppid() != self.parent_pid:
                os._exit(3)  # the server died: stop computing for nobody
            fraction = min(max(float(fraction), 0.0), 0.99)
            now = time.monotonic()
            if fraction - last[0] >= 0.01 or now - last[1] >= self.CHECK_S:
                last[0], last[1] = max(fraction, last[0]), now
                if not self.set(job_id, only_if=("running",), progress=last[0], heartbeat_at=utcnow()):
                    raise JobCancelled(job_id)  # cancelled (or failed) meanwhile, maybe by another process
        return report

    def run(self, job_id: str, cancelled=lambda: False, resume: bool = False) -> None:
        """Run a queued job (``resume``: also a ``running`` one, whose earlier attempt died with its
        Dask worker; a cancelled or finished job is never run)."""
        try:
            if cancelled():
                return
            if not self.set(job_id, only_if=("queued", "running") if resume else ("queued",), state="running",
                            started_at=utcnow(), heartbeat_at=utcnow(), progress=0.01):
                return
            with self.db.session() as session:
                record = session.execute(select(Job.request).where(Job.id == job_id)).scalar_one()
            task = Task.from_record(record)
            key = self.store.key(task)
            if self.store.lookup(key) is None:
                key, _ = self.store.compute(task, TaskContext(db=self.db, progress=self.progress(job_id, cancelled)))
            self.finish(job_id, only_if=("running",), state="succeeded", progress=1.0, result_key=key)
        except JobCancelled:
            log.info("job %s cancelled", job_id)
        except ServiceError as exc:
            detail = getattr(exc, "errors", None) or exc.detail
            if isinstance(detail, list) and len(detail) > MAX_ERROR_ITEMS:
                detail = [*detail[:MAX_ERROR_ITEMS], {"loc": ["body"], "type": "too_many_errors",
                                                      "msg": f"{len(detail) - MAX_ERROR_ITEMS} more errors not listed "
                                                             f"({len(detail)} in all)"}]
            self.finish(job_id, state="failed", error=_error(exc.status_code, detail))
        except Exception:
            log.exception("job %s failed", job_id)
            self.finish(job_id, state="failed", error=_error(500, "internal error while running the job"))


#: The worker process's runner (set by :func:`_child_init`).
_CHILD: JobRunner | None = None


def _child_init(url: str, version: str, owner: str, parent_pid: int) -> None:
    """Initializer of a job worker process: its own engine (a few connections) and result store."""
    global _CHILD
    import signal

    from ..db.session import create_database

    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the server's Ctrl-C is the parent's to handle
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    db = create_database(url, pool_size=2)
    _CHILD = JobRunner(db, ResultStore(db, memory_entries=0, version=version), owner, parent_pid)
    # A server killed with SIGKILL cannot shut its pool down: the worker leaves when its parent is gone
    # (it is re-parented), instead of idling on as an orphan. Its running job is failed at the next start.
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True, name="ttw-parent-watch").start()


def _exit_with_parent(parent_pid: int, interval_s: float = 1.0) -> None:
    while os.getppid() == parent_pid:
        time.sleep(interval_s)
    os._exit(0)


def _child_run(job_id: str) -> None:
    assert _CHILD is not None
    _CHILD.run(job_id)


# -- the Dask engine ---------------------------------------------------------------------------

class WorkersDied(RuntimeError):
    """Every attempt of a job died with its Dask worker (OOM killer, SIGKILL, a crash)."""


def default_dask_workers(server_processes: int = 1) -> int:
    """Worker processes of the service's LocalCluster: the CPUs this process may use, shared by
    the server's processes (``TTW_WORKERS``), at least one."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return max(1, cpus // max(1, int(server_processes)))


class DaskEngine:
    """Runs jobs on Dask distributed: a LocalCluster of worker processes (one thread each, BLAS
    limited to one thread) owned by this engine, or an existing cluster at ``scheduler``.

    The task sent for a job is ``_dask_run(job_id, ...)``: the worker builds (once per process) its
    own :class:`JobRunner` on the same database URL and runs the job there, so state, progress,
    cancellation and the result go through the database exactly as with the local engine.
    """

    def __init__(self, db: Database, store: ResultStore, scheduler: str | None = None, workers: int | None = None):
        self.db, self.store = db, store
        self.scheduler = scheduler
        self.workers = workers or default_dask_workers()
        self.cluster = None
        self.client = None
        self._args: tuple = ()

    def start(self, owner: str) -> None:
        import dask
        from distributed import Client, LocalCluster

        url = self.db.engine.url.render_as_string(hide_password=False)
        if self.scheduler:
            self.client = Client(self.scheduler, timeout="30s", set_as_default=False)
            parent_pid = None   # an external cluster's workers are not our children
        else:
            # Dask's nanny already starts its workers with one BLAS/OpenMP thread (pre-spawn-environ).
            with dask.config.set({"distributed.scheduler.allowed-failures": DASK_ALLOWED_FAILURES}):
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            host="127.0.0.1", scheduler_port=0, dashboard_address=None,
                                            silence_logs=logging.WARNING)
            self.client = Client(self.cluster, set_as_default=False)
            parent_pid = os.getpid()   # the LocalCluster's worker processes are children of this one
        self._args = (url, self.store.version, owner, parent_pid)
        log.info("jobs run on Dask: %s (%d workers)", self.client.scheduler.address,
                 len(self.client.scheduler_info(n_workers=-1).get("workers", {})))

    def run(self, job_id: str) -> None:
        """Run a job on the cluster and wait for it; raise :class:`WorkersDied` when Dask gave up."""
        from distributed import KilledWorker

        if self.client is None:
            raise RuntimeError("the Dask engine is not started")
        future = self.client.submit(_dask_run, job_id, *self._args, key=f"ttw-job-{job_id}", pure=False)
        try:
            future.result()
        except KilledWorker as exc:
            raise WorkersDied(f"the Dask worker running this job died {DASK_ALLOWED_FAILURES + 1} times "
                              f"(last on {getattr(exc, 'last_worker', None) or 'a worker'}); the job was not "
                              "finished. It may need more memory than a worker has; submit it again") from None
        finally:
            future.release()

    def close(self) -> None:
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # pragma: no cover - shutting down anyway
                    log.exception("closing the Dask engine")
        self.client = self.cluster = None


#: The job runners of this Dask worker process, one per (database URL, version, owner).
_DASK_RUNNERS: dict[tuple, JobRunner] = {}
_DASK_LOCK = threading.Lock()


def _dask_run(job_id: str, url: str, version: str, owner: str, parent_pid: int | None) -> None:
    """The Dask task of a job: run it (or resume it after a dead worker) with this process's runner."""
    key = (url, version, owner)
    with _DASK_LOCK:
        runner = _DASK_RUNNERS.get(key)
        if runner is None:
            from ..db.session import create_database

            db = create_database(url, pool_size=2)
            # The service's own LocalCluster: a killed server must not leave computations running.
            watch = parent_pid if parent_pid is not None and os.getppid() == parent_pid else None
            runner = _DASK_RUNNERS[key] = JobRunner(db, ResultStore(db, memory_entries=0, version=version),
                                                    owner, watch)
    runner.run(job_id, resume=True)
