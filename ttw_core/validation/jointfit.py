"""Joint least squares over several track-test logs: the unmeasured torque
pulses and, optionally, model parameters shared by every log.

For each log the hit on the handlebar is a half-sine pulse (peak, start,
duration; the paper identified the peak by a best fit to the first steer peak,
Sect. 4). The peak and a per-channel offset enter the simulated channels
linearly and are eliminated by variable projection (linear least squares
inside every residual evaluation); start and duration of every pulse and the
shared parameters are found by ``scipy.optimize.least_squares`` (trust region
reflective, bounded, finite-difference Jacobian with the block sparsity of the
problem: a pulse's start only moves its own log's residuals).

Residuals are weighted by each channel's noise level (robust second-difference
estimate on the log), so that a perfect model leaves unit-variance residuals.

Priors. A shared parameter with a Gaussian prior ``N(x0, sd^2)`` (a
declared-uncertain parameter, :mod:`.parameters`) adds one row
``w (x - x0) / sd`` to the residual vector, so the fit minimises
``RSS_data + w^2 sum_j ((x_j - x0_j) / sd_j)^2``. The weight is
``w^2 = RSS_0 / N_eff,0`` of the fit given as ``start`` (the baseline): the
residual variance per *effective* sample, so that dividing the objective by
``w^2`` gives ``N_eff RSS_data / RSS_0 + sum z^2``, i.e. minus twice the log
posterior with the coloured data counted by their effective sample size.
Without ``start`` the data are taken as white and unit-variance (``w = 1``).
The reported ``rss`` is the data part only; ``prior_z`` holds the z-scores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.optimize
import scipy.sparse

from ..fitting.window import detect_impulse
from ..io.logs import TrackLog
from ..models.base import Model
from ..simulation import HalfSinePulse, simulate
from .parameters import FreeParameter, apply_values
from .residuals import effective_samples

#: Channels compared by default (the paper's two measured signals).
DEFAULT_CHANNELS = ("steer_angle", "tilt_lever_angle")
#: The fit window starts this long before the detected impulse [s].
LEAD_S = 0.15
#: Bounds of the pulse duration [s] (a hand hit on the bars).
DURATION_BOUNDS_S = (0.005, 0.4)
#: Pulse starts (relative to the detected impulse) and durations of the seeding grid [s].
SEED_STARTS_S = tuple(np.round(np.arange(-0.05, 0.3001, 0.025), 3))
SEED_DURATIONS_S = (0.03, 0.05, 0.08)


def quantisation_step(y: np.ndarray) -> float:
    """The ADC step of a quantised record (0 when the record is not quantised)."""
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    u = np.unique(y)
    if u.size < 3 or u.size > y.size // 4:
        return 0.0
    d = np.diff(u)
    q = float(np.min(d[d > 0])) if np.any(d > 0) else 0.0
    # the levels of a quantised record are (nearly) integer multiples of q
    return q if np.allclose(np.round(d / q), d / q, atol=0.05) else 0.0


def noise_sigma(y: np.ndarray) -> float:
    """White-noise level of a record [its unit].

    Robust second-difference estimate (MAD of the second differences / sqrt(6)),
    and never below the quantisation noise ``q / sqrt(12)`` of a quantised
    record (with noise below one ADC step the second differences are mostly
    zero and the MAD alone would claim a perfect sensor). Floor 1e-12.
    """
    y = np.asarray(y, float)
    d2 = np.diff(y, 2)
    if d2.size < 4:
        return 1e-12
    mad = 1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0)
    rms = float(np.sqrt(np.mean(d2 ** 2)) / math.sqrt(6.0))
    q = quantisation_step(y)
    est = max(mad, q / math.sqrt(12.0), min(rms, q) if q > 0 else 0.0)
    return float(max(est, 1e-12))


#: Samples of quiet pre-trigger needed to measure the noise there directly.
MIN_QUIET_SAMPLES = 100


def channel_noise(y: np.ndarray, t: np.ndarray, impulse_s: float) -> float:
    """Noise level of a channel [its unit].

    Measured directly on the quiet pre-trigger (the standard deviation about a
    straight line of the samples more than 50 ms before the impulse) when there
    are at least ``MIN_QUIET_SAMPLES`` of them; otherwise :func:`noise_sigma`
    (second differences of the whole record). Either way never below the
    quantisation noise of a quantised record.
    """
    y = np.asarray(y, float)
    quiet = np.flatnonzero(t < impulse_s - 0.05)
    q = quantisation_step(y)
    if quiet.size >= MIN_QUIET_SAMPLES:
        seg = y[quiet]
        tt = t[quiet] - t[quiet].mean()
        coef = np.polyfit(tt, seg, 1)
        sd = float(np.std(seg - np.polyval(coef, tt), ddof=2))
        return float(max(sd, q / math.sqrt(12.0), 1e-12))
    return noise_sigma(y)


@dataclass
class _LogData:
    log: TrackLog
    channels: tuple[str, ...]
    model_outputs: tuple[str, ...]
    i0: int                     # first sample of the fit window
    t: np.ndarray               # window times [s]
    y: np.ndarray               # (C, n) measured
    sigma: np.ndarray           # (C,) noise levels
    start_guess: float
    t_first: float
    rate: float
    peak_guess: float = 20.0
    duration_guess: float = 0.05


@dataclass(frozen=True)
class PulseEstimate:
    """The fitted steering-torque pulse of one log (half sine)."""

    peak_Nm: float
    peak_Nm_se: float
    start_s: float
    start_s_se: float
    duration_s: float
    duration_s_se: float

    def to_dict(self) -> dict:
        return {k: float(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class JointFitResult:
    """Outcome of :func:`fit_logs`.

    ``values``/``se`` are the shared parameters (SI); ``correlation`` their
    correlation matrix (order of ``names``); ``fisher_condition`` the condition
    number of the (scaled) Fisher matrix of every fitted quantity; residuals are
    noise-weighted, per log and channel (window samples).
    """

    names: tuple[str, ...]
    values: dict[str, float]
    se: dict[str, float]
    correlation: np.ndarray
    fisher_condition: float
    pulses: tuple[PulseEstimate, ...]
    simulated: tuple[np.ndarray, ...]          # per log, (C, n) fitted model channels (SI)
    residuals: tuple[np.ndarray, ...]          # per log, (C, n) weighted residuals
    windows: tuple[tuple[int, int], ...]       # per log, (i0, i1) sample range in the log
    sigma: tuple[np.ndarray, ...]              # per log, (C,) noise levels used as weights
    rss: float                                 # sum of squared weighted data residuals (no prior rows)
    n_samples: int
    n_eff: float
    n_parameters: int                          # every fitted number (shared + 2/log nonlinear + linear)
    success: bool
    message: str
    model: Model = field(repr=False)
    #: (x - prior mean) / prior sd of each shared parameter with a prior
    prior_z: dict[str, float] = field(default_factory=dict)
    #: weight w of the prior rows (see the module docstring)
    prior_weight: float = 1.0


class _Problem:
    def __init__(self, model: Model, logs: Sequence[TrackLog], channels: Sequence[str],
                 free: Sequence[FreeParameter], window_end_s: float | None, method: str = "linear",
                 fixed_timing: Sequence[tuple[float, float]] | None = None, prior_weight: float = 1.0):
        if method not in ("linear", "nonlinear"):
            raise ValueError(f"method must be 'linear' or 'nonlinear', got {method!r}")
        self.model = model
        self.method = method
        self.fixed_timing = None if fixed_timing is None else [tuple(map(float, ft)) for ft in fixed_timing]
        #: per-log nonlinear unknowns: (start, log duration) [+ peak for the nonlinear path];
        #: the nonlinear path with the timing fixed by a previous fit has the peak only.
        if method == "linear":
            self.per_log = 2
        else:
            self.per_log = 1 if self.fixed_timing is not None else 3
        self.free = tuple(free)
        self.prior_weight = float(prior_weight)
        self.prior_index = [j for j, p in enumerate(self.free) if p.has_prior]
        self.logs = [self._prepare(log, channels, window_end_s) for log in logs]
        self._cache: dict[tuple, Model] = {}

    def _prepare(self, log: TrackLog, channels: Sequence[str], window_end_s: float | None) -> _LogData:
        names, outs = [], []
        for c in channels:
            if c in log.channels:
                names.append(c)
                outs.append(c)
        if not names:
            raise ValueError(f"log {log.name!r}: none of the channels {tuple(channels)} is present "
                             f"(it has {sorted(log.channels)})")
        t_all = log.time_s
        imp = detect_impulse(log)
        i0 = max(0, int(np.searchsorted(t_all, imp.time_s - LEAD_S)))
        i1 = t_all.size if window_end_s is None else int(np.searchsorted(t_all, window_end_s, side="right"))
        y = np.vstack([log.channels[c][i0:i1] for c in names])
        if not np.all(np.isfinite(y)):
            bad = names[int(np.flatnonzero(~np.all(np.isfinite(y), axis=1))[0])]
            raise ValueError(f"log {log.name!r}: channel {bad!r} has NaN/inf in the fit window")
        sigma = np.array([channel_noise(log.channels[c], t_all, imp.time_s) for c in names])
        start_guess = imp.time_s - 0.02 if imp.method == "signal_onset" else imp.time_s - 0.025
        return _LogData(log, tuple(names), tuple(outs), i0, t_all[i0:i1], y, sigma, start_guess,
                        float(t_all[0]), float(log.sample_rate_hz))

    # -- layout: [shared internal..., (start, log duration) per log]
    def initial(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x0, lo, hi = [], [], []
        for p in self.free:
            x0.append(p.to_internal(p.initial)); a, b = p.internal_bounds; lo.append(a); hi.append(b)
        for d in self.logs:
            if self.per_log != 1:
                x0 += [d.start_guess, math.log(d.duration_guess)]
                lo += [d.start_guess - 0.15, math.log(DURATION_BOUNDS_S[0])]
                hi += [d.start_guess + 0.15, math.log(DURATION_BOUNDS_S[1])]
            if self.per_log != 2:
                x0.append(d.peak_guess); lo.append(-500.0); hi.append(500.0)
        x0, lo, hi = np.array(x0), np.array(lo), np.array(hi)
        return np.clip(x0, lo + 1e-9, hi - 1e-9), lo, hi

    def model_at(self, x_shared: np.ndarray) -> Model:
        key = tuple(np.round(x_shared, 14))
        m = self._cache.get(key)
        if m is None:
            values = {p.name: p.from_internal(v) for p, v in zip(self.free, x_shared)}
            m = apply_values(self.model, values) if values else self.model
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = m
        return m

    def unit_response(self, model: Model, d: _LogData, start: float, duration: float,
                      peak: float = 1.0) -> np.ndarray:
        """(C, n) response to a half-sine of ``peak`` N m on the window samples."""
        n = d.t.size
        res = simulate(model, d.log.speed_mps, HalfSinePulse(peak, duration, start - d.t[0]),
                       duration_s=(n - 1) / d.rate, sample_rate_hz=d.rate, pre_trigger_s=0.0,
                       roll_limit_rad=None if self.method == "linear" else 1.5, method=self.method,
                       rtol=1e-6, atol=1e-10)
        if res.terminated:
            return np.full((len(d.model_outputs), n), 1e3)
        return np.vstack([res.outputs[o][:n] for o in d.model_outputs])

    def log_fit(self, model: Model, d: _LogData, start: float, duration: float, peak: float | None = None):
        """Variable projection for one log: peak (linear path) + per-channel offsets by linear LS."""
        nonlinear = peak is not None
        s = self.unit_response(model, d, start, duration, peak if nonlinear else 1.0)   # (C, n)
        C, n = s.shape
        w = 1.0 / d.sigma[:, None]
        base = self._baseline_columns(d, w)
        if nonlinear:
            # Only offsets and drifts are linear; the response itself is fixed.
            target = ((d.y - s) * w).ravel()
            coef, *_ = np.linalg.lstsq(base, target, rcond=None)
            fitted = s + (base @ coef).reshape(C, n) / w
            resid = (target - base @ coef).reshape(C, n)
            return np.concatenate([[peak], coef]), fitted, resid, base
        # Columns: peak (all channels), then an offset and a drift per channel.
        X = np.column_stack([(s * w).ravel(), base])
        yw = (d.y * w).ravel()
        coef, *_ = np.linalg.lstsq(X, yw, rcond=None)
        fitted = (X @ coef).reshape(C, n) / w
        resid = (yw - X @ coef).reshape(C, n)
        return coef, fitted, resid, X

    @staticmethod
    def _baseline_columns(d: _LogData, w: np.ndarray) -> np.ndarray:
        """Weighted columns of a per-channel offset and linear drift (sensor zero and its wander)."""
        C, n = d.y.shape
        tau = (d.t - d.t[0]) / max(d.t[-1] - d.t[0], 1e-12)
        cols = []
        for c in range(C):
            for basis in (np.ones(n), tau):
                e = np.zeros((C, n)); e[c] = basis
                cols.append((e * w).ravel())
        return np.column_stack(cols)

    def seed_timing(self) -> None:
        """Grid search of each log's pulse start and duration on the linear path (peak projected out).

        The detected impulse can be early on a noisy channel (noise crossing the onset threshold
        before the hit); the local least-squares fit would then stay in the wrong valley. Starts
        from ``SEED_STARTS_S`` around the detection and durations ``SEED_DURATIONS_S`` are tried,
        and the best becomes the initial guess.
        """
        model = self.model
        for d in self.logs:
            best = (math.inf, d.start_guess, d.duration_guess)
            for ds in SEED_STARTS_S:
                for dur in SEED_DURATIONS_S:
                    resid = self.log_fit(model, d, d.start_guess + ds, dur)[2]
                    r2 = float(np.sum(resid ** 2))
                    if r2 < best[0]:
                        best = (r2, d.start_guess + ds, dur)
            d.start_guess, d.duration_guess = best[1], best[2]

    def pulse_of(self, x: np.ndarray, i: int) -> tuple[float, float, float | None]:
        j = len(self.free) + self.per_log * i
        if self.per_log == 1:
            start, dur = self.fixed_timing[i]
            return start, dur, x[j]
        return x[j], math.exp(x[j + 1]), (x[j + 2] if self.per_log == 3 else None)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        k = len(self.free)
        model = self.model_at(x[:k])
        out = []
        for i, d in enumerate(self.logs):
            out.append(self.log_fit(model, d, *self.pulse_of(x, i))[2].ravel())
        if self.prior_index:
            out.append(self.prior_rows(x))
        return np.concatenate(out)

    def prior_rows(self, x: np.ndarray) -> np.ndarray:
        """``w (x_j - x0_j) / sd_j`` for each shared parameter with a prior."""
        return np.array([self.prior_weight * self.free[j].prior_z(self.free[j].from_internal(x[j]))
                         for j in self.prior_index])

    def sparsity(self) -> scipy.sparse.csr_matrix:
        k = len(self.free)
        sizes = [d.y.size for d in self.logs]
        rows = sum(sizes)
        m = self.per_log
        J = scipy.sparse.lil_matrix((rows + len(self.prior_index), k + m * len(self.logs)), dtype=int)
        r0 = 0
        for i, sz in enumerate(sizes):
            J[r0:r0 + sz, :k] = 1
            J[r0:r0 + sz, k + m * i: k + m * i + m] = 1
            r0 += sz
        for r, j in enumerate(self.prior_index):
            J[rows + r, j] = 1
        return J.tocsr()


def needs_nonlinear(model: Model) -> bool:
    """True when an enabled effect acts only in the nonlinear path."""
    return any(not getattr(e, "linear", True) for e in model.effects)


def fit_logs(model: Model, logs: Sequence[TrackLog], *, free: Sequence[FreeParameter] = (),
             channels: Sequence[str] = DEFAULT_CHANNELS, window_end_s: float | None = None,
             max_nfev: int = 60, method: str = "auto", start: "JointFitResult | None" = None,
             hold_timing: bool = False) -> JointFitResult:
    """Fit the torque pulse of every log and the ``free`` shared parameters.

    Parameters
    ----------
    model : the vehicle model (with its effects) at its current parameters.
    logs : track-test logs (SI), each with its speed.
    free : shared parameters to vary (:func:`ttw_core.validation.parameters.resolve`).
    channels : measured channels to compare (those present in each log are used).
    window_end_s : optional end of the fit window (absolute log time) [s].
    max_nfev : budget of residual evaluations (each simulates every log).
    method : ``'linear'`` (peak eliminated by linear least squares),
        ``'nonlinear'`` (the model's nonlinear path; the peak becomes a nonlinear
        unknown, seeded by ``start`` or by a linear-path fit of the same model), or
        ``'auto'`` (default): nonlinear when an enabled effect has no linear form
        (e.g. ``steering_coulomb_friction``), else linear.
    hold_timing : nonlinear path only: keep every pulse's start and duration at
        ``start``'s values and fit peaks and shared parameters only (a cheap screen).
    start : a previous fit of the same logs whose pulses seed this one; it also
        sets the weight of the prior rows (module docstring).

    Returns
    -------
    JointFitResult
    """
    if not logs:
        raise ValueError("logs: at least one log is needed")
    if method == "auto":
        method = "nonlinear" if needs_nonlinear(model) else "linear"
    if method == "nonlinear" and start is None:
        # seed the pulses with the linear path of the same model (the nonlinear unknowns
        # then start next to their answer)
        start = fit_logs(model, logs, free=free, channels=channels, window_end_s=window_end_s,
                         max_nfev=max_nfev, method="linear")
    fixed = None
    if method == "nonlinear" and hold_timing:
        fixed = [(p.start_s, p.duration_s) for p in start.pulses]
    weight = math.sqrt(start.rss / max(start.n_eff, 1.0)) if start is not None and start.rss > 0 else 1.0
    prob = _Problem(model, logs, channels, free, window_end_s, method, fixed, prior_weight=weight)
    if start is not None:
        for d, pulse in zip(prob.logs, start.pulses):
            d.start_guess, d.peak_guess, d.duration_guess = pulse.start_s, pulse.peak_Nm, pulse.duration_s
    elif method == "linear":
        prob.seed_timing()
    x0, lo, hi = prob.initial()
    sol = scipy.optimize.least_squares(prob.residuals, x0, bounds=(lo, hi), jac_sparsity=prob.sparsity(),
                                       method="trf", x_scale="jac", max_nfev=max_nfev, diff_step=1e-4)
    return _assemble(prob, sol)


def _assemble(prob: _Problem, sol) -> JointFitResult:
    k = len(prob.free)
    x = sol.x
    model = prob.model_at(x[:k])
    resid_blocks, sims, pulses, windows, sigmas = [], [], [], [], []
    J = sol.jac.toarray() if scipy.sparse.issparse(sol.jac) else np.asarray(sol.jac)
    n_prior = len(prob.prior_index)
    r_all = sol.fun[:sol.fun.size - n_prior] if n_prior else sol.fun
    n = r_all.size
    n_lin = sum((1 if prob.per_log == 2 else 0) + 2 * d.y.shape[0] for d in prob.logs)
    dof = max(n - x.size - n_lin, 1)
    s2 = float(r_all @ r_all) / dof
    resid_series = []
    log_fits = []
    for i, d in enumerate(prob.logs):
        coef, fitted, resid, X = prob.log_fit(model, d, *prob.pulse_of(x, i))
        log_fits.append((coef, X))
        resid_blocks.append(resid)
        resid_series.extend(list(resid))
        sims.append(fitted)
        windows.append((d.i0, d.i0 + d.t.size))
        sigmas.append(d.sigma)
    n_eff = effective_samples(resid_series)
    inflation = n / max(n_eff, 1.0)
    # Covariance of the nonlinear parameters (internal), coloured-residual inflation.
    JTJ = J.T @ J
    scale = np.sqrt(np.maximum(np.diag(JTJ), 1e-300))
    JTJs = JTJ / np.outer(scale, scale)
    try:
        cov_s = np.linalg.pinv(JTJs, rcond=1e-12)
        cond = float(np.linalg.cond(JTJs))
    except np.linalg.LinAlgError:  # pragma: no cover
        cov_s = np.full_like(JTJs, np.nan)
        cond = math.inf
    cov = cov_s / np.outer(scale, scale) * s2 * inflation
    sd_int = np.sqrt(np.maximum(np.diag(cov), 0.0))
    values, se = {}, {}
    for j, p in enumerate(prob.free):
        v = p.from_internal(x[j])
        values[p.name] = v
        se[p.name] = float(v * sd_int[j]) if p.log_scale else float(sd_int[j])   # delta method for log
    corr = np.eye(k)
    if k:
        d = np.sqrt(np.maximum(np.diag(cov[:k, :k]), 1e-300))
        corr = cov[:k, :k] / np.outer(d, d)
    m = prob.per_log
    for i, d in enumerate(prob.logs):
        start, dur, peak = prob.pulse_of(x, i)
        coef, X = log_fits[i]
        if peak is None:
            XtX_inv = np.linalg.pinv(X.T @ X)
            peak_se = float(math.sqrt(max(XtX_inv[0, 0] * s2 * inflation, 0.0)))
        else:
            peak_se = float(sd_int[k + m * i + (2 if m == 3 else 0)])
        if m == 1:   # timing held at the previous fit's values
            start_se = dur_se = 0.0
        else:
            start_se, dur_se = float(sd_int[k + m * i]), float(dur * sd_int[k + m * i + 1])
        pulses.append(PulseEstimate(float(coef[0]), peak_se, float(start), start_se, float(dur), dur_se))
    return JointFitResult(
        names=tuple(p.name for p in prob.free), values=values, se=se, correlation=corr, fisher_condition=cond,
        pulses=tuple(pulses), simulated=tuple(sims), residuals=tuple(resid_blocks), windows=tuple(windows),
        sigma=tuple(sigmas), rss=float(r_all @ r_all), n_samples=int(n), n_eff=float(n_eff),
        n_parameters=int(x.size + n_lin), success=bool(sol.success), message=str(sol.message), model=model,
        prior_z={prob.free[j].name: prob.free[j].prior_z(values[prob.free[j].name]) for j in prob.prior_index},
        prior_weight=prob.prior_weight)
