"""Track logs: parse on upload (never executed, never written to a client-chosen path; the raw
bytes are kept in the database), list, read back, delete, fit (Eq. 9, cached)."""

from __future__ import annotations

import hashlib
import math
from pathlib import PurePath
from typing import Any, BinaryIO

import numpy as np
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..db.models import TrackLog as TrackLogRow
from ..db.models import Vehicle
from ..schemas.logs import FitOut, FitRequest, LogOut, LogSummary
from .container import Outcome, Services
from .errors import InvalidRequest, NotFound, PayloadTooLarge, Unavailable
from .features import has_fitting, has_logs
from .results import Task, TaskContext, computation

#: Fields of a LogFormatError that are form fields of the upload; anything else is about the file.
_FORM_FIELDS = {"speed_kmh", "castor_trail_mm"}


def _log_error(exc: Exception) -> InvalidRequest:
    field = getattr(exc, "field", None)
    if field in _FORM_FIELDS:
        return InvalidRequest.at(["body", field], str(exc), "log_format")
    msg = str(exc)
    where = [f"{attr} {getattr(exc, attr)}" for attr in ("line", "row", "column") if getattr(exc, attr, None) is not None]
    if where:
        msg += f" [{', '.join(where)}]"
    return InvalidRequest.at(["body", "file"], msg, "log_format")


def _format_of(filename: str | None, data: bytes) -> str:
    suffix = PurePath(filename or "").suffix.lower()
    if suffix == ".mat":
        return "mat"
    if suffix in (".csv", ".txt", ".tsv"):
        return "csv"
    return "mat" if data[:6] == b"MATLAB" else "csv"


def parse_log(data: bytes, *, fmt: str, speed_kmh: float | None, castor_trail_mm: float | None,
              name: str | None, max_bytes: int, extra_columns: str = "raise"):
    """The core's TrackLog from bytes (422 naming the field, row or column otherwise)."""
    from ttw_core.io import LogFormatError, read_log

    try:
        return read_log(data, format=fmt, speed_kmh=speed_kmh, castor_trail_mm=castor_trail_mm, name=name,
                        max_bytes=max_bytes, extra_columns=extra_columns)
    except LogFormatError as exc:
        raise _log_error(exc) from None
    except (ValueError, TypeError, OverflowError, MemoryError) as exc:
        raise InvalidRequest.at(["body", "file"], f"cannot read the log: {exc}", "log_format") from None


def summarize(log: Any) -> LogSummary:
    from ttw_core.io import detect_impulse, free_decay_window

    notes: list[str] = []
    impulse = window = None
    try:
        imp = detect_impulse(log)
        impulse = {"time_s": float(imp.time_s), "end_time_s": float(imp.end_time_s),
                   "source_channel": imp.source_channel, "method": imp.method}
        w = free_decay_window(log, impulse=imp)
        window = [float(w[0]), float(w[1])]
    except ValueError as exc:
        notes.append(str(exc))
    t = log.time_s
    return LogSummary(
        channels=[{"name": k, "unit": log.units[k], "source_unit": (log.source_units or {}).get(k, log.units[k])}
                  for k in log.channels],
        n_samples=log.n_samples, sample_rate_hz=float(log.sample_rate_hz), start_s=float(t[0]), stop_s=float(t[-1]),
        speed_kmh=float(log.speed_kmh), castor_trail_mm=None if log.castor_trail_mm is None else float(log.castor_trail_mm),
        impulse=impulse, free_decay_window_s=window, notes=notes)


def _read_limited(stream: BinaryIO, limit: int) -> bytes:
    data = stream.read(limit + 1)
    if len(data) > limit:
        raise PayloadTooLarge(f"the file is larger than the upload limit of {limit / 2**20:g} MiB (TTW_MAX_UPLOAD_MB)")
    return data


def _out(row: TrackLogRow, data: dict[str, Any] | None = None) -> LogOut:
    return LogOut(id=row.id, name=row.name, vehicle_id=row.vehicle_id, speed_kmh=row.speed_kmh,
                  castor_trail_mm=row.castor_trail_mm, original_filename=row.original_filename, format=row.format,
                  size_bytes=row.size_bytes, sha256=row.sha256, created_at=row.created_at,
                  summary=LogSummary.model_validate(row.summary), data=data)


def _require_logs() -> None:
    if not has_logs():
        raise Unavailable("track logs are not available in this build of ttw_core")


def create_log(session: Session, services: Services, *, stream: BinaryIO, filename: str | None,
               speed_kmh: float | None, castor_trail_mm: float | None, vehicle_id: int | None,
               name: str | None, extra_columns: str = "raise") -> LogOut:
    _require_logs()
    limit = services.settings.max_upload_bytes
    data = _read_limited(stream, limit)
    if not data:
        raise InvalidRequest.at(["body", "file"], "the file is empty")
    if vehicle_id is not None and session.get(Vehicle, vehicle_id) is None:
        raise NotFound("vehicle", vehicle_id)
    label = PurePath(filename).name[:255] if filename else None
    fmt = _format_of(label, data)
    log = parse_log(data, fmt=fmt, speed_kmh=speed_kmh, castor_trail_mm=castor_trail_mm, name=label, max_bytes=limit,
                    extra_columns=extra_columns)
    summary = summarize(log)
    row = TrackLogRow(name=(name or log.name or label or "log")[:200], vehicle_id=vehicle_id,
                      speed_kmh=float(log.speed_kmh),
                      castor_trail_mm=None if log.castor_trail_mm is None else float(log.castor_trail_mm),
                      original_filename=label, format=fmt, size_bytes=len(data),
                      sha256=hashlib.sha256(data).hexdigest(), content=data,
                      summary=summary.model_dump(mode="json"))
    session.add(row)
    session.commit()
    return _out(row)


