"""A unit of cacheable work (:class:`Task`) and what a computation may use besides it.

This module imports nothing of the other services: the computation modules, the
computation table (:mod:`.computations`), the result store (:mod:`.results`) and the jobs
all import it, so imports run one way.

The content key of a task is the sha256 of the canonical JSON (sorted keys, no spaces,
shortest float repr, NaN refused) of::

    {"format": RESULT_FORMAT, "version": <ttw package version>, "kind": ...,
     "model": ..., "parameters": <full parameter set>, "inputs": <normalised request>}

so a new package version (or a change of the response format) never returns an old result.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Protocol

from pydantic import BaseModel

from ..db.session import Database

if TYPE_CHECKING:
    from ..core.config import Settings

#: Bump when the JSON shape of a stored result changes (invalidates every entry).
RESULT_FORMAT = 2


def package_version() -> str:
    import ttw_core

    return str(ttw_core.__version__)


def canonical_json(obj: Any) -> str:
    """Deterministic JSON: sorted keys, compact separators, NaN/inf refused."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


@dataclass(frozen=True)
class Task:
    """Which computation, on which vehicle, with which inputs.

    Everything that enters the key is plain JSON, so a task can be hashed, stored as a job and
    rebuilt in another process. ``built`` is the core model when the request already built it
    (the synchronous path carries it down, so the model is built once); it is not part of the
    key and not stored.
    """

    kind: str
    model: str
    parameters: dict[str, Any]
    inputs: dict[str, Any]
    #: ``canonical_json(parameters)`` when the caller has it already (memoised parameter sets).
    parameters_canonical: str | None = field(default=None, compare=False, repr=False)
    #: The core model of (model, parameters, inputs["effects"]) if already built.
    built: Any = field(default=None, compare=False, repr=False)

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
    """``(task, ctx) -> response schema instance`` (with ``cached=False`` where the schema has it)."""

    def __call__(self, task: Task, ctx: TaskContext) -> BaseModel: ...


#: The size rule of the synchronous answer, one line per kind: the setting bounding the size a
#: request may have and still be answered at once (200); above it the request is a job (202)
#: like one sent with ``?background=true``. ``None``: always answered at once (mode shapes are
#: one eigen-decomposition); ``"always"``: always a job (a diagnosis takes seconds to minutes).
#: Sizes: speeds of a sweep, samples of a simulation (x NONLINEAR_COST for the nonlinear path),
#: samples of the log of a fit, samples of the logs of a comparison.
SYNC_LIMITS: dict[str, str | None] = {
    "root-locus": "sync_speeds_limit",
    "decay-rate": "sync_speeds_limit",
    "mode-shapes": None,
    "steer-impulse": "sync_simulation_samples",
    "log-fit": "sync_fit_samples",
    "comparison": "sync_comparison_samples",
    "diagnosis": "always",
    "parameter-study": "always",   # many eigen-analyses (a grid, or samples of the uncertain parameters)
    "design-advice": "always",     # an optimisation over eigen-analyses
}


def runs_in_background(settings: "Settings", kind: str, size: float, asked: bool) -> bool:
    """Whether a request becomes a job: when asked (``?background=true``), or by :data:`SYNC_LIMITS`."""
    limit = SYNC_LIMITS.get(kind)
    if asked or limit == "always":
        return True
    return limit is not None and size > getattr(settings, limit)
