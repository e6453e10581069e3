"""The validation loop over HTTP: comparisons, diagnoses (jobs), accepting a candidate as a
new vehicle version, manual versions, the error history (the shipped studies: :mod:`.studies`).

No physics here: everything is :mod:`ttw_core.validation`. Each request is one
transaction; an accept writes the version, its comparison and the diagnosis' acceptance
together or not at all.
"""

from __future__ import annotations

import copy
import threading
from typing import TYPE_CHECKING, Any, Sequence

from pydantic import ValidationError
from sqlalchemy import case, select
from sqlalchemy import update as sa_update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from ttw_core.models import get_model_class
from ttw_core.validation.model_moves import MOVES
from ttw_core.validation.parameters import ALIASES   # one name that sets several fields

from ..db.base import utcnow
from ..db.models import Comparison as ComparisonRow
from ..db.models import Diagnosis as DiagnosisRow
from ..db.models import TrackLog as TrackLogRow
from ..db.models import Vehicle, VehicleVersion
from ..schemas.validation import (AcceptOut, AcceptRequest, ComparisonOut, ComparisonRequest, DiagnosisOut,
                                  DiagnosisRequest, HistoryEntry, HistoryOut, VersionIn, VersionOut)
from .errors import Conflict, InvalidRequest, NotFound, pydantic_errors
from .logs import load_logs
from .parameters import build_with_effects, plausibility_warnings, validate_effects
from .tasks import Task, TaskContext, package_version, runs_in_background

from .outcomes import Outcome, stored_body
from .parallel import parallel_map

if TYPE_CHECKING:  # the container runs this module's tasks; it imports its computations
    from .container import Services


# -- lookups ---------------------------------------------------------------------------------

def _vehicle(session: Session, vehicle_id: int) -> Vehicle:
    v = session.get(Vehicle, vehicle_id)
    if v is None:
        raise NotFound("vehicle", vehicle_id)
    return v


def _version(session: Session, vehicle: Vehicle, number: int | None) -> VehicleVersion:
    n = vehicle.version if number is None else number
    row = session.execute(select(VehicleVersion).where(VehicleVersion.vehicle_id == vehicle.id,
                                                       VehicleVersion.number == n)).scalar_one_or_none()
    if row is None:
        raise NotFound(f"version of vehicle {vehicle.id}", n)
    return row


def _log_rows(session: Session, vehicle: Vehicle, log_ids: Sequence[int] | None) -> list[TrackLogRow]:
    if log_ids is None:
        rows = list(session.execute(select(TrackLogRow).where(TrackLogRow.vehicle_id == vehicle.id)
                                    .order_by(TrackLogRow.id)).scalars())
        if not rows:
            raise InvalidRequest.at(["body", "log_ids"], f"vehicle {vehicle.id} has no track logs; upload some "
                                                         "(POST /api/v1/logs with vehicle_id) or give log_ids")
        return rows
    rows = []
    for i, lid in enumerate(sorted(set(log_ids))):
        row = session.get(TrackLogRow, lid)
        if row is None:
            raise InvalidRequest.at(["body", "log_ids", i], f"log {lid} not found")
        rows.append(row)
    return rows


def _model(version: Any):
    """The core model of a version (a VehicleVersion row or a :class:`VersionData`)."""
    cls = get_model_class(version.model)
    params = cls.parameter_class.model_validate(version.parameters)
    return build_with_effects(version.model, params, version.effects or ())


class VersionData:
    """What a computation needs of a version, read before the session closes (no lazy loads later)."""

    def __init__(self, model: str, parameters: dict[str, Any], effects: Sequence[dict[str, Any]], number: int):
        self.model, self.parameters, self.effects, self.number = model, parameters, list(effects or []), number

    @classmethod
    def of(cls, row: VehicleVersion) -> "VersionData":
        return cls(row.model, copy.deepcopy(row.parameters), copy.deepcopy(list(row.effects or [])), row.number)


def _n_samples(rows: Sequence[TrackLogRow]) -> int:
    return int(sum(int((r.summary or {}).get("n_samples", 0)) for r in rows))


def _version_out(v: VehicleVersion) -> VersionOut:
    return VersionOut(vehicle_id=v.vehicle_id, version=v.number, model=v.model, parameters=v.parameters,
                      effects=list(v.effects or []), note=v.note or "", created_at=v.created_at,
                      warnings=plausibility_warnings(v.model, v.parameters))


