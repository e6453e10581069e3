"""Which core pieces this build has (they land one by one; routes answer 501 without them)."""

from __future__ import annotations

import importlib
from functools import lru_cache


@lru_cache(maxsize=None)
def has_module(name: str) -> bool:
    try:
        importlib.import_module(name)
    except ImportError:
        return False
    return True


def has_simulation() -> bool:
    if not has_module("ttw_core.simulation"):
        return False
    import ttw_core.simulation as sim

    return hasattr(sim, "simulate")


def has_logs() -> bool:
    if not has_module("ttw_core.io"):
        return False
    import ttw_core.io as io

    return hasattr(io, "read_log")


def has_fitting() -> bool:
    if not has_module("ttw_core.fitting"):
        return False
    import ttw_core.fitting as fitting

    return hasattr(fitting, "fit_log")


def available_features() -> dict[str, bool]:
    return {"stability": has_module("ttw_core.stability"), "simulation": has_simulation(), "logs": has_logs(),
            "fitting": has_fitting()}
