"""Parameter studies: grids over named parameters x speed, uncertainty propagation with
sensitivity indices, and a design advisor (Amati 2011 Sect. 5 and conclusion 4).

Pure numpy/scipy; every unit of work (a chunk of grid points or samples) is a plain
picklable function so an engine can spread it (``map_chunks``).
"""

from __future__ import annotations

from .advisor import Advice, DesignVariable, ModeMargin, Target, advise
from .grid import GridStudy, PointSummary, evaluate_grid_chunk, grid_study, serial_map
from .modal import Crossing, ModeCurves, batched_curves, stable_bands, tracked_curves
from .parameters import Distribution, FieldBounds, GridAxis, declared_distributions, resolve_field
from .uncertainty import OutputSpec, OutputSummary, UncertaintyStudy, evaluate_sample_chunk, uncertainty_study

__all__ = ["Advice", "DesignVariable", "ModeMargin", "Target", "advise", "GridStudy", "PointSummary",
           "evaluate_grid_chunk", "grid_study", "serial_map", "Crossing", "ModeCurves", "batched_curves",
           "stable_bands", "tracked_curves", "Distribution", "FieldBounds", "GridAxis", "declared_distributions",
           "resolve_field", "OutputSpec", "OutputSummary", "UncertaintyStudy", "evaluate_sample_chunk",
           "uncertainty_study"]