def _comparison_out(row: ComparisonRow) -> ComparisonOut:
    return ComparisonOut(id=row.id, vehicle_id=row.vehicle_id, version=row.version, log_ids=list(row.log_ids),
                         calibrate=list(row.calibrate or []), total_error=row.total_error, result=row.result,
                         created_at=row.created_at)


def _core_error(exc: Exception, loc: Sequence[str | int]) -> InvalidRequest:
    msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    return InvalidRequest.at(list(loc), str(msg), "validation_error")


# -- comparisons ------------------------------------------------------------------------------

def _compare(version: Any, logs: Sequence[Any], calibrate: Sequence[str], channels: Sequence[str]):
    """The core comparison (CPU only: no session is open while it runs)."""
    from ttw_core.validation import compare

    model = _model(version)
    try:
        return compare(model, list(logs), calibrate=list(calibrate), channels=list(channels))
    except KeyError as exc:
        raise _core_error(exc, ["body", "calibrate"]) from None
    except ValueError as exc:
        raise _core_error(exc, ["body", "log_ids"]) from None


def _store_comparison(session: Session, vehicle_id: int, number: int, log_ids: Sequence[int],
                      calibrate: Sequence[str], cmp_: Any) -> ComparisonRow:
    row = ComparisonRow(vehicle_id=vehicle_id, version=number, log_ids=sorted(log_ids),
                        calibrate=list(calibrate), total_error=float(cmp_.total_error), result=_jsonable(cmp_.to_dict()))
    session.add(row)
    return row


def run_comparison(services: Services, request: ComparisonRequest) -> ComparisonOut | Outcome:
    """Compare a version with logs: read, close the session, compute, write (a second short
    transaction). Above ``TTW_SYNC_COMPARISON_SAMPLES`` samples in total it is a job (an Outcome)."""
    with services.db.session() as session:
        vehicle = _vehicle(session, request.vehicle_id)
        version = VersionData.of(_version(session, vehicle, request.version))
        rows = _log_rows(session, vehicle, request.log_ids)
        log_ids, n = [r.id for r in rows], _n_samples(rows)
        if runs_in_background(services.settings, "comparison", n, False):
            inputs = {"vehicle_id": vehicle.id, "version": version.number, "log_ids": log_ids,
                      "log_sha256": [r.sha256 for r in rows], "effects_enabled": version.effects,
                      "calibrate": list(request.calibrate), "channels": list(request.channels)}
            task = Task("comparison", version.model, version.parameters, inputs)
            return services.execute(session, task, size=n, cost_s=COMPARISON_S_PER_SAMPLE * n)
    with services.computing():
        logs = load_logs(services.db, log_ids, services.settings)
        cmp_ = _compare(version, [logs[i] for i in sorted(log_ids)], request.calibrate, request.channels)
    return _write_comparison(services.db, request.vehicle_id, version.number, log_ids, request.calibrate, cmp_)


#: Run-time estimate of a comparison per sample [s] (measured: 59 s for 35 logs of about 6,000 samples).
COMPARISON_S_PER_SAMPLE = 3e-4


def _write_comparison(db: Any, vehicle_id: int, number: int, log_ids: Sequence[int], calibrate: Sequence[str],
                      cmp_: Any) -> ComparisonOut:
    with db.session() as session:
        vehicle = _vehicle(session, vehicle_id)   # deleted meanwhile: 404, nothing written
        _version(session, vehicle, number)
        row = _store_comparison(session, vehicle.id, number, log_ids, calibrate, cmp_)
        session.commit()
        return _comparison_out(row)


def compute_comparison(task: Task, ctx: TaskContext) -> ComparisonOut:
    inp = task.inputs
    if ctx.db is None:
        raise RuntimeError("a comparison needs the database")
    version = VersionData(task.model, task.parameters, inp["effects_enabled"], inp["version"])
    logs = load_logs(ctx.db, inp["log_ids"])
    missing = [i for i in inp["log_ids"] if i not in logs]
    if missing:
        raise InvalidRequest.at(["body", "log_ids"], f"log(s) {missing} were deleted before the comparison ran")
    ctx.progress(0.05)
    cmp_ = _compare(version, [logs[i] for i in sorted(inp["log_ids"])], inp["calibrate"], inp["channels"])
    ctx.progress(0.95)
    return _write_comparison(ctx.db, inp["vehicle_id"], inp["version"], inp["log_ids"], inp["calibrate"], cmp_)


