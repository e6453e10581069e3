"""One spelling of castor, newton metres as ``_Nm``: the renamed keys in every stored JSON.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-16

The parameter ``caster_angle_rad`` is now ``castor_angle_rad``; the torques ``peak_nm``,
``peak_nm_se``, ``torque_nm`` and ``steer_torque_nm`` are ``peak_Nm``, ``peak_Nm_se``,
``torque_Nm`` and ``steer_torque_Nm`` (``_nm`` reads as nanometres). Every stored parameter set,
request and result is rewritten: a key, a string value or a word inside a string (a dotted name, a
candidate name, a note, a recommendation) that is an old name as a whole identifier becomes the new
one. The rows: vehicles (overrides, parameters, effects), vehicle versions (parameters, effects,
note), jobs (request, error), cached results (body), comparisons (calibrate, result), diagnoses
(result, accepted candidate). Track logs are left alone: their summaries describe the files, whose
torque column was ``steer_torque_Nm`` already.

Cached results are converted, not deleted: they are the stored answers of jobs, parameter studies
and design advice whose ids (content keys) clients hold, some of them minutes of computation; the
rename is a change of keys only, so the converted body is what the renamed code answers. (A
deleted row would turn its succeeded job into a 410.) Their keys stay: a new request hashes the
new names, so it never meets an old key, and a stored id keeps naming its result.

``downgrade()`` renames back. Text that held a new name before the upgrade (none was written by
the service; a log name or a message quoting a file's ``steer_torque_Nm`` column could) would be
renamed too.

The names are listed here rather than imported: a migration keeps meaning what it meant when the
schema reached it, whatever the code's tables become.
"""
import json
import re
from typing import Sequence, Union

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: Union[str, None] = "0003"
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None

RENAMES = {
    "caster_angle_rad": "castor_angle_rad",
    "peak_nm": "peak_Nm",
    "peak_nm_se": "peak_Nm_se",
    "torque_nm": "torque_Nm",
    "steer_torque_nm": "steer_torque_Nm",
}

#: table -> (primary key, {column: how it is stored}): ``json`` a JSON column, ``json_text`` a text
#: column holding JSON (the cached response bodies), ``text`` a plain string.
COLUMNS = {
    "vehicles": ("id", {"overrides": "json", "parameters": "json", "effects": "json"}),
    "vehicle_versions": ("id", {"parameters": "json", "effects": "json", "note": "text"}),
    "jobs": ("id", {"request": "json", "error": "json"}),
    "cached_results": ("key", {"body": "json_text"}),
    "comparisons": ("id", {"calibrate": "json", "result": "json"}),
    "diagnoses": ("id", {"result": "json", "accepted_candidate": "text"}),
}
TYPES = {"json": sa.JSON(), "json_text": sa.Text(), "text": sa.Text()}


def _renamer(names: dict[str, str]):
    """A function renaming, in a JSON value, every key and string that is (or contains, as a whole
    identifier) one of ``names``."""
    word = re.compile(r"(?<![A-Za-z0-9_])(" + "|".join(sorted(map(re.escape, names), key=len, reverse=True))
                      + r")(?![A-Za-z0-9_])")

    def text(s: str) -> str:
        return word.sub(lambda m: names[m.group(1)], s)

    def value(v):
        if isinstance(v, dict):
            return {text(k): value(x) for k, x in v.items()}
        if isinstance(v, list):
            return [value(x) for x in v]
        if isinstance(v, str):
            return text(v)
        return v
    return value


def _convert(stored, kind: str, rename):
    """The renamed value of a stored one, or None when nothing in it changes."""
    if stored is None:
        return None
    value = json.loads(stored) if kind == "json_text" else stored
    renamed = rename(value)
    if renamed == value:
        return None
    if kind == "json_text":   # as the service writes it: compact, key order kept
        return json.dumps(renamed, separators=(",", ":"), ensure_ascii=False)
    return renamed


def _rename_all(names: dict[str, str]) -> None:
    bind = op.get_bind()
    rename = _renamer(names)
    for table_name, (pk, columns) in COLUMNS.items():
        table = sa.table(table_name, sa.column(pk), *(sa.column(c, TYPES[k]) for c, k in columns.items()))
        # Only rows whose text holds an old name need reading (LIKE is a coarse filter: '_' matches
        # any character, and SQLite's LIKE ignores case; the renamer decides).
        holds = sa.or_(*(sa.cast(table.c[c], sa.Text).like(f"%{old}%") for c in columns for old in names))
        keys = bind.execute(sa.select(table.c[pk]).where(holds)).scalars().all()
        for key in keys:   # one row at a time: cached bodies can be megabytes
            row = bind.execute(sa.select(*(table.c[c] for c in columns)).where(table.c[pk] == key)).one()
            changes = {}
            for (c, kind), stored in zip(columns.items(), row):
                new = _convert(stored, kind, rename)
                if new is not None:
                    changes[c] = new
            if changes:
                bind.execute(sa.update(table).where(table.c[pk] == key).values(**changes))


def upgrade() -> None:
    _rename_all(RENAMES)


def downgrade() -> None:
    _rename_all({new: old for old, new in RENAMES.items()})
