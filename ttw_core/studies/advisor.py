"""Design advisor: the smallest weighted change of chosen parameters that keeps chosen
modes damped over a speed band (Amati 2011 conclusion 4: castor trail and steering
damping against weave and wobble).

Problem
-------
Variables ``x_i`` (fields of the vehicle's parameter class, each with a range
``[low_i, high_i]`` inside the field's bounds and a cost per unit change ``w_i``, per SI
unit), nominal values ``x0_i``::

    minimise    sum_i (w_i (x_i - x0_i))^2
    subject to  low_i <= x_i <= high_i
                c_{m,k}(x) >= 0   for every target mode m and grid speed v_k

with the margin ``c = -(sigma_m(v_k) + sigma_min)`` for a decay-rate target
(``sigma <= -sigma_min``) or ``c = zeta_m(v_k) - zeta_min`` for a damping-ratio target,
``sigma_m`` being the mode's largest real part from a tracked sweep
(:func:`ttw_core.stability.eigen_sweep`, labels from the model). The reported cost is
the weighted Euclidean norm ``sqrt(sum (w_i dx_i)^2)``.

Method
------
SLSQP (scipy.optimize.minimize): a smooth quadratic objective, box bounds and many
smooth inequality constraints suit sequential quadratic programming, and the
constraint is given per grid speed, so the non-smooth maximum over the band is never
differentiated. Constraint Jacobians by forward differences in the scaled variables
(``(x - low)/(high - low)``, step 1e-4). The margins are not convex in the parameters
(a steering damper damps the wobble and undamps the weave), so SLSQP runs from several
starts: the nominal point (clipped into the box) and Latin-hypercube points of the box.
The best feasible result is re-checked on a grid four times finer. When no start ends
feasible, the same SLSQP maximises the worst margin ``t`` (variables ``x, t``,
constraints ``c >= t``) to say how close the ranges allow.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.optimize
import scipy.stats.qmc

from ..models.base import Model
from ..stability import eigen_sweep
from .grid import build_point_model, check_labels
from .modal import sweep_curves
from .parameters import check_unique_names, nominal_value, resolve_field

#: Margin returned for a point that cannot be evaluated (invalid set, label missing).
INVALID_MARGIN = -1e3
FD_STEP = 1e-4
FEASIBLE_TOL = 1e-6
#: Least time between two progress reports from inside a start [s].
PROGRESS_INTERVAL_S = 0.5


@dataclass(frozen=True)
class DesignVariable:
    """A parameter the designer may change: field name, range [SI] and cost per SI unit of change."""

    name: str
    low: float
    high: float
    cost_per_unit: float = 1.0


@dataclass(frozen=True)
class Target:
    """Modes that must be damped over ``speeds_mps`` [m/s].

    Exactly one of ``min_decay_rate_per_s`` (sigma_min [1/s]: every root's real part
    ``<= -sigma_min``) or ``min_damping_ratio`` (zeta_min [1]) is given.
    """

    modes: tuple[str, ...]
    speeds_mps: tuple[float, ...]
    min_decay_rate_per_s: float | None = None
    min_damping_ratio: float | None = None


@dataclass(frozen=True)
class ModeMargin:
    """Worst values of one target mode over the band: largest real part [1/s] and where
    [m/s], smallest damping ratio and where, and the margin to the target (>= 0 met)."""

    label: str
    max_real_part_per_s: float
    at_speed_mps: float
    min_damping_ratio: float
    min_damping_at_speed_mps: float
    margin: float


@dataclass(frozen=True)
class Advice:
    """Result of :func:`advise`.

    ``feasible``: the target is met at ``values`` (checked on a grid four times finer);
    ``values`` / ``changes``: the advised parameter values and their changes from the
    nominal [SI]; ``cost``: weighted Euclidean norm of the change; ``worst_margin``: the
    smallest margin over modes and speeds (>= 0 when met; when infeasible, the best the
    ranges allow); ``margins`` / ``nominal_margins``: per mode, at the advice and at the
    nominal vehicle; ``message``: one sentence for the designer.
    """

    feasible: bool
    values: dict[str, float]
    nominal: dict[str, float]
    changes: dict[str, float]
    cost: float
    worst_margin: float
    margins: tuple[ModeMargin, ...]
    nominal_margins: tuple[ModeMargin, ...]
    method: str
    n_starts: int
    n_evaluations: int
    message: str


class _Problem:
    def __init__(self, model: Model, variables: Sequence[DesignVariable], target: Target, v: np.ndarray):
        self.model, self.vars, self.target, self.v = model, tuple(variables), target, v
        self.names = [x.name for x in self.vars]
        self.lo = np.array([x.low for x in self.vars], float)
        self.hi = np.array([x.high for x in self.vars], float)
        self.w = np.array([x.cost_per_unit for x in self.vars], float)
        self.x0 = np.array([nominal_value(model.params, n) for n in self.names])
        self.evaluations = 0
        self._cache: dict[bytes, np.ndarray] = {}
        #: ``tick()`` after each sweep: reports progress (and lets a job be cancelled) at most every
        #: PROGRESS_INTERVAL_S, so a long start is interruptible.
        self.tick: Callable[[], None] = lambda: None

    def x_of(self, z: np.ndarray) -> np.ndarray:
        return self.lo + np.clip(z, 0.0, 1.0) * (self.hi - self.lo)

    def curves(self, x: np.ndarray, v: np.ndarray | None = None):
        v = self.v if v is None else v
        m, err = build_point_model(self.model, self.names, x, v)
        if m is None:
            return None
        self.evaluations += 1
        out = sweep_curves(eigen_sweep(m, v, critical_speeds=False), self.target.modes)
        self.tick()
        return out

    def margins_of(self, sig: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        t = self.target
        c = -(sig + t.min_decay_rate_per_s) if t.min_decay_rate_per_s is not None else zeta - t.min_damping_ratio
        return np.where(np.isfinite(c), c, INVALID_MARGIN)

    def margins(self, x: np.ndarray) -> np.ndarray:
        key = np.asarray(x, float).tobytes()
        if key not in self._cache:
            cur = self.curves(x)
            self._cache[key] = (np.full(len(self.target.modes) * self.v.size, INVALID_MARGIN) if cur is None
                                else self.margins_of(cur[0], cur[1]).ravel())
        return self._cache[key]

    def jac(self, z: np.ndarray) -> np.ndarray:
        c0 = self.margins(self.x_of(z))
        cols = []
        for i in range(z.size):
            dz = np.zeros_like(z)
            h = FD_STEP if z[i] + FD_STEP <= 1.0 else -FD_STEP
            dz[i] = h
            cols.append((self.margins(self.x_of(z + dz)) - c0) / h)
        return np.column_stack(cols)

    def cost(self, x: np.ndarray) -> float:
        return float(np.sqrt(np.sum((self.w * (x - self.x0)) ** 2)))

    def mode_margins(self, x: np.ndarray, v: np.ndarray) -> tuple[ModeMargin, ...]:
        cur = self.curves(x, v)
        out = []
        for i, lab in enumerate(self.target.modes):
            if cur is None or not np.all(np.isfinite(cur[0][i])):
                out.append(ModeMargin(lab, float("nan"), float("nan"), float("nan"), float("nan"), INVALID_MARGIN))
                continue
            sig, zeta = cur[0][i], cur[1][i]
            k, kz = int(np.argmax(sig)), int(np.nanargmin(zeta))
            out.append(ModeMargin(lab, float(sig[k]), float(v[k]), float(zeta[kz]), float(v[kz]),
                                  float(np.min(self.margins_of(sig, zeta)))))
        return tuple(out)


def _check(model: Model, variables: Sequence[DesignVariable], target: Target) -> np.ndarray:
    check_unique_names(variables, "variables", "give at least one parameter the designer may change")
    for x in variables:
        b = resolve_field(type(model.params), x.name)
        if not x.high > x.low:
            raise ValueError(f"{x.name}: high ({x.high}) must be greater than low ({x.low})")
        b.check(x.low, "low")
        b.check(x.high, "high")
        if not (np.isfinite(x.cost_per_unit) and x.cost_per_unit > 0):
            raise ValueError(f"{x.name}: cost_per_unit must be a finite number > 0, got {x.cost_per_unit}")
    if (target.min_decay_rate_per_s is None) == (target.min_damping_ratio is None):
        raise ValueError("target: give exactly one of min_decay_rate_per_s or min_damping_ratio")
    if target.min_damping_ratio is not None and not (-1.0 < target.min_damping_ratio < 1.0):
        raise ValueError(f"min_damping_ratio: must lie in (-1, 1), got {target.min_damping_ratio}")
    v = model.check_speeds(target.speeds_mps)
    if v.size < 2 or np.any(np.diff(v) <= 0):
        raise ValueError("speeds_mps: at least 2 strictly increasing speeds are needed")
    check_labels(model, v, target.modes)
    return v


def advise(model: Model, variables: Sequence[DesignVariable], target: Target, *, n_starts: int = 6,
           seed: int | None = 0, maxiter: int = 60,
           progress: Callable[[float], None] | None = None) -> Advice:
    """The smallest weighted change of ``variables`` that meets ``target`` (see module docstring).

    Raises
    ------
    ValueError naming the variable, mode or target field that is wrong.
    """
    v = _check(model, variables, target)
    P = _Problem(model, variables, target, v)
    done = [0.0]                       # fraction of the starts finished
    if progress is not None:
        last = [time.monotonic()]

        def tick() -> None:
            now = time.monotonic()
            if now - last[0] >= PROGRESS_INTERVAL_S:
                last[0] = now
                progress(done[0])
        P.tick = tick
    d = len(P.vars)
    fine = np.linspace(v[0], v[-1], 4 * (v.size - 1) + 1)
    nominal_margins = P.mode_margins(P.x0, fine)
    z0 = np.clip((P.x0 - P.lo) / (P.hi - P.lo), 0.0, 1.0)
    starts = [z0]
    if n_starts > 1:
        starts.extend(scipy.stats.qmc.LatinHypercube(d, seed=seed).random(n_starts - 1))
    scale = np.maximum(P.w * (P.hi - P.lo), 1e-300)
    zn = (P.x0 - P.lo) / (P.hi - P.lo)

    def objective(z):
        r = scale * (z - zn)
        return float(np.sum(r ** 2) / np.sum(scale ** 2)), 2 * scale * r / np.sum(scale ** 2)

    method = ("SLSQP (scipy.optimize.minimize) on the scaled variables, one margin constraint per mode and grid "
              f"speed, forward-difference Jacobians, {len(starts)} starts (nominal + Latin hypercube); the answer "
              "re-checked on a 4x finer speed grid")
    in_box = bool(np.all((P.x0 >= P.lo) & (P.x0 <= P.hi)))
    if in_box and min(m.margin for m in nominal_margins) >= 0:
        margins = nominal_margins
        return Advice(True, dict(zip(P.names, P.x0.tolist())), dict(zip(P.names, P.x0.tolist())),
                      {n: 0.0 for n in P.names}, 0.0, min(m.margin for m in margins), margins, nominal_margins,
                      method, 0, P.evaluations, "the nominal vehicle already meets the target: no change needed")
    best = None
    for i, z_start in enumerate(starts):
        res = scipy.optimize.minimize(
            objective, z_start, jac=True, method="SLSQP", bounds=[(0.0, 1.0)] * d,
            constraints=[{"type": "ineq", "fun": lambda z: P.margins(P.x_of(z)), "jac": P.jac}],
            options={"maxiter": maxiter, "ftol": 1e-10})
        z = np.clip(res.x, 0.0, 1.0)
        worst = float(np.min(P.margins(P.x_of(z))))
        cost = P.cost(P.x_of(z))
        if worst >= -FEASIBLE_TOL and (best is None or cost < best[1]):
            best = (z, cost)
        done[0] = 0.8 * (i + 1) / len(starts)
        if progress is not None:
            progress(done[0])
    if best is not None:
        x = P.x_of(best[0])
        margins = P.mode_margins(x, fine)
        worst = min(m.margin for m in margins)
        feasible = worst >= -1e-3 * (abs(target.min_decay_rate_per_s or target.min_damping_ratio or 1.0))
        msg = (f"change {_describe(P, x)}: cost {P.cost(x):.4g}; worst margin {worst:.3g} on the fine grid"
               if feasible else f"the coarse-grid optimum {_describe(P, x)} misses the target between grid "
                                f"speeds (worst margin {worst:.3g}); refine speeds_mps")
        return Advice(feasible, dict(zip(P.names, x.tolist())), dict(zip(P.names, P.x0.tolist())),
                      dict(zip(P.names, (x - P.x0).tolist())), P.cost(x), worst, margins, nominal_margins,
                      method, len(starts), P.evaluations, msg)
    # Infeasible everywhere tried: how close can the ranges come? maximise t s.t. c(x) >= t.
    best_t = None
    for z_start in starts:
        t0 = float(np.min(P.margins(P.x_of(z_start))))
        res = scipy.optimize.minimize(
            lambda y: (-y[-1], np.r_[np.zeros(d), -1.0]), np.r_[z_start, t0], jac=True, method="SLSQP",
            bounds=[(0.0, 1.0)] * d + [(None, None)],
            constraints=[{"type": "ineq", "fun": lambda y: P.margins(P.x_of(y[:d])) - y[-1],
                          "jac": lambda y: np.column_stack([P.jac(y[:d]), -np.ones(len(target.modes) * v.size)])}],
            options={"maxiter": maxiter, "ftol": 1e-10})
        z = np.clip(res.x[:d], 0.0, 1.0)
        worst = float(np.min(P.margins(P.x_of(z))))
        if best_t is None or worst > best_t[1]:
            best_t = (z, worst)
    if progress is not None:
        progress(1.0)
    x = P.x_of(best_t[0])
    margins = P.mode_margins(x, fine)
    worst = min(m.margin for m in margins)
    msg = (f"no change within the ranges meets the target; the closest is {_describe(P, x)} with worst margin "
           f"{worst:.3g} ({'1/s' if target.min_decay_rate_per_s is not None else 'damping ratio'} short)")
    return Advice(False, dict(zip(P.names, x.tolist())), dict(zip(P.names, P.x0.tolist())),
                  dict(zip(P.names, (x - P.x0).tolist())), P.cost(x), worst, margins, nominal_margins,
                  method, len(starts), P.evaluations, msg)


def _describe(P: _Problem, x: np.ndarray) -> str:
    return ", ".join(f"{n} {a:.6g} -> {b:.6g}" for n, a, b in zip(P.names, P.x0, x))