def list_comparisons(session: Session, vehicle_id: int) -> list[ComparisonOut]:
    _vehicle(session, vehicle_id)
    rows = session.execute(select(ComparisonRow).where(ComparisonRow.vehicle_id == vehicle_id)
                           .order_by(ComparisonRow.id)).scalars()
    return [_comparison_out(r) for r in rows]


def get_comparison(session: Session, comparison_id: int) -> ComparisonOut:
    row = session.get(ComparisonRow, comparison_id)
    if row is None:
        raise NotFound("comparison", comparison_id)
    return _comparison_out(row)


# -- diagnoses (jobs) -------------------------------------------------------------------------

def submit_diagnosis(session: Session, services: Services, request: DiagnosisRequest) -> Outcome:
    """Always a job (202) unless the identical diagnosis is stored (200, cached)."""
    from ttw_core.effects import EFFECTS

    vehicle = _vehicle(session, request.vehicle_id)
    version = _version(session, vehicle, request.version)
    rows = _log_rows(session, vehicle, request.log_ids)
    if request.effects is not None:
        for i, name in enumerate(request.effects):
            if name not in EFFECTS:
                raise InvalidRequest.at(["body", "effects", i], f"unknown effect {name!r}; known: {sorted(EFFECTS)}")
    for i, name in enumerate(request.models or ()):
        move = MOVES.get(name)
        if move is None:
            raise InvalidRequest.at(["body", "models", i], f"unknown model move {name!r}; known: {sorted(MOVES)}")
        if version.model not in move.applies_to:
            raise InvalidRequest.at(["body", "models", i], f"the move {name!r} does not apply to model {version.model!r} "
                                                           f"(it applies to {list(move.applies_to)})")
    inputs = {"vehicle_id": vehicle.id, "version": version.number, "log_ids": [r.id for r in rows],
              "log_sha256": [r.sha256 for r in rows], "effects_enabled": list(version.effects or []),
              "try_effects": request.effects, "recalibrate": request.recalibrate, "try_models": request.models,
              "channels": list(request.channels)}
    task = Task("diagnosis", version.model, version.parameters, inputs)
    key = services.store.key(task)
    if services.store.lookup(key) is not None:
        if session.get(DiagnosisRow, key) is None:
            services.store.forget([key])   # its diagnosis row was deleted (another process's stale entry)
        else:   # made already: its current state (an accept since then included) is in its row
            return Outcome(body=stored_body(get_diagnosis(session, key)))
    return services.execute(session, task)


def compute_diagnosis(task: Task, ctx: TaskContext) -> DiagnosisOut:
    from ttw_core.validation import diagnose

    inp = task.inputs
    if ctx.db is None:
        raise RuntimeError("a diagnosis needs the database")
    did = task.key(package_version())
    with ctx.db.session() as session:
        vehicle = _vehicle(session, inp["vehicle_id"])
        version = VersionData.of(_version(session, vehicle, inp["version"]))
        rows = _log_rows(session, vehicle, inp["log_ids"])
        if [r.sha256 for r in rows] != list(inp["log_sha256"]):
            raise Conflict("the logs changed since the diagnosis was submitted; submit it again")
    logs = load_logs(ctx.db, inp["log_ids"])
    logs = [logs[i] for i in inp["log_ids"]]
    model = _model(version)
    try:
        diag = diagnose(model, logs, effects=inp["try_effects"], recalibrate=inp["recalibrate"],
                        models=inp.get("try_models", []), channels=inp["channels"],
                        progress=lambda f, msg: ctx.progress(f),
                        map_fn=lambda fn, items: parallel_map(
                            fn, items, progress=lambda f: ctx.progress(0.05 + 0.9 * f)))
    except KeyError as exc:
        raise _core_error(exc, ["body", "recalibrate"]) from None
    except ValueError as exc:
        raise _core_error(exc, ["body", "log_ids"]) from None
    d = _jsonable(diag.to_dict())
    candidates = _with_rejections(d.pop("candidates"))
    out = DiagnosisOut(id=did, vehicle_id=inp["vehicle_id"], version=inp["version"], log_ids=inp["log_ids"],
                       candidates=candidates, **{k: v for k, v in d.items() if k != "id"})
    with ctx.db.session() as session:
        vehicle = _vehicle(session, inp["vehicle_id"])   # deleted meanwhile: the job fails 404, nothing cached
        _version(session, vehicle, inp["version"])
        _log_rows(session, vehicle, inp["log_ids"])
        if session.get(DiagnosisRow, did) is None:
            session.add(DiagnosisRow(id=did, vehicle_id=vehicle.id, version=inp["version"], log_ids=inp["log_ids"],
                                     result=out.model_dump(mode="json", exclude={"cached"})))
        # The baseline is this version's comparison against these logs: keep it for the history.
        if not _has_comparison(session, vehicle.id, inp["version"], inp["log_ids"]):
            _store_comparison(session, vehicle.id, inp["version"], inp["log_ids"], [], diag.baseline)
        session.commit()
    return out


