"""Track logs: parse on upload (never executed, never written to a client-chosen path; the raw
bytes are kept in the database), list, read back, delete, fit (Eq. 9, cached)."""

from __future__ import annotations

import hashlib
import io
import json
import math
from pathlib import PurePath
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np
from sqlalchemy import delete as sa_delete
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ttw_core import fitting
from ttw_core.io import LogFormatError, TrackLog, detect_impulse, free_decay_window, log_format, read_log
from ttw_core.units import mps_to_kmh

from ..db.models import TrackLog as TrackLogRow
from ..db.models import Vehicle
from ..schemas.logs import FitOut, FitRequest, LogOut, LogSummary
from .errors import Conflict, InvalidRequest, NotFound, PayloadTooLarge
from .tasks import Task, TaskContext

if TYPE_CHECKING:  # the container runs this module's tasks; it imports its computation
    from .container import Outcome, Services

def edge_kmh(speed_kmh: float) -> float:
    """A speed as it is stored and answered [km/h]: the float noise of the m/s round trip left out
    (``30 / 3.6 * 3.6 = 30.000000000000004`` is stored as 30.0)."""
    return round(float(speed_kmh), 9)


#: Run-time estimate of an Eq. 9 fit per sample [s] (bench_fitting: about 5 ms for 5,000 samples; x4 margin).
FIT_S_PER_SAMPLE = 4e-6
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


def parse_log(data: bytes, *, fmt: str, speed_kmh: float | None, castor_trail_mm: float | None,
              filename: str | None, max_bytes: int, name: str | None = None, extra_columns: str = "raise", limits: dict[str, int] | None = None):
    """The core's TrackLog from bytes (422 naming the field, row or column otherwise).

    ``name`` names the log; without it the file's ``# name:`` line, else ``filename``. ``limits``: ``max_columns``, ``max_samples`` and (for .mat)
    ``max_inflated_bytes``, from :func:`parse_limits`."""
    kwargs = dict(limits or {})
    if fmt != "mat":
        kwargs.pop("max_inflated_bytes", None)
    try:
        return read_log(data, format=fmt, speed_kmh=speed_kmh, castor_trail_mm=castor_trail_mm, filename=filename,
                        name=name, max_bytes=max_bytes, extra_columns=extra_columns, **kwargs)
    except LogFormatError as exc:
        raise _log_error(exc) from None
    except (ValueError, TypeError, OverflowError, MemoryError) as exc:
        raise InvalidRequest.at(["body", "file"], f"cannot read the log: {exc}", "log_format") from None


def parse_limits(settings: Any) -> dict[str, int]:
    """The parsing limits of the settings (TTW_MAX_COLUMNS, TTW_MAX_SAMPLES, TTW_MAX_INFLATED_MB)."""
    return {"max_columns": settings.max_columns, "max_samples": settings.max_samples,
            "max_inflated_bytes": settings.max_inflated_bytes}


def pack_arrays(log: Any) -> bytes:
    """The parsed samples as a compressed .npz (``time_s`` and one array per channel, SI)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, time_s=log.time_s, **{f"channel__{k}": v for k, v in log.channels.items()})
    return buf.getvalue()


def unpack_log(row: TrackLogRow, blob: bytes):
    """The core's TrackLog from a stored .npz (no re-parse; the time checks run again, cheaply)."""
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        t = z["time_s"]
        channels = {k[len("channel__"):]: z[k] for k in z.files if k.startswith("channel__")}
    src = {c["name"]: c.get("source_unit", "rad") for c in (row.summary or {}).get("channels", [])}
    return TrackLog(t, channels, row.speed_kmh / 3.6, None if row.castor_trail_mm is None else row.castor_trail_mm / 1000.0,
                    "", row.original_filename or row.name, {k: src[k] for k in channels if k in src})


def summarize(log: Any) -> LogSummary:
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
        speed_kmh=edge_kmh(log.speed_kmh),
        castor_trail_mm=None if log.castor_trail_mm is None else round(float(log.castor_trail_mm), 9),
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


