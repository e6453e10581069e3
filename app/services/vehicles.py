"""Vehicles: create, read, replace, delete (one transaction each)."""

from __future__ import annotations

from sqlalchemy import delete as sa_delete, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session
from sqlalchemy.orm.exc import StaleDataError

from ..db.models import Comparison, Diagnosis, TrackLog, Vehicle, VehicleVersion
from ..db.base import utcnow
from ..schemas.common import PlausibilityWarningOut
from ..schemas.vehicles import VehicleIn, VehicleOut
from .errors import Conflict, NotFound
from .parameters import plausibility_warnings, resolve_parameters, validate_effects


def _out(vehicle: Vehicle, log_count: int) -> VehicleOut:
    out = VehicleOut.model_validate(vehicle, from_attributes=True)
    out.log_count = log_count
    out.warnings = [PlausibilityWarningOut(**w) for w in plausibility_warnings(vehicle.model, vehicle.parameters)]
    return out


def _log_counts(session: Session, ids: list[int]) -> dict[int, int]:
    if not ids:
        return {}
    rows = session.execute(select(TrackLog.vehicle_id, func.count()).where(TrackLog.vehicle_id.in_(ids))
                           .group_by(TrackLog.vehicle_id)).all()
    return {vid: n for vid, n in rows}


def _get(session: Session, vehicle_id: int) -> Vehicle:
    vehicle = session.get(Vehicle, vehicle_id)
    if vehicle is None:
        raise NotFound("vehicle", vehicle_id)
    return vehicle


def _check_name(session: Session, name: str, exclude_id: int | None = None) -> None:
    stmt = select(Vehicle.id).where(Vehicle.name == name)
    if exclude_id is not None:
        stmt = stmt.where(Vehicle.id != exclude_id)
    if session.execute(stmt).first() is not None:
        raise Conflict(f"a vehicle named {name!r} already exists")


def _commit(session: Session, name: str, vehicle_id: int | None = None) -> None:
    """Commit; a unique-name clash or a concurrent change of the same vehicle answers 409 saying which."""
    try:
        session.commit()
    except StaleDataError:
        session.rollback()
        raise Conflict(f"vehicle {vehicle_id} was changed by another request meanwhile; nothing was written: "
                       "read it again and send the change again") from None
    except IntegrityError:
        session.rollback()
        stmt = select(Vehicle.id).where(Vehicle.name == name)
        if vehicle_id is not None:
            stmt = stmt.where(Vehicle.id != vehicle_id)
        if session.execute(stmt).first() is not None:
            raise Conflict(f"a vehicle named {name!r} already exists") from None
        raise Conflict(f"vehicle {vehicle_id} was changed by another request meanwhile (a new version was added); "
                       "nothing was written: send the change again") from None


def create_vehicle(session: Session, data: VehicleIn) -> VehicleOut:
    resolved = resolve_parameters(data.model, data.preset, data.parameters)
    effects = list(validate_effects(resolved.model, data.effects))
    _check_name(session, data.name)
    vehicle = Vehicle(name=data.name, model=resolved.model, preset=data.preset, overrides=data.parameters,
                      parameters=resolved.parameters_json, effects=effects, version=1)
    session.add(vehicle)
    try:
        session.flush()
    except IntegrityError:
        session.rollback()
        raise Conflict(f"a vehicle named {data.name!r} already exists") from None
    session.add(VehicleVersion(vehicle_id=vehicle.id, number=1, model=resolved.model,
                               parameters=resolved.parameters_json, effects=effects, note="created"))
    _commit(session, data.name)
    return _out(vehicle, 0)


def list_vehicles(session: Session, *, model: str | None = None, limit: int = 100, offset: int = 0) -> tuple[list[VehicleOut], int]:
    stmt = select(Vehicle)
    count = select(func.count()).select_from(Vehicle)
    if model is not None:
        stmt, count = stmt.where(Vehicle.model == model), count.where(Vehicle.model == model)
    vehicles = list(session.execute(stmt.order_by(Vehicle.id).limit(limit).offset(offset)).scalars())
    counts = _log_counts(session, [v.id for v in vehicles])
    return [_out(v, counts.get(v.id, 0)) for v in vehicles], int(session.execute(count).scalar_one())


def get_vehicle(session: Session, vehicle_id: int) -> VehicleOut:
    vehicle = _get(session, vehicle_id)
    return _out(vehicle, _log_counts(session, [vehicle_id]).get(vehicle_id, 0))


def replace_vehicle(session: Session, vehicle_id: int, data: VehicleIn) -> VehicleOut:
    vehicle = _get(session, vehicle_id)
    model = data.model if data.model is not None or data.preset is not None else vehicle.model
    resolved = resolve_parameters(model, data.preset, data.parameters)
    effects = list(validate_effects(resolved.model, data.effects))
    _check_name(session, data.name, exclude_id=vehicle_id)
    changed = (resolved.model != vehicle.model or resolved.parameters_json != vehicle.parameters
               or effects != list(vehicle.effects or []))
    vehicle.name, vehicle.model, vehicle.preset = data.name, resolved.model, data.preset
    vehicle.overrides, vehicle.parameters, vehicle.effects = data.parameters, resolved.parameters_json, effects
    if changed:  # a new version: the history keeps the old one
        vehicle.version += 1
        session.add(VehicleVersion(vehicle_id=vehicle.id, number=vehicle.version, model=resolved.model,
                                   parameters=resolved.parameters_json, effects=effects, note="replaced (PUT)"))
    vehicle.updated_at = utcnow()
    _commit(session, data.name, vehicle_id)
    return _out(vehicle, _log_counts(session, [vehicle_id]).get(vehicle_id, 0))


def delete_vehicle(session: Session, vehicle_id: int, *, cascade: bool = False, store=None) -> None:
    """Delete a vehicle. With logs attached: 409, unless ``cascade`` (then its logs go too).

    Its diagnoses go with it, and so do their cached results (``store``: the ResultStore), so a
    diagnosis id can never answer for a deleted vehicle."""
    vehicle = _get(session, vehicle_id)
    n_logs = _log_counts(session, [vehicle_id]).get(vehicle_id, 0)
    if n_logs and not cascade:
        raise Conflict(f"vehicle {vehicle_id} has {n_logs} track log(s); delete them first or pass cascade=true")
    if n_logs:
        session.execute(sa_delete(TrackLog).where(TrackLog.vehicle_id == vehicle_id))
    # Versions, comparisons and diagnoses belong to the vehicle and go with it.
    session.execute(sa_delete(Comparison).where(Comparison.vehicle_id == vehicle_id))
    diagnoses = list(session.execute(select(Diagnosis.id).where(Diagnosis.vehicle_id == vehicle_id)).scalars())
    session.execute(sa_delete(Diagnosis).where(Diagnosis.vehicle_id == vehicle_id))
    session.delete(vehicle)
    _commit(session, vehicle.name, vehicle_id)
    if store is not None:
        store.forget(diagnoses)
