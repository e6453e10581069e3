"""Content-addressed results: every analysis, simulation and fit is stored once.

The key is the sha256 of the canonical JSON (sorted keys, no spaces, shortest float
repr, NaN refused) of::

    {"format": RESULT_FORMAT, "version": <ttw package version>, "kind": ...,
     "model": ..., "parameters": <full parameter set>, "inputs": <normalised request>}

so a new package version (or a change of the response format) never returns an old
result; rows of other versions are purged at start-up. Bodies are stored as the JSON
of the response *without* its ``cached`` flag, which is spliced in on the way out.
A small in-process LRU sits in front of the table.
"""

from __future__ import annotations

import hashlib
import json
import logging
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

from pydantic import BaseModel
from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError

from ..db.models import CachedResult
from ..db.session import Database

log = logging.getLogger(__name__)

#: Bump when the JSON shape of a stored result changes (invalidates every entry).
RESULT_FORMAT = 1


def package_version() -> str:
    import ttw_core

    return str(ttw_core.__version__)


def canonical_json(obj: Any) -> str:
    """Deterministic JSON: sorted keys, compact separators, NaN/inf refused."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


@dataclass(frozen=True)
class Task:
    """A unit of cacheable work: which computation, on which vehicle, with which inputs.

    Everything is plain JSON so a task can be hashed, stored as a job and rebuilt.
    """

    kind: str
    model: str
    parameters: dict[str, Any]
    inputs: dict[str, Any]
    #: ``canonical_json(parameters)`` when the caller has it already (memoised parameter sets).
    parameters_canonical: str | None = field(default=None, compare=False, repr=False)

    def key(self, version: str) -> str:
        """sha256 of ``canonical_json({"format", "inputs", "kind", "model", "parameters", "version"})``,
        assembled from its parts in sorted-key order (the same bytes, without re-encoding the parameters)."""
        params = self.parameters_canonical or canonical_json(self.parameters)
        text = (f'{{"format":{RESULT_FORMAT},"inputs":{canonical_json(self.inputs)},"kind":{canonical_json(self.kind)},'
                f'"model":{canonical_json(self.model)},"parameters":{params},"version":{canonical_json(version)}}}')
        return hashlib.sha256(text.encode()).hexdigest()

    def to_record(self) -> dict[str, Any]:
        return {"kind": self.kind, "model": self.model, "parameters": self.parameters, "inputs": self.inputs}

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> "Task":
        return cls(record["kind"], record["model"], record["parameters"], record["inputs"])


@dataclass
class TaskContext:
    """What a computation may use besides its task: the database (e.g. a log's bytes) and a
    progress callback (fraction 0-1; a no-op outside jobs)."""

    db: Database | None = None
    progress: Callable[[float], None] = field(default=lambda fraction: None)


class Computation(Protocol):
    def __call__(self, task: Task, ctx: TaskContext) -> BaseModel: ...


#: kind -> computation returning the response schema instance (with cached=False).
COMPUTATIONS: dict[str, Computation] = {}


def computation(kind: str) -> Callable[[Computation], Computation]:
    def deco(fn: Computation) -> Computation:
        if kind in COMPUTATIONS and COMPUTATIONS[kind] is not fn:
            raise ValueError(f"computation {kind!r} registered twice")
        COMPUTATIONS[kind] = fn
        return fn
    return deco


#: Modules whose import registers computations.
COMPUTATION_MODULES = ("app.services.analyses", "app.services.simulations", "app.services.logs",
                       "app.services.validation")


def get_computation(kind: str) -> Computation:
    if kind not in COMPUTATIONS:
        import importlib

        for name in COMPUTATION_MODULES:
            importlib.import_module(name)
    try:
        return COMPUTATIONS[kind]
    except KeyError:
        raise KeyError(f"unknown computation {kind!r}; known: {sorted(COMPUTATIONS)}") from None


def run_task(task: Task, ctx: TaskContext | None = None) -> BaseModel:
    """Compute a task without any storage (the CLI uses this)."""
    return get_computation(task.kind)(task, ctx or TaskContext())


def serialize(result: BaseModel) -> str:
    """Body to store: the response JSON without ``cached``."""
    return result.model_dump_json(exclude={"cached"})


def with_cached_flag(body: str, cached: bool) -> bytes:
    """Splice ``"cached": <bool>`` into a stored body (a non-empty JSON object)."""
    flag = b'{"cached":true,' if cached else b'{"cached":false,'
    return flag + body[1:].encode()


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
        """Insert a result (its own transaction; a concurrent identical insert is fine)."""
        with self.db.session() as session:
            session.add(CachedResult(key=key, kind=kind, package_version=self.version, body=body))
            try:
                session.commit()
            except IntegrityError:
                session.rollback()
        self._remember(key, body)

    # -- compute ---------------------------------------------------------------------
    def compute(self, task: Task, ctx: TaskContext | None = None) -> tuple[str, str]:
        """Run a task and store its result. Returns (key, body). No session is held meanwhile
        (computations open their own short sessions)."""
        result = get_computation(task.kind)(task, ctx or TaskContext(db=self.db))
        body = serialize(result)
        key = self.key(task)
        self.store(key, task.kind, body)
        return key, body

    def get_or_compute(self, task: Task) -> tuple[str, bool]:
        """(body, cached)."""
        key = self.key(task)
        body = self.lookup(key)
        if body is not None:
            return body, True
        _, body = self.compute(task)
        return body, False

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