def _has_comparison(session: Session, vehicle_id: int, version: int, log_ids: Sequence[int]) -> bool:
    rows = session.execute(select(ComparisonRow).where(ComparisonRow.vehicle_id == vehicle_id,
                                                       ComparisonRow.version == version)).scalars()
    return any(sorted(r.log_ids) == sorted(log_ids) and not r.calibrate for r in rows)


def rejection(candidate: dict[str, Any]) -> str | None:
    """Why a candidate should not be accepted (None: it improves the criterion)."""
    diff = candidate.get("criterion_difference")
    if diff is None:
        return "it could not be fitted (no criterion value)"
    if diff >= 0:
        return (f"it makes the criterion worse (difference {diff:+.4g}; negative is better): the data do not "
                "support it")
    return None


def _with_rejections(candidates: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{**c, "rejected": rejection(c) is not None, "rejection_reason": rejection(c)} for c in candidates]


def get_diagnosis(session: Session, diagnosis_id: str) -> DiagnosisOut:
    row = session.get(DiagnosisRow, diagnosis_id)
    if row is None:
        raise NotFound("diagnosis", diagnosis_id)
    data = {k: v for k, v in row.result.items() if k not in ("accepted_candidate", "accepted_version", "cached")}
    data["candidates"] = _with_rejections(data.get("candidates", []))   # rows stored before the flag, too
    return DiagnosisOut(**data, accepted_candidate=row.accepted_candidate, accepted_version=row.accepted_version)


_ACCEPTING: set[str] = set()
_ACCEPTING_LOCK = threading.Lock()


def accept(services: Services, diagnosis_id: str, request: AcceptRequest) -> AcceptOut:
    """Accept a candidate: version n+1 and its comparison against the diagnosis' logs.

    Read (short session), compute the comparison with no session open, then write in one
    transaction guarded by conditional updates: the diagnosis must still be unaccepted and the
    vehicle still at version n. A loser of a race answers 409 saying which of the two moved.
    Within one process a second accept of a diagnosis being accepted answers 409 at once
    (without computing the comparison again)."""
    with _ACCEPTING_LOCK:
        if diagnosis_id in _ACCEPTING:
            raise Conflict(f"diagnosis {diagnosis_id} is being accepted by another request right now")
        _ACCEPTING.add(diagnosis_id)
    try:
        return _accept(services, diagnosis_id, request)
    finally:
        with _ACCEPTING_LOCK:
            _ACCEPTING.discard(diagnosis_id)


