"""Content-addressed results: every analysis, simulation and fit is stored once.

A result is stored under its task's key (:meth:`.tasks.Task.key`) as the JSON of the response
schema with ``cached: true``, which is exactly what a repeated request answers: the bytes go
out unchanged (:func:`.outcomes.stored_body` is the one place that writes them, and the one place
that sets ``cached``; a fresh result goes out as the schema instance, ``cached: false``, validated
by FastAPI). Rows of other package versions are purged at start-up. A small in-process LRU
sits in front of the table.
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict

from pydantic import BaseModel
from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError

from ..db.models import CachedResult
from ..db.session import Database
from .computations import run_task
from .outcomes import stored_body
from .tasks import Task, TaskContext, package_version

log = logging.getLogger(__name__)


class ResultStore:
    """The cache table plus an in-process LRU of bodies."""

    def __init__(self, db: Database, *, memory_entries: int = 256, memory_bytes: int = 64 * 2**20,
                 version: str | None = None):
        self.db = db
        self.version = version or package_version()
        self._memory: OrderedDict[str, str] = OrderedDict()
        self._memory_entries = memory_entries
        #: Bound on the characters held; a body above 1/16 of it is never held (big sweeps stay in the table).
        self._memory_bytes = memory_bytes
        self._memory_size = 0
        self._lock = threading.Lock()

    # -- keys and lookups ------------------------------------------------------------
    def key(self, task: Task) -> str:
        return task.key(self.version)

    def _remember(self, key: str, body: str) -> None:
        if self._memory_entries <= 0 or len(body) > self._memory_bytes // 16:
            return
        with self._lock:
            old = self._memory.pop(key, None)
            if old is not None:
                self._memory_size -= len(old)
            self._memory[key] = body
            self._memory_size += len(body)
            while len(self._memory) > self._memory_entries or self._memory_size > self._memory_bytes:
                _, dropped = self._memory.popitem(last=False)
                self._memory_size -= len(dropped)

    def peek(self, key: str) -> str | None:
        """The body if it is in the in-process LRU (no I/O: safe on the event loop)."""
        with self._lock:
            body = self._memory.get(key)
            if body is not None:
                self._memory.move_to_end(key)
            return body

    def lookup(self, key: str) -> str | None:
        with self._lock:
            body = self._memory.get(key)
            if body is not None:
                self._memory.move_to_end(key)
                return body
        with self.db.session() as session:
            body = session.execute(select(CachedResult.body).where(CachedResult.key == key)).scalar_one_or_none()
        if body is not None:
            self._remember(key, body)
        return body

    def store(self, key: str, kind: str, body: str) -> None:
        """Insert a stored body (:func:`stored_body`; its own transaction; a concurrent identical
        insert is fine)."""
        with self.db.session() as session:
            session.add(CachedResult(key=key, kind=kind, package_version=self.version, body=body))
            try:
                session.commit()
            except IntegrityError:
                session.rollback()
        self._remember(key, body)

    # -- compute ---------------------------------------------------------------------
    def compute(self, task: Task, ctx: TaskContext | None = None) -> tuple[str, BaseModel]:
        """Run a task and store its result. Returns (key, the fresh result, ``cached=False``). No
        session is held meanwhile (computations open their own short sessions)."""
        result = run_task(task, ctx or TaskContext(db=self.db))
        key = self.key(task)
        self.store(key, task.kind, stored_body(result))
        return key, result

    def forget(self, keys) -> int:
        """Delete stored results (the table and the in-process LRU): dependent rows go with their sources."""
        keys = [k for k in keys if k]
        if not keys:
            return 0
        with self._lock:
            for k in keys:
                old = self._memory.pop(k, None)
                if old is not None:
                    self._memory_size -= len(old)
        with self.db.session() as session:
            n = session.execute(delete(CachedResult).where(CachedResult.key.in_(keys))).rowcount
            session.commit()
        return int(n or 0)

    # -- maintenance -----------------------------------------------------------------
    def purge_other_versions(self) -> int:
        """Delete results of other package versions (run at start-up)."""
        with self.db.session() as session:
            n = session.execute(delete(CachedResult).where(CachedResult.package_version != self.version)).rowcount
            session.commit()
        with self._lock:
            self._memory.clear()
            self._memory_size = 0
        if n:
            log.info("purged %d cached results of other package versions", n)
        return int(n or 0)