def create_log(session: Session, services: Services, *, stream: BinaryIO, filename: str | None,
               speed_kmh: float | None, castor_trail_mm: float | None, vehicle_id: int | None,
               name: str | None, extra_columns: str = "raise", allow_duplicate: bool = False) -> LogOut:
    """Parse, summarise and store an upload. The same bytes stored already (same sha256) answer 409
    naming the stored log (its URL in ``Location``), unless ``allow_duplicate``."""
    limit = services.settings.max_upload_bytes
    data = _read_limited(stream, limit)
    if not data:
        raise InvalidRequest.at(["body", "file"], "the file is empty")
    sha256 = hashlib.sha256(data).hexdigest()
    if not allow_duplicate:
        same = session.execute(select(TrackLogRow.id, TrackLogRow.name).where(TrackLogRow.sha256 == sha256)
                               .order_by(TrackLogRow.id).limit(1)).first()
        if same is not None:
            raise Conflict(f"this file is stored already as log {same.id} ({same.name!r}, same sha256 {sha256[:12]}...): "
                           f"use it (GET /api/v1/logs/{same.id}), or send allow_duplicate=true to store a second copy",
                           location=f"/api/v1/logs/{same.id}")
    if vehicle_id is not None and session.get(Vehicle, vehicle_id) is None:
        raise NotFound("vehicle", vehicle_id)
    label = PurePath(filename).name[:255] if filename else None
    fmt = log_format(label, data[:16])   # the core's: the suffix, else the first bytes
    session.close()   # no connection held while parsing
    with services.computing():
        log = parse_log(data, fmt=fmt, speed_kmh=speed_kmh, castor_trail_mm=castor_trail_mm, filename=label,
                        max_bytes=limit, extra_columns=extra_columns, limits=parse_limits(services.settings))
        summary = summarize(log)
        arrays = pack_arrays(log)
    row = TrackLogRow(name=(name or log.name or label or "log")[:200], vehicle_id=vehicle_id,
                      speed_kmh=edge_kmh(log.speed_kmh),
                      castor_trail_mm=None if log.castor_trail_mm is None else round(float(log.castor_trail_mm), 9),
                      original_filename=label, format=fmt, size_bytes=len(data),
                      sha256=sha256, content=data, arrays=arrays,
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


def load_logs(db: Any, log_ids: list[int], settings: Any = None) -> dict[int, Any]:
    """id -> the core's TrackLog, read in one short session (closed before the caller computes):
    from the stored .npz, or parsed from the raw bytes for rows older than migration 0003."""
    from sqlalchemy.orm import undefer

    out = {}
    with db.session() as session:
        rows = session.execute(select(TrackLogRow).where(TrackLogRow.id.in_(list(log_ids)))
                               .options(undefer(TrackLogRow.arrays))).scalars().all()
        pending = {r.id: (r, r.arrays) for r in rows}
        missing = [r.id for r in rows if r.arrays is None]
        raw = {}
        if missing:
            raw = dict(session.execute(select(TrackLogRow.id, TrackLogRow.content)
                                       .where(TrackLogRow.id.in_(missing))).all())
    for lid, (row, blob) in pending.items():
        if blob is not None:
            out[lid] = unpack_log(row, blob)
        else:
            limits = parse_limits(settings) if settings is not None else None
            out[lid] = parse_log(raw[lid], fmt=row.format, speed_kmh=row.speed_kmh, castor_trail_mm=row.castor_trail_mm,
                                 filename=row.original_filename, max_bytes=max(row.size_bytes, 1), extra_columns="ignore",
                                 limits=limits)
    return out


def _finite_or_none(a) -> list[float | None]:
    return [float(x) if math.isfinite(x) else None for x in np.asarray(a, dtype=float)]


def get_log(session: Session, services: Services, log_id: int) -> LogOut:
    """A log's record and summary (``stream_log`` gives its samples)."""
    return _out(_get(session, log_id))


#: Samples per chunk of a streamed ``include_data`` answer.
STREAM_CHUNK = 20_000


def _json_floats(a: np.ndarray) -> str:
    """A JSON array body (without brackets) of floats, NaN/inf as null, shortest repr."""
    parts = np.asarray(a, dtype=float).tolist()
    return ",".join("null" if not math.isfinite(x) else repr(x) for x in parts)


def stream_log(services: Services, log_id: int):
    """(first chunk, iterator of the rest) of ``GET /logs/{id}?include_data=true``: the LogOut JSON
    with ``data`` written chunk by chunk (never the whole document in memory). The first chunk
    is made eagerly so a missing log is a 404, not a broken stream."""
    with services.db.session() as session:
        row = _get(session, log_id)
        head = _out(row).model_dump_json(exclude={"data"})
    log = load_logs(services.db, [log_id], services.settings)[log_id]

    def rest():
        def series(a):
            for i in range(0, a.size, STREAM_CHUNK):
                yield ("," if i else "") + _json_floats(a[i:i + STREAM_CHUNK])
        yield '"time_s":['
        yield from series(log.time_s)
        yield '],"channels":{'
        for k, (name, values) in enumerate(log.channels.items()):
            yield ("," if k else "") + f'"{name}":['
            yield from series(values)
            yield "]"
        yield '},"units":' + json.dumps(dict(log.units)) + "}}"
    return head[:-1] + ',"data":{', rest()


def delete_log(session: Session, log_id: int, store=None) -> None:
    """Delete a log. Its cached fits stay (keyed on the bytes' sha256, shared by identical uploads);
    the diagnoses made with it go, with their cached results (``store``: the ResultStore)."""
    from ..db.models import Diagnosis

    row = _get(session, log_id)
    diagnoses = [did for did, ids in session.execute(select(Diagnosis.id, Diagnosis.log_ids)) if log_id in (ids or [])]
    if diagnoses:
        session.execute(sa_delete(Diagnosis).where(Diagnosis.id.in_(diagnoses)))
    session.delete(row)
    session.commit()
    if store is not None:
        store.forget(diagnoses)


# -- the Eq. 9 fit ------------------------------------------------------------------------

def compute_log_fit(task: Task, ctx: TaskContext) -> FitOut:
    inp = task.inputs
    if ctx.db is None:
        raise RuntimeError("log-fit needs the database")
    with ctx.db.session() as session:
        lid = session.execute(select(TrackLogRow.id).where(TrackLogRow.sha256 == inp["sha256"]).limit(1)).scalar_one_or_none()
    if lid is None:
        raise NotFound("log with sha256", inp["sha256"])
    log = load_logs(ctx.db, [lid])[lid]
    if log.speed_kmh != inp["speed_kmh"] or log.castor_trail_mm != inp["castor_trail_mm"]:
        # another upload of the same bytes with other metadata: the task's own speed and trail count
        log = TrackLog(log.time_s, dict(log.channels), inp["speed_kmh"] / 3.6,
                       None if inp["castor_trail_mm"] is None else inp["castor_trail_mm"] / 1000.0, "", log.name,
                       log.source_units)
    opts = inp["options"]
    channels = opts["channels"]
    if channels is not None:
        unknown = [c for c in channels if c not in log.channels]
        if unknown:
            raise InvalidRequest.at(["body", "channels"], f"unknown channel(s) {unknown}; the log has {sorted(log.channels)}")
    window = "auto" if opts["window"] is None else (opts["window"]["start_s"], opts["window"]["stop_s"])
    try:
        fit = fitting.fit_log(log, channels=channels, n_modes=opts["n_modes"], n_real=opts["n_real"],
                              real_terms=opts.get("real_terms", "all_valid"), baseline=opts["baseline"], window=window,
                              robust_intervals=opts.get("robust_intervals", True))
    except (ValueError, ArithmeticError) as exc:
        field = getattr(exc, "field", None)
        loc = ["body", "window"] if field == "window" or "window" in str(exc) else ["body"]
        raise InvalidRequest.at(loc, str(exc), "fit_error") from None
    d = fit.to_dict(include_series=bool(opts["include_series"]))
    speed_mps, trail_m = d.pop("speed_mps", None), d.pop("castor_trail_m", None)   # km/h and mm at the edge
    d["speed_kmh"] = None if speed_mps is None else edge_kmh(float(mps_to_kmh(speed_mps)))
    d["castor_trail_mm"] = None if trail_m is None else round(trail_m * 1000.0, 9)
    d["log_sha256"] = inp["sha256"]
    d["cached"] = False
    return FitOut.model_validate(d)


def run_fit(session: Session, services: Services, log_id: int, request: FitRequest, *, background: bool = False) -> Outcome:
    row = _get(session, log_id)
    inputs = {"sha256": row.sha256, "format": row.format, "speed_kmh": row.speed_kmh,
              "castor_trail_mm": row.castor_trail_mm, "options": request.model_dump(mode="json")}
    task = Task("log-fit", "", {}, inputs)
    n = int((row.summary or {}).get("n_samples", 0))
    return services.execute(session, task, background=background, size=n, cost_s=FIT_S_PER_SAMPLE * n)