def _accept(services: Services, diagnosis_id: str, request: AcceptRequest) -> AcceptOut:
    with services.db.session() as session:
        row = session.get(DiagnosisRow, diagnosis_id)
        if row is None:
            raise NotFound("diagnosis", diagnosis_id)
        cand = next((c for c in row.result["candidates"] if c["name"] == request.candidate), None)
        if cand is None:
            names = [c["name"] for c in row.result["candidates"]]
            raise InvalidRequest.at(["body", "candidate"], f"no candidate {request.candidate!r} in diagnosis "
                                                           f"{diagnosis_id}; candidates: {names}")
        reason = rejection(cand)
        if reason is not None and not request.confirm:
            raise InvalidRequest.at(["body", "confirm"], f"candidate {request.candidate!r} is rejected: {reason}; "
                                                         "send confirm: true to accept it anyway", "rejected_candidate")
        if row.accepted_candidate is not None:
            raise Conflict(f"diagnosis {diagnosis_id} was already accepted ({row.accepted_candidate!r} -> version "
                           f"{row.accepted_version})")
        vehicle = _vehicle(session, row.vehicle_id)
        if vehicle.version != row.version:
            raise Conflict(f"the diagnosis was made on version {row.version}, but vehicle {vehicle.id} is now at "
                           f"version {vehicle.version}; diagnose the current version again")
        base = VersionData.of(_version(session, vehicle, row.version))
        vehicle_id, model_name, log_ids = vehicle.id, vehicle.model, list(row.log_ids)
        _log_rows(session, vehicle, log_ids)
    params = copy.deepcopy(base.parameters)
    effects = [dict(e) for e in base.effects]
    values = {k: v for k, v in cand["values"].items() if v is not None}
    if cand["kind"] == "model":   # a richer model: its own full set (fitted values applied), no effects carried
        model_name, params, effects = cand["model"], copy.deepcopy(cand["parameters"]), []
        note = f"moved to model {cand['model']} ({cand['name']}) from diagnosis {diagnosis_id[:12]}"
    elif cand["kind"] == "effect":
        eff_params = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(cand["name"] + ".")}
        effects.append({"name": cand["name"], "parameters": eff_params})
        note = f"accepted effect {cand['name']} from diagnosis {diagnosis_id[:12]}"
    else:
        for name, v in values.items():
            for field in ALIASES.get(name, (name,)):
                params[field] = v
        note = f"recalibrated {', '.join(values)} from diagnosis {diagnosis_id[:12]}"
    if request.note:
        note += f": {request.note}"
    new = _validated_version(model_name, params, effects, base.number + 1, loc=["body", "candidate"])
    with services.computing():
        logs = load_logs(services.db, log_ids, services.settings)
        cmp_ = _compare(new, [logs[i] for i in sorted(log_ids)], [], ["steer_angle", "tilt_lever_angle"])
    with services.db.session() as session:
        n = session.execute(sa_update(DiagnosisRow).where(DiagnosisRow.id == diagnosis_id,
                                                          DiagnosisRow.accepted_candidate.is_(None))
                            .values(accepted_candidate=request.candidate, accepted_version=new.number)).rowcount
        if not n:
            session.rollback()
            again = session.get(DiagnosisRow, diagnosis_id)
            if again is None:
                raise NotFound("diagnosis", diagnosis_id)
            raise Conflict(f"diagnosis {diagnosis_id} was accepted by another request meanwhile "
                           f"({again.accepted_candidate!r} -> version {again.accepted_version})")
        vrow = _commit_version(session, vehicle_id, base.number, new, note)
        crow = _store_comparison(session, vehicle_id, new.number, log_ids, [], cmp_)
        _commit(session, vehicle_id, base.number)
        return AcceptOut(diagnosis_id=diagnosis_id, candidate=request.candidate, version=_version_out(vrow),
                         comparison=_comparison_out(crow))


# -- versions and history -----------------------------------------------------------------------

def _validated_version(model: str, params: dict[str, Any], effects: Sequence[dict[str, Any]], number: int, *,
                       loc: Sequence[str | int], overrides: dict[str, Any] | None = None) -> VersionData:
    """The validated parameter set (``params`` with ``overrides`` merged, nested sets key by key) and
    effects of a new version (422 naming the field otherwise)."""
    cls = get_model_class(model)
    try:
        validated = cls.parameter_class.model_validate(params)
        if overrides:
            validated = validated.with_overrides(overrides)
    except ValidationError as exc:
        raise InvalidRequest(pydantic_errors(exc, [*loc, "parameters"])) from None
    effs = validate_effects(model, effects, [*loc, "effects"])
    return VersionData(model, validated.model_dump(mode="json"), list(effs), number)


