"""Stored vehicles. DELETE of a vehicle with track logs answers 409 unless ``cascade=true``
(which deletes its logs in the same transaction)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Response, status

from ...schemas.common import MAX_ID, responses
from ...schemas.vehicles import VehicleIn, VehicleOut, VehiclePage
from ...services import vehicles as service
from ..deps import PageDep, ServicesDep, SessionDep, WriteAccess

router = APIRouter(prefix="/vehicles", tags=["vehicles"])

VehicleId = Annotated[int, Path(ge=1, le=MAX_ID)]


@router.post("", response_model=VehicleOut, status_code=status.HTTP_201_CREATED, dependencies=[WriteAccess],
             summary="Create a vehicle (model + preset + overrides)", responses=responses(401, 409, 413))
def create_vehicle(data: VehicleIn, session: SessionDep, response: Response):
    out = service.create_vehicle(session, data)
    response.headers["Location"] = f"/api/v1/vehicles/{out.id}"
    return out


@router.get("", response_model=VehiclePage, summary="List vehicles")
def list_vehicles(session: SessionDep, page: PageDep, model: Annotated[str | None, Query(max_length=64)] = None):
    items, total = service.list_vehicles(session, model=model, limit=page.limit, offset=page.offset)
    return VehiclePage(items=items, total=total, limit=page.limit, offset=page.offset)


@router.get("/{vehicle_id}", response_model=VehicleOut, summary="One vehicle", responses=responses(404))
def get_vehicle(vehicle_id: VehicleId, session: SessionDep):
    return service.get_vehicle(session, vehicle_id)


@router.put("/{vehicle_id}", response_model=VehicleOut, dependencies=[WriteAccess],
            summary="Replace a vehicle: name, preset, overrides, effects as sent; model kept when left out "
                    "(409 if it changed meanwhile or the name is taken)",
            responses=responses(401, 404, 409, 413))
def replace_vehicle(vehicle_id: VehicleId, data: VehicleIn, session: SessionDep):
    return service.replace_vehicle(session, vehicle_id, data)


@router.delete("/{vehicle_id}", status_code=status.HTTP_204_NO_CONTENT, dependencies=[WriteAccess],
               summary="Delete a vehicle (409 if it has logs, unless cascade=true)",
               responses=responses(401, 404, 409))
def delete_vehicle(vehicle_id: VehicleId, session: SessionDep, services: ServicesDep,
                   cascade: Annotated[bool, Query(description="Also delete the vehicle's track logs")] = False):
    service.delete_vehicle(session, vehicle_id, cascade=cascade, store=services.store)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
