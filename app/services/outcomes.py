"""What a computing request answers (:class:`Outcome`), and the one writer of stored answers
(:func:`stored_body`), which is the one place that sets ``cached``.

Below every other service module (it imports none of them), so a computation module, the
result store and the container can all use it.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel

from ..db.models import Job


def stored_body(result: BaseModel) -> str:
    """The JSON a repeated request answers: the response schema with ``cached: true`` (a schema
    without the flag, e.g. a stored comparison, unchanged). The store keeps these bytes, and a
    stored answer sends them unchanged (:mod:`app.api.outcome`)."""
    if "cached" in type(result).model_fields:
        result = result.model_copy(update={"cached": True})
    return result.model_dump_json()


@dataclass
class Outcome:
    """What a computing endpoint answers: a fresh result (200, ``cached: false``), a stored body
    (200, the bytes of :func:`stored_body`, ``cached: true``) or an accepted job (202)."""

    result: BaseModel | None = None
    body: str | None = None
    job: Job | None = None
