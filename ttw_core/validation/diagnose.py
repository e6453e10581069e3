"""Diagnose what a model is missing (the validation loop, step 3).

Every candidate - each applicable physical effect from the effects registry,
a recalibration of each named existing parameter, and, when asked for, a move
to a richer model (:mod:`.model_moves`) - is fitted together with
the torque pulses of all logs (:func:`~.jointfit.fit_logs`), and the candidates
are ranked by evidence.

Recalibration candidates
------------------------
By default the candidates are the parameters the vehicle declares uncertain
(``params.uncertainty``: name -> standard deviation, documented per preset in
:mod:`ttw_core.params.presets`), one candidate per parameter, in declaration
order; a vehicle that declares none falls back to ``DEFAULT_RECALIBRATION``
(steering damping, relaxation length, castor trail) with flat priors. A
declared parameter is fitted with its Gaussian prior ``N(x0, sd^2)``, ``x0``
its current value: the row ``w (x - x0)/sd`` is appended to the residual
vector (``w^2 = RSS_0 / N_eff,0`` of the baseline fit, :mod:`.jointfit`), so the
fitted value is the maximum a posteriori estimate.

Criterion
---------
BIC on noise-weighted residuals with an *effective* sample size:
``BIC = N_eff ln(RSS / N) + k ln(N_eff)``, where RSS is the weighted residual
sum of squares over all N samples, k the number of shared parameters a
candidate adds (the pulse parameters are common to all candidates and cancel),
and ``N_eff`` the effective number of independent samples, estimated once,
from the autocorrelation of the residuals of the best-fitting candidate
(:func:`~.residuals.effective_samples`), and used for every candidate so that
the scores are comparable. Residuals at 1 kHz are strongly correlated; with
``N`` in place of ``N_eff`` the criterion would reward fitting structure in the
noise.

With a prior, the candidate's criterion is the Laplace approximation of minus
twice its log marginal likelihood on the same scale:
``N_eff ln(RSS / N) + sum_j z_j^2 + sum_j ln(sd_j^2 / s_j^2)``, where
``z_j = (x_j - x0_j)/sd_j`` is the prior's misfit at the estimate and ``s_j`` the
posterior standard error (data and prior together). The last term, the Occam
factor, replaces BIC's ``ln N_eff`` for that parameter: a parameter the data pin
down to ``s_j << sd_j`` costs about ``2 ln(sd_j / s_j)``, one the data cannot
move (``s_j ~ sd_j``) costs nothing and cannot gain anything either. A parameter
without a prior (every effect parameter, and a named recalibration not
declared uncertain) keeps ``ln N_eff``. A candidate counts as evidence when it lowers BIC by more than
``EVIDENCE_THRESHOLD`` (10: "very strong" on Kass & Raftery's scale) *and*
lowers the error (NRMSE) by at least ``MIN_ERROR_REDUCTION`` relative.

Verdict
-------
* ``adequate``: no candidate is evidence, and the baseline error is within
  ``ADEQUATE_EXCESS`` of the noise floor (what a perfect model would leave);
* ``recalibrate``: the best candidate is a recalibration, or the best effect
  does not beat the best recalibration by the threshold (prefer the simpler
  explanation);
* ``add_effect``: the best candidate is an effect and it beats the best
  recalibration by the threshold;
* ``change_model``: the best candidate is a model move (:mod:`.model_moves`, e.g.
  the equivalent model to the 16-DOF multibody model) and it beats the best
  recalibration by the threshold;
* ``unexplained``: no candidate is evidence but the error stays well above the
  noise floor, or the best candidate leaves the residual far from the noise
  floor and not white; the explanation says what is left (dominant residual
  frequency and whether it decays).

Cheap screen
------------
Before the fits, each effect's default-strength pole shifts (weave and wobble
at every log speed) are compared with the measured shifts (Eq. 9 fit minus
model); the cosine of the two vectors is reported as ``screen_score``. It only
orders the work and informs the user; the ranking comes from the fits.
"""

from __future__ import annotations

from functools import partial
import math
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..io.logs import TrackLog
from ..models.base import Model
from .compare import Comparison, comparison_from_fit
from .jointfit import DEFAULT_CHANNELS, JointFitResult, fit_logs
from .parameters import FreeParameter, apply_values, declared_uncertainty, resolve
from .residuals import effective_samples