def list_logs(session: Session, *, vehicle_id: int | None = None, limit: int = 100,
              offset: int = 0) -> tuple[list[LogOut], int]:
    stmt = select(TrackLogRow)
    count = select(func.count()).select_from(TrackLogRow)
    if vehicle_id is not None:
        stmt, count = stmt.where(TrackLogRow.vehicle_id == vehicle_id), count.where(TrackLogRow.vehicle_id == vehicle_id)
    rows = session.execute(stmt.order_by(TrackLogRow.id).limit(limit).offset(offset)).scalars()
    return [_out(r) for r in rows], int(session.execute(count).scalar_one())


def _get(session: Session, log_id: int) -> TrackLogRow:
    row = session.get(TrackLogRow, log_id)
    if row is None:
        raise NotFound("log", log_id)
    return row


def _reparse(row: TrackLogRow, max_bytes: int):
    return parse_log(row.content, fmt=row.format, speed_kmh=row.speed_kmh, castor_trail_mm=row.castor_trail_mm,
                     name=row.original_filename, max_bytes=max(max_bytes, row.size_bytes), extra_columns="ignore")


def _finite_or_none(a) -> list[float | None]:
    return [float(x) if math.isfinite(x) else None for x in np.asarray(a, dtype=float)]


def get_log(session: Session, services: Services, log_id: int, *, include_data: bool = False) -> LogOut:
    row = _get(session, log_id)
    data = None
    if include_data:
        _require_logs()
        log = _reparse(row, services.settings.max_upload_bytes)
        data = {"time_s": _finite_or_none(log.time_s), "channels": {k: _finite_or_none(v) for k, v in log.channels.items()},
                "units": dict(log.units)}
    return _out(row, data)


def delete_log(session: Session, log_id: int) -> None:
    """Delete a log (its cached fits stay: they are content-addressed and shared)."""
    session.delete(_get(session, log_id))
    session.commit()


# -- the Eq. 9 fit ------------------------------------------------------------------------

@computation("log-fit")
def compute_log_fit(task: Task, ctx: TaskContext) -> FitOut:
    from ttw_core.fitting import fit_log

    inp = task.inputs
    if ctx.db is None:
        raise RuntimeError("log-fit needs the database")
    with ctx.db.session() as session:
        row = session.execute(select(TrackLogRow).where(TrackLogRow.sha256 == inp["sha256"]).limit(1)).scalar_one_or_none()
        if row is None:
            raise NotFound("log with sha256", inp["sha256"])
        content = row.content
    log = parse_log(content, fmt=inp["format"], speed_kmh=inp["speed_kmh"], castor_trail_mm=inp["castor_trail_mm"],
                    name=None, max_bytes=len(content), extra_columns="ignore")
    opts = inp["options"]
    channels = opts["channels"]
    if channels is not None:
        unknown = [c for c in channels if c not in log.channels]
        if unknown:
            raise InvalidRequest.at(["body", "channels"], f"unknown channel(s) {unknown}; the log has {sorted(log.channels)}")
    window = "auto" if opts["window"] is None else (opts["window"]["start_s"], opts["window"]["stop_s"])
    try:
        fit = fit_log(log, channels=channels, n_modes=opts["n_modes"], n_real=opts["n_real"], baseline=opts["baseline"],
                      window=window)
    except (ValueError, ArithmeticError) as exc:
        field = getattr(exc, "field", None)
        loc = ["body", "window"] if field == "window" or "window" in str(exc) else ["body"]
        raise InvalidRequest.at(loc, str(exc), "fit_error") from None
    d = fit.to_dict(include_series=bool(opts["include_series"]))
    d["log_sha256"] = inp["sha256"]
    d["cached"] = False
    return FitOut.model_validate(d)


def run_fit(session: Session, services: Services, log_id: int, request: FitRequest, *, background: bool = False) -> Outcome:
    _require_logs()
    if not has_fitting():
        raise Unavailable("the Eq. 9 fit is not available in this build of ttw_core")
    row = _get(session, log_id)
    inputs = {"sha256": row.sha256, "format": row.format, "speed_kmh": row.speed_kmh,
              "castor_trail_mm": row.castor_trail_mm, "options": request.model_dump(mode="json")}
    task = Task("log-fit", "", {}, inputs)
    n = int((row.summary or {}).get("n_samples", 0))
    return services.execute(session, task, background=background or n > services.settings.sync_fit_samples)