def _commit_version(session: Session, vehicle_id: int, expected: int, new: VersionData, note: str) -> VehicleVersion:
    """Make ``new`` (number expected + 1) the vehicle's current version, if the vehicle is still at
    ``expected`` (a conditional UPDATE: of two concurrent writers exactly one wins; not committed)."""
    n = session.execute(sa_update(Vehicle).where(Vehicle.id == vehicle_id, Vehicle.version == expected)
                        .values(version=new.number, model=new.model, parameters=new.parameters,
                                effects=list(new.effects), updated_at=utcnow(),
                                # a preset names a set of the old model: gone with a model move
                                preset=case((Vehicle.model == new.model, Vehicle.preset), else_=None))).rowcount
    if not n:
        session.rollback()
        now = session.execute(select(Vehicle.version).where(Vehicle.id == vehicle_id)).scalar_one_or_none()
        if now is None:
            raise NotFound("vehicle", vehicle_id)
        raise Conflict(f"vehicle {vehicle_id} moved from version {expected} to version {now} while this request "
                       f"was being processed; nothing was written: send it again")
    row = VehicleVersion(vehicle_id=vehicle_id, number=new.number, model=new.model, parameters=new.parameters,
                         effects=list(new.effects), note=note)
    session.add(row)
    return row


def _commit(session: Session, vehicle_id: int, expected: int) -> None:
    try:
        session.commit()
    except IntegrityError:
        session.rollback()
        raise Conflict(f"version {expected + 1} of vehicle {vehicle_id} was created by another request meanwhile; "
                       "nothing was written: send it again") from None


def create_version(services: Services, vehicle_id: int, data: VersionIn) -> VersionOut:
    """Add version n+1 (read, validate, compare with the latest log set with no session open, write)."""
    with services.db.session() as session:
        vehicle = _vehicle(session, vehicle_id)
        current, model_name = vehicle.version, vehicle.model
        params = copy.deepcopy(vehicle.parameters)
        effects = copy.deepcopy(list(vehicle.effects or [])) if data.effects is None \
            else [e.model_dump() for e in data.effects]
        latest = session.execute(select(ComparisonRow.log_ids).where(ComparisonRow.vehicle_id == vehicle.id)
                                 .order_by(ComparisonRow.id.desc()).limit(1)).scalar_one_or_none()
        log_ids = []
        if latest:
            log_ids = list(session.execute(select(TrackLogRow.id).where(TrackLogRow.id.in_(list(latest)))).scalars())
    new = _validated_version(model_name, params, effects, current + 1, loc=["body"], overrides=dict(data.parameters))
    cmp_ = None
    if log_ids:
        # Keep the error history complete: compare the new version with the latest log set compared.
        with services.computing():
            logs = load_logs(services.db, log_ids, services.settings)
            cmp_ = _compare(new, [logs[i] for i in sorted(logs)], [], ["steer_angle", "tilt_lever_angle"])
    with services.db.session() as session:
        row = _commit_version(session, vehicle_id, current, new, data.note or "new version")
        if cmp_ is not None:
            _store_comparison(session, vehicle_id, new.number, sorted(logs), [], cmp_)
        _commit(session, vehicle_id, current)
        return _version_out(row)


def list_versions(session: Session, vehicle_id: int) -> list[VersionOut]:
    vehicle = _vehicle(session, vehicle_id)
    return [_version_out(v) for v in vehicle.versions]


def history(session: Session, vehicle_id: int) -> HistoryOut:
    """Versions in order, each with its latest comparison against the most recent log set."""
    vehicle = _vehicle(session, vehicle_id)
    comps = list(session.execute(select(ComparisonRow).where(ComparisonRow.vehicle_id == vehicle_id)
                                 .order_by(ComparisonRow.id)).scalars())
    comps = [c for c in comps if not c.calibrate]
    log_set = sorted(comps[-1].log_ids) if comps else []
    entries = []
    for v in vehicle.versions:
        mine = [c for c in comps if c.version == v.number and sorted(c.log_ids) == log_set]
        c = mine[-1] if mine else None
        per_log = {}
        if c is not None:
            per_log = {lg["name"]: lg["nrmse"] for lg in c.result.get("logs", []) if lg.get("nrmse") is not None}
        entries.append(HistoryEntry(version=v.number, model=v.model, effects=list(v.effects or []),
                                    parameters=v.parameters, note=v.note or "", created_at=v.created_at,
                                    comparison_id=None if c is None else c.id, log_ids=log_set if c else [],
                                    per_log_errors=per_log, total_error=None if c is None else c.total_error))
    return HistoryOut(vehicle_id=vehicle_id, current_version=vehicle.version, log_ids=log_set, versions=entries)


def _jsonable(obj: Any) -> Any:
    """Plain JSON (no numpy scalars, NaN/inf -> None)."""
    import math

    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