EVIDENCE_THRESHOLD = 10.0
#: Residual-evaluation budget of a candidate fitted through the nonlinear path (each
#: evaluation integrates every log with solve_ivp).
NONLINEAR_MAX_NFEV = 25
MIN_ERROR_REDUCTION = 0.05
ADEQUATE_EXCESS = 1.35
#: Recalibration candidates tried when the caller names none and the vehicle declares no uncertainty.
DEFAULT_RECALIBRATION = ("steer_damping_Nms_per_rad", "relaxation_length_m", "castor_trail_m")
#: The parameters a diagnosis fits for each effect: its strength (stiffness, damping, torque,
#: length), not its geometry, which the defaults describe and track tests cannot separate.
FIT_PARAMETERS: dict[str, tuple[str, ...]] = {
    "frame_torsional_compliance": ("stiffness_Nm_per_rad", "damping_Nms_per_rad"),
    "frame_lateral_compliance": ("stiffness_N_per_m", "damping_Ns_per_m"),
    "rider_lean": ("stiffness_Nm_per_rad", "damping_Nms_per_rad"),
    "rider_arms": ("stiffness_Nm_per_rad", "damping_Nms_per_rad"),
    "speed_dependent_steering_damping": ("slope_Nms_per_rad_per_mps",),
    # the regularisation width is an assumption about the friction law, not a numerical detail, once
    # the truth's law is not the candidate's: fitted (a fixed width leaves 3x the noise floor)
    "steering_coulomb_friction": ("friction_torque_Nm", "regularisation_rate_radps"),
    "tyre_relaxation_lag": ("front_relaxation_length_m", "rear_relaxation_length_m"),
    "tyre_carcass_compliance": ("front_compliance_m_per_N", "rear_compliance_m_per_N"),
}


@dataclass(frozen=True)
class Candidate:
    """One explanation tried by :func:`diagnose`."""

    kind: str                                   # 'effect', 'parameter' or 'model'
    name: str
    values: dict[str, float]
    standard_errors: dict[str, float]
    error_after: float                          # total NRMSE with the candidate fitted
    error_reduction: float                      # relative to the baseline
    bic: float
    delta_bic: float                            # vs the baseline (negative = better)
    max_abs_correlation: float
    fisher_condition: float
    identifiable: bool
    screen_score: float | None
    fit_seconds: float
    comparison: Comparison = field(repr=False, compare=False)
    #: name -> (prior mean, prior sd) of each fitted parameter with a declared prior (SI)
    priors: dict[str, tuple[float, float]] = field(default_factory=dict, repr=False, compare=False)
    #: a model move: the registry name of the new model and its full parameter set (JSON, the
    #: fitted values applied), which accepting the candidate makes the vehicle's
    model: str | None = None
    parameters: dict[str, Any] | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        def f(x):
            return None if x is None or not math.isfinite(float(x)) else float(x)
        return {
            "kind": self.kind, "name": self.name,
            "values": {k: f(v) for k, v in self.values.items()},
            "standard_errors": {k: f(v) for k, v in self.standard_errors.items()},
            "error_after": f(self.error_after), "error_reduction": f(self.error_reduction),
            "bic": f(self.bic), "criterion_difference": f(self.delta_bic),
            "identifiability": {"max_abs_correlation": f(self.max_abs_correlation),
                                "fisher_condition": f(self.fisher_condition), "identifiable": self.identifiable},
            "screen_score": f(self.screen_score), "fit_seconds": f(self.fit_seconds),
        } | ({"model": self.model, "parameters": self.parameters} if self.kind == "model" else {})


