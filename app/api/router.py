"""The /api/v1 router: every resource router included here."""

from __future__ import annotations

from fastapi import APIRouter

from .routes import analyses, catalog, health, jobs, logs, simulations, validation, vehicles
from .routes import design_advice, parameter_studies
from .routes import reports

API_PREFIX = "/api/v1"

api_router = APIRouter(prefix=API_PREFIX)
api_router.include_router(health.router)
api_router.include_router(catalog.router)
api_router.include_router(vehicles.router)
api_router.include_router(analyses.router)
api_router.include_router(simulations.router)
api_router.include_router(logs.router)
api_router.include_router(jobs.router)
api_router.include_router(validation.router)
api_router.include_router(parameter_studies.router)
api_router.include_router(design_advice.router)
api_router.include_router(reports.router)
