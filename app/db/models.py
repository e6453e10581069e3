"""ORM tables. Schemas for the HTTP API live in :mod:`app.schemas` (kept separate on purpose).

Tables
------
vehicles       named parameter sets (model + preset + overrides, and the resolved parameters)
track_logs     uploaded logs: raw bytes (parsed on upload, never executed, stored in the
               database rather than under any path), summary of the parse
               (the parsed samples too, as a compressed .npz blob)
cached_results content-addressed results (analyses, simulations, fits), key = sha256 of the
               canonical JSON of (kind, model, parameters, request, package version)
jobs           background work (202 responses): state, progress, result key, error
vehicle_versions  every version of a vehicle (model + parameters + effects), numbered 1, 2, ...
comparisons    a version compared with track logs (the validation loop's error history)
diagnoses      a diagnosis of a version against logs, and which candidate was accepted
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import JSON, Float, ForeignKey, Integer, LargeBinary, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from .base import Base, UTCDateTime, utcnow


#: SQLite: AUTOINCREMENT, so a deleted row's id is never handed out again (ids name things in URLs).
NO_REUSE = {"sqlite_autoincrement": True}


class Vehicle(Base):
    __tablename__ = "vehicles"
    __table_args__ = NO_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    model: Mapped[str] = mapped_column(String(64))
    preset: Mapped[str | None] = mapped_column(String(64))
    #: The overrides as given (relative to the preset or to the model's defaults).
    overrides: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    #: The full, validated parameter set (``model_dump(mode="json")``).
    parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    #: Enabled physical effects, ``[{"name": ..., "parameters": {...}}]`` (the current version's).
    effects: Mapped[list[dict[str, Any]]] = mapped_column(JSON, default=list, server_default="[]")
    #: Number of the current version (1 at creation; +1 per PUT, new version or accepted candidate).
    version: Mapped[int] = mapped_column(Integer, default=1, server_default="1")
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow)
    updated_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)
    #: Optimistic locking: every ORM UPDATE of a vehicle says ``WHERE version = <the version read>``
    #: (the services set the new number themselves); a concurrent writer's UPDATE matches no row.
    __mapper_args__ = {"version_id_col": version, "version_id_generator": False}

    logs: Mapped[list["TrackLog"]] = relationship(back_populates="vehicle", passive_deletes="all")
    versions: Mapped[list["VehicleVersion"]] = relationship(
        back_populates="vehicle", cascade="all, delete-orphan", passive_deletes=True,
        order_by="VehicleVersion.number")


class TrackLog(Base):
    __tablename__ = "track_logs"
    __table_args__ = NO_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    vehicle_id: Mapped[int | None] = mapped_column(
        ForeignKey("vehicles.id", ondelete="RESTRICT"), index=True)
    speed_kmh: Mapped[float] = mapped_column(Float)
    castor_trail_mm: Mapped[float | None] = mapped_column(Float)
    #: The client's file name, kept as a label only (never used as a path).
    original_filename: Mapped[str | None] = mapped_column(String(255))
    format: Mapped[str] = mapped_column(String(16))
    size_bytes: Mapped[int] = mapped_column(Integer)
    sha256: Mapped[str] = mapped_column(String(64), index=True)
    content: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    #: The parsed samples (SI), ``numpy.savez_compressed`` of ``time_s`` and each channel: read
    #: instead of re-parsing ``content`` for every fit and comparison (None for rows older than 0003).
    arrays: Mapped[bytes | None] = mapped_column(LargeBinary, deferred=True)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow)

    vehicle: Mapped[Vehicle | None] = relationship(back_populates="logs")


class CachedResult(Base):
    __tablename__ = "cached_results"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    kind: Mapped[str] = mapped_column(String(40), index=True)
    package_version: Mapped[str] = mapped_column(String(64), index=True)
    #: The response payload as canonical JSON text, without the ``cached`` flag.
    body: Mapped[str] = mapped_column(Text)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow)


class Job(Base):
    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(40))
    #: queued | running | succeeded | failed
    state: Mapped[str] = mapped_column(String(16), index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    #: The normalised, self-contained request (model, parameters, inputs) to run.
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    result_key: Mapped[str | None] = mapped_column(String(64))
    #: ``{"status_code": int, "detail": ...}`` when failed.
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    #: ``host:pid:boot-id`` of the process running it.
    owner: Mapped[str | None] = mapped_column(String(200))
    heartbeat_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow)
    started_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime)


class VehicleVersion(Base):
    __tablename__ = "vehicle_versions"
    __table_args__ = (UniqueConstraint("vehicle_id", "number"), NO_REUSE)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    vehicle_id: Mapped[int] = mapped_column(ForeignKey("vehicles.id", ondelete="CASCADE"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    model: Mapped[str] = mapped_column(String(64))
    parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    effects: Mapped[list[dict[str, Any]]] = mapped_column(JSON, default=list)
    #: Why this version exists (created, replaced, candidate accepted from diagnosis ...).
    note: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow)

    vehicle: Mapped[Vehicle] = relationship(back_populates="versions")


class Comparison(Base):
    __tablename__ = "comparisons"
    __table_args__ = NO_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    vehicle_id: Mapped[int] = mapped_column(ForeignKey("vehicles.id", ondelete="CASCADE"), index=True)
    version: Mapped[int] = mapped_column(Integer)
    #: Sorted ids of the logs compared (the key of "the same logs" in the error history).
    log_ids: Mapped[list[int]] = mapped_column(JSON)
    calibrate: Mapped[list[str]] = mapped_column(JSON, default=list)
    total_error: Mapped[float] = mapped_column(Float)
    result: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow)


class Diagnosis(Base):
    __tablename__ = "diagnoses"

    #: The content hash of the diagnosis request (identical requests share one diagnosis).
    id: Mapped[str] = mapped_column(String(64), primary_key=True)
    vehicle_id: Mapped[int] = mapped_column(ForeignKey("vehicles.id", ondelete="CASCADE"), index=True)
    version: Mapped[int] = mapped_column(Integer)
    log_ids: Mapped[list[int]] = mapped_column(JSON)
    result: Mapped[dict[str, Any]] = mapped_column(JSON)
    accepted_candidate: Mapped[str | None] = mapped_column(String(200))
    accepted_version: Mapped[int | None] = mapped_column(Integer)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime, default=utcnow)