@dataclass(frozen=True)
class Diagnosis:
    """Result of :func:`diagnose` (``to_dict()`` for JSON)."""

    id: str
    verdict: str
    explanation: str
    baseline: Comparison = field(repr=False)
    candidates: tuple[Candidate, ...]
    criterion: str
    n_samples: int
    n_effective_samples: float
    seconds: float

    @property
    def best(self) -> Candidate | None:
        return self.candidates[0] if self.candidates else None

    def candidate(self, name: str) -> Candidate:
        for c in self.candidates:
            if c.name == name:
                return c
        raise KeyError(f"no candidate {name!r}; candidates: {[c.name for c in self.candidates]}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id, "verdict": self.verdict, "explanation": self.explanation,
            "criterion": self.criterion, "n_samples": self.n_samples,
            "n_effective_samples": float(self.n_effective_samples),
            "baseline_error": float(self.baseline.total_error), "noise_floor": float(self.baseline.noise_floor),
            "candidates": [c.to_dict() for c in self.candidates], "seconds": float(self.seconds),
        }


@dataclass(frozen=True)
class _Spec:
    kind: str
    name: str
    model: Model
    free: tuple[FreeParameter, ...]
    method: str


def candidate_specs(model: Model, *, effects: Sequence[str] | None = None,
                    recalibrate: Sequence[str] | None = None, models: Sequence[str] | None = ()) -> list[_Spec]:
    """The candidates for ``model``: applicable effects not yet enabled, recalibrations, and the
    model moves named in ``models`` (None: every move of :mod:`.model_moves` that applies)."""
    specs: list[_Spec] = []
    enabled = {e.name for e in model.effects}
    names = list(effects) if effects is not None else None
    if names is None or names:
        from ..effects import EFFECTS
        names = list(EFFECTS) if names is None else names
    for name in names:
        cls = EFFECTS[name]
        if name in enabled or model.name not in getattr(cls, "applies_to", (model.name,)):
            continue
        eff = cls()
        m = model.with_effects(tuple(model.effects) + (eff,))
        pnames = FIT_PARAMETERS.get(name) or tuple(p.name for p in cls.parameters)
        try:
            free = tuple(resolve(m, f"{name}.{p}") for p in pnames)
        except KeyError:
            continue
        method = "linear" if getattr(cls, "linear", True) else "nonlinear"
        specs.append(_Spec("effect", name, m, free, method))
    for pname in recalibration_names(model) if recalibrate is None else recalibrate:
        try:
            free = (resolve(model, pname),)
        except KeyError:
            continue
        specs.append(_Spec("parameter", pname, model, free, "linear"))
    if models is None or models:
        from .model_moves import applicable_moves
        for move in applicable_moves(model, models):
            m = move.build(model)
            specs.append(_Spec("model", move.name, m, tuple(resolve(m, p) for p in move.fit_parameters), "linear"))
    return specs


def recalibration_names(model: Model) -> tuple[str, ...]:
    """Default recalibration candidates: the declared-uncertain top-level fields, else DEFAULT_RECALIBRATION.

    Nested fields (``tyre_shape.*``) act in the nonlinear path only and are not tried.
    """
    declared = tuple(k for k in declared_uncertainty(model) if "." not in k)
    return declared or DEFAULT_RECALIBRATION


def _fit_candidate(spec: _Spec, *, logs: Sequence[TrackLog], channels: Sequence[str], max_nfev: int,
                   base_fit: JointFitResult) -> tuple[JointFitResult, float] | None:
    """One candidate's joint fit and its wall time [s], or None when the fit is impossible."""
    t0 = time.perf_counter()
    try:
        fit = fit_logs(spec.model, logs, free=spec.free, channels=channels,
                       max_nfev=max_nfev if spec.method == "linear" else NONLINEAR_MAX_NFEV,
                       method=spec.method, start=base_fit)
    except (ValueError, np.linalg.LinAlgError):
        return None
    return fit, time.perf_counter() - t0


