"""The shipped synthetic validation studies: list them, and load one as a new vehicle with its logs.

The studies themselves (truths, logs, expected verdicts) are :mod:`ttw_core.validation.studies`.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from ttw_core.params.presets import get_preset
from ttw_core.validation.studies import DATA_DIR, available_studies, load_study_meta

from ..db.models import TrackLog as TrackLogRow
from ..db.models import Vehicle, VehicleVersion
from ..schemas.validation import StudyInfo, StudyLoadOut, StudyLoadRequest
from .errors import Conflict, NotFound
from .logs import edge_kmh, pack_arrays, parse_log, summarize


def list_studies() -> list[StudyInfo]:
    out = []
    for name in available_studies():
        m = load_study_meta(name)
        out.append(StudyInfo(name=name, description=m["description"], preset=m["preset"],
                             expected_verdict=m["expected_verdict"], expected_candidate=m.get("expected_candidate"),
                             n_logs=len(m["logs"]), speeds_kmh=[float(f["speed_kmh"]) for f in m["logs"]]))
    return out


def _free_name(session: Session, base: str) -> str:
    """``base``, or ``base (2)``, ``base (3)``, ... : the first no vehicle has."""
    taken = set(session.execute(select(Vehicle.name).where(Vehicle.name.startswith(base))).scalars())
    if base not in taken:
        return base
    return next(f"{base} ({k})" for k in range(2, len(taken) + 3) if f"{base} ({k})" not in taken)


def load_study(session: Session, name: str, request: StudyLoadRequest) -> StudyLoadOut:
    """Create a new vehicle for a shipped study and attach its logs (one transaction). Without
    ``vehicle_name`` the vehicle is named ``study <name>``, or the first free ``study <name> (k)``."""
    if name not in available_studies():
        raise NotFound("study", name)
    meta = load_study_meta(name)
    vname = request.vehicle_name or _free_name(session, f"study {name}")
    if session.execute(select(Vehicle.id).where(Vehicle.name == vname)).first() is not None:
        raise Conflict(f"a vehicle named {vname!r} already exists: give another vehicle_name, or leave it out "
                       "for a free name")
    preset = get_preset(meta["preset"])
    pj = preset.params.model_dump(mode="json")
    vehicle = Vehicle(name=vname, model=preset.model, preset=preset.name, overrides={}, parameters=pj, effects=[],
                      version=1)
    session.add(vehicle)
    session.flush()
    session.add(VehicleVersion(vehicle_id=vehicle.id, number=1, model=preset.model, parameters=pj, effects=[],
                               note=f"created for study {name}"))
    ids = []
    for f in meta["logs"]:
        data = (DATA_DIR / name / Path(f["file"]).name).read_bytes()
        log = parse_log(data, fmt="csv", speed_kmh=float(f["speed_kmh"]), castor_trail_mm=None,
                        filename=f["file"], name=Path(f["file"]).stem, max_bytes=len(data) + 1)
        summary = summarize(log)
        row = TrackLogRow(name=Path(f["file"]).stem, vehicle_id=vehicle.id, speed_kmh=edge_kmh(log.speed_kmh),
                          castor_trail_mm=None if log.castor_trail_mm is None else round(float(log.castor_trail_mm), 9),
                          original_filename=Path(f["file"]).name, format="csv", size_bytes=len(data),
                          sha256=hashlib.sha256(data).hexdigest(), content=data, arrays=pack_arrays(log),
                          summary=summary.model_dump(mode="json"))
        session.add(row)
        session.flush()
        ids.append(row.id)
    try:
        session.commit()
    except IntegrityError:
        session.rollback()
        raise Conflict(f"a vehicle named {vname!r} was created by another request meanwhile") from None
    return StudyLoadOut(study=name, vehicle_id=vehicle.id, vehicle_name=vname, log_ids=ids)
