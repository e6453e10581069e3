"""The table of computations: task kind -> the function that computes it.

One explicit table, read top to bottom: a new computation is written in its service module
and listed here. Nothing registers itself on import, and nothing looks a computation up by
module name. The result store (:mod:`.results`) and the jobs run tasks through this table;
the computation modules import only :mod:`.tasks`, never this module.
"""

from __future__ import annotations

from .analyses import compute_decay_rate, compute_mode_shapes, compute_root_locus
from .design_advice import compute_design_advice
from .logs import compute_log_fit
from .parameter_studies import compute_parameter_study
from .simulations import compute_steer_impulse
from .tasks import Computation, Task, TaskContext
from .validation import compute_comparison, compute_diagnosis

#: kind -> computation returning the response schema instance. A plain dict, so that tests may
#: add a kind of their own with ``monkeypatch.setitem``.
COMPUTATIONS: dict[str, Computation] = {
    "root-locus": compute_root_locus,
    "decay-rate": compute_decay_rate,
    "mode-shapes": compute_mode_shapes,
    "steer-impulse": compute_steer_impulse,
    "log-fit": compute_log_fit,
    "comparison": compute_comparison,
    "diagnosis": compute_diagnosis,
    "parameter-study": compute_parameter_study,
    "design-advice": compute_design_advice,
}


def run_task(task: Task, ctx: TaskContext | None = None):
    """Compute a task without any storage (a KeyError naming the known kinds for an unknown one)."""
    try:
        fn = COMPUTATIONS[task.kind]
    except KeyError:
        raise KeyError(f"unknown computation {task.kind!r}; known: {sorted(COMPUTATIONS)}") from None
    return fn(task, ctx or TaskContext())