def diagnose(model: Model, logs: Sequence[TrackLog], *, effects: Sequence[str] | None = None,
             recalibrate: Sequence[str] | None = None, models: Sequence[str] | None = (),
             channels: Sequence[str] = DEFAULT_CHANNELS, progress: Callable[[float, str], None] | None = None,
             max_nfev: int = 40, map_fn: Callable[[Callable, list], list] | None = None) -> Diagnosis:
    """Try every candidate explanation and rank them; see the module docstring.

    Parameters
    ----------
    model : the vehicle's current model (with its enabled effects).
    logs : track-test logs (SI).
    effects : effect names to try (default: every applicable registered effect).
    recalibrate : existing parameters to try refitting, one candidate each
        (default: the parameters the vehicle declares uncertain, else steering
        damping, relaxation length, castor trail). Declared ones keep their prior.
    models : model moves to try (:mod:`.model_moves`, e.g. ``["ttw_multibody"]``; None: every
        move that applies to ``model``; default none: a move replaces the whole model and is
        tried when asked for). A move fits its ``fit_parameters`` (the steering damping).
    channels : channels compared.
    progress : called with (fraction done, message).
    max_nfev : residual-evaluation budget per candidate fit.
    map_fn : ``map_fn(fn, items) -> list`` to fit the candidates elsewhere (e.g. over the
        workers of a cluster), in order; default: one after the other here, with progress reports.
    """
    t_start = time.perf_counter()
    report = progress or (lambda frac, msg: None)
    report(0.0, "baseline")
    base_fit = fit_logs(model, logs, channels=channels, max_nfev=max_nfev)
    baseline = comparison_from_fit(base_fit, logs, channels, fit_modes=True)
    specs = candidate_specs(model, effects=effects, recalibrate=recalibrate, models=models)
    screen = _screen(model, baseline, specs)
    order = sorted(range(len(specs)), key=lambda i: -(screen[i] if screen[i] is not None else -2))
    fit_one = partial(_fit_candidate, logs=logs, channels=channels, max_nfev=max_nfev, base_fit=base_fit)
    if map_fn is not None:
        report(0.05, f"fitting {len(specs)} candidates")
        outs = map_fn(fit_one, [specs[i] for i in order])
    else:
        outs = []
        for j, i in enumerate(order):
            report(0.05 + 0.9 * j / max(len(specs), 1), f"fitting {specs[i].kind} {specs[i].name}")
            outs.append(fit_one(specs[i]))
    fits: list[tuple[_Spec, JointFitResult, float, float | None]] = [
        (specs[i], out[0], out[1], screen[i]) for i, out in zip(order, outs) if out is not None]
    report(0.95, "ranking")
    best_rss = min([base_fit.rss] + [f.rss for _, f, _, _ in fits])
    best_fit = base_fit if best_rss == base_fit.rss else next(f for _, f, _, _ in fits if f.rss == best_rss)
    n = base_fit.n_samples
    n_eff = effective_samples([r for block in best_fit.residuals for r in block])

    def bic(rss: float, free: Sequence[FreeParameter] = (), fit: JointFitResult | None = None) -> float:
        return criterion(rss, n, n_eff, free, {} if fit is None else fit.prior_z, {} if fit is None else fit.se)

    bic0 = bic(base_fit.rss)
    cands = []
    for spec, fit, secs, score in fits:
        cmp_ = comparison_from_fit(fit, logs, channels, fit_modes=False)
        k = len(spec.free)
        b = bic(fit.rss, spec.free, fit)
        corr = fit.correlation
        max_corr = float(np.max(np.abs(corr - np.eye(k)))) if k > 1 else 0.0
        rel_se = [fit.se[p] / abs(fit.values[p]) if fit.values[p] else math.inf for p in fit.names]
        identifiable = bool(max_corr < 0.95 and all(r < 0.5 for r in rel_se) and fit.fisher_condition < 1e10)
        moved = {}
        if spec.kind == "model":
            moved = {"model": spec.model.name,
                     "parameters": apply_values(spec.model, fit.values).params.model_dump(mode="json")}
        cands.append(Candidate(spec.kind, spec.name, dict(fit.values), dict(fit.se), cmp_.total_error,
                               1.0 - cmp_.total_error / baseline.total_error, b, b - bic0, max_corr,
                               fit.fisher_condition, identifiable, score, secs, cmp_,
                               {p.name: (p.prior_mean, p.prior_sd) for p in spec.free if p.has_prior}, **moved))
    cands.sort(key=lambda c: c.delta_bic)
    verdict, explanation = _verdict(baseline, cands)
    report(1.0, "done")
    return Diagnosis(uuid.uuid4().hex, verdict, explanation, baseline, tuple(cands),
                     "BIC with effective sample size from the residual autocorrelation (Geyer); "
                     "declared-uncertain parameters with their Gaussian prior (Laplace: z^2 + ln(sd^2/s^2))", n, n_eff,
                     time.perf_counter() - t_start)


