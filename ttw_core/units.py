"""Unit conversions used at the edges (files, UI, HTTP). SI inside."""

from __future__ import annotations

import numpy as np

KMH_PER_MPS = 3.6
STANDARD_GRAVITY_MPS2 = 9.81


def kmh_to_mps(speed_kmh):
    """km/h -> m/s (scalars or arrays)."""
    return np.asarray(speed_kmh, dtype=float) / KMH_PER_MPS if np.ndim(speed_kmh) else float(speed_kmh) / KMH_PER_MPS


def mps_to_kmh(speed_mps):
    """m/s -> km/h (scalars or arrays)."""
    return np.asarray(speed_mps, dtype=float) * KMH_PER_MPS if np.ndim(speed_mps) else float(speed_mps) * KMH_PER_MPS