def criterion(rss: float, n: int, n_eff: float, free: Sequence[FreeParameter] = (),
              prior_z: dict[str, float] | None = None, se: dict[str, float] | None = None) -> float:
    """The ranking criterion of a candidate (module docstring).

    ``N_eff ln(RSS/N)`` plus, per free parameter, ``ln N_eff`` without a prior, or
    ``z^2 + ln(sd^2 / s^2)`` (floored at 0) with one, ``z`` from ``prior_z`` and the
    posterior standard error ``s`` from ``se`` (``ln N_eff`` if ``s`` is unknown).

    >>> from ttw_core.validation.parameters import FreeParameter
    >>> p = FreeParameter("h_m", "parameter", 0.6, 0.4, 0.8, False, "m", 0.587, 0.02)
    >>> round(criterion(100.0, 1000, 100.0, [p], {"h_m": 2.0}, {"h_m": 0.002}) - criterion(100.0, 1000, 100.0), 3)
    8.605
    """
    prior_z, se = prior_z or {}, se or {}
    out = n_eff * math.log(rss / n)
    for p in free:
        if p.has_prior:
            z = prior_z.get(p.name, 0.0)
            s_post = se.get(p.name, math.nan)
            occam = (math.log(p.prior_sd ** 2 / s_post ** 2) if math.isfinite(s_post) and s_post > 0
                     else math.log(n_eff))
            out += z * z + max(occam, 0.0)
        else:
            out += math.log(n_eff)
    return out


def _is_evidence(c: Candidate) -> bool:
    return c.delta_bic < -EVIDENCE_THRESHOLD and c.error_reduction > MIN_ERROR_REDUCTION


def _fmt_values(c: Candidate, *, bare: bool = False) -> str:
    """``name = value +- se`` per fitted value; ``bare``: a single value named like the candidate
    without its name again (``Recalibrate h_m to 0.61 +- 0.01``, not ``h_m to h_m = ...``)."""
    one_named = bare and list(c.values) == [c.name]

    def one(k: str, v: float) -> str:
        text = (f"{v:.4g}" if one_named else f"{k} = {v:.4g}") + f" +- {c.standard_errors.get(k, float('nan')):.2g}"
        if k in c.priors:
            mean, sd = c.priors[k]
            text += f" (prior {mean:.4g} +- {sd:.2g}, {(v - mean) / sd:+.1f} sd)"
        return text
    return ", ".join(one(k, v) for k, v in c.values.items())


def _left_over(cmp_: Comparison) -> str:
    """What structure a residual still has: dominant frequency, and whether it decays."""
    best = None
    for lc in cmp_.logs:
        for ch, peaks in lc.spectrum_peaks.items():
            if peaks and (best is None or peaks[0].power_fraction > best[0].power_fraction):
                best = (peaks[0], lc, ch)
    if best is None:
        return "no dominant frequency in the residual"
    peak, lc, ch = best
    y = lc.measured[ch] - lc.simulated[ch]
    t = lc.time_s
    free = t >= lc.free_decay_start_s
    r = y[free]
    half = r.size // 2
    decays = half > 10 and np.std(r[half:]) < 0.5 * np.std(r[:half])
    kind = "decaying like a free response" if decays else "not decaying like a free response - external excitation or an unmodelled mode"
    return f"a persistent oscillation at {peak.frequency_hz:.1f} Hz in {ch} ({peak.power_fraction:.0%} of the residual power), {kind}"


def _verdict(baseline: Comparison, cands: Sequence[Candidate]) -> tuple[str, str]:
    excess = baseline.total_error / max(baseline.noise_floor, 1e-12)
    evid = [c for c in cands if _is_evidence(c)]
    if not evid:
        if excess <= ADEQUATE_EXCESS:
            return "adequate", (f"The model explains the logs to within noise: error {baseline.total_error:.3f} "
                                f"against a noise floor of {baseline.noise_floor:.3f}, and no candidate lowers the "
                                f"criterion by more than {EVIDENCE_THRESHOLD:g}. Nothing to add.")
        return "unexplained", (f"No candidate removes the structure in the residual (error {baseline.total_error:.3f}, "
                               f"noise floor {baseline.noise_floor:.3f}). What is left: {_left_over(baseline)}.")
    best = evid[0]
    best_param = next((c for c in evid if c.kind == "parameter"), None)
    best_effect = next((c for c in evid if c.kind == "effect"), None)
    after_excess = best.error_after / max(baseline.noise_floor, 1e-12)
    if best.kind == "model" and (best_param is None or best.delta_bic < best_param.delta_bic - EVIDENCE_THRESHOLD):
        verdict = "change_model"
        text = (f"Move to the model {best.name} ({_fmt_values(best)}): error {baseline.total_error:.3f} -> "
                f"{best.error_after:.3f} (noise floor {baseline.noise_floor:.3f}), criterion {best.delta_bic:+.1f}.")
        if best_effect is not None:
            text += f" The best effect of the present model ({best_effect.name}) reaches {best_effect.delta_bic:+.1f}."
        if best_param is not None:
            text += f" The best recalibration ({best_param.name}) reaches only {best_param.delta_bic:+.1f}."
    elif best.kind == "effect" and (best_param is None or best.delta_bic < best_param.delta_bic - EVIDENCE_THRESHOLD):
        verdict = "add_effect"
        text = (f"Add the effect {best.name} ({_fmt_values(best)}): error {baseline.total_error:.3f} -> "
                f"{best.error_after:.3f} (noise floor {baseline.noise_floor:.3f}), criterion {best.delta_bic:+.1f}.")
        if best_param is not None:
            text += f" The best recalibration ({best_param.name}) reaches only {best_param.delta_bic:+.1f}."
    else:
        chosen = best_param if best_param is not None else best
        verdict = "recalibrate"
        target = (f"to {_fmt_values(chosen, bare=True)}" if list(chosen.values) == [chosen.name]
                  else f"({_fmt_values(chosen)})")
        text = (f"Recalibrate {chosen.name} {target}: error {baseline.total_error:.3f} -> "
                f"{chosen.error_after:.3f} (noise floor {baseline.noise_floor:.3f}), criterion {chosen.delta_bic:+.1f}.")
        if best_effect is not None:
            text += f" No effect does clearly better (best: {best_effect.name}, {best_effect.delta_bic:+.1f})."
    if after_excess > 2.0:
        text += f" Even so the residual stays {after_excess:.1f}x the noise floor: {_left_over(best.comparison)}."
        if after_excess > 3.0:
            return "unexplained", ("The best candidate, " + best.name + ", helps but leaves most of the error: "
                                   + text)
    if not best.identifiable:
        text += " Its parameters are poorly identifiable from these logs (see the correlations)."
    return verdict, text


def _screen(model: Model, baseline: Comparison, specs: Sequence[_Spec]) -> list[float | None]:
    """Cosine between each candidate's default pole shifts and the measured ones."""
    from ..stability import eigen_sweep

    speeds, measured = [], []
    for lc in baseline.logs:
        for mc in lc.modes:
            speeds.append((lc.speed_mps, mc.label))
            measured.append(mc.measured_frequency_hz - mc.model_frequency_hz)
            measured.append(mc.measured_real_part_per_s - mc.model_real_part_per_s)
    if not measured:
        return [None] * len(specs)
    meas = np.array(measured)
    if np.linalg.norm(meas) == 0:
        return [None] * len(specs)
    uniq = sorted({v for v, _ in speeds})

    def poles(m: Model):
        try:
            sw = eigen_sweep(m, uniq, critical_speeds=False)
        except ValueError:
            return None
        out = []
        for v, lab in speeds:
            k = uniq.index(v)
            try:
                mode = sw.mode(lab)
            except KeyError:
                return None
            out += [mode.frequency_hz[k], mode.real_part_per_s[k]]
        return np.array(out)

    p0 = poles(model)
    scores: list[float | None] = []
    for spec in specs:
        p1 = poles(spec.model) if p0 is not None else None
        if p1 is None:
            scores.append(None)
            continue
        d = p1 - p0
        nd = np.linalg.norm(d)
        scores.append(float(d @ meas / (nd * np.linalg.norm(meas))) if nd > 0 else 0.0)
    return scores
