"""Frozen result objects of the Eq. 9 fit and their JSON-friendly form."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .basis import ModelSpec, design_matrix


def _json(value: Any) -> Any:
    """Plain-Python, JSON-safe copy: no numpy types, complex as {re, im}, non-finite -> None."""
    if isinstance(value, dict):
        return {str(k): _json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (complex, np.complexfloating)):
        return {"re": _json(float(value.real)), "im": _json(float(value.imag))}
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


@dataclass(frozen=True)
class ModeEstimate:
    """One damped oscillatory mode of Eq. 9, ``Re(delta_0 exp((-sigma + j omega_d) t))``.

    All ``*_se`` fields are standard errors from the Jacobian (linearised
    covariance ``s^2 (J^T J)^-1`` of the joint least-squares fit, delta method
    for derived quantities); ``inf`` when the data do not determine the value.
    Amplitudes and phases refer to the start of the fitted window (t = window[0]).

    Attributes
    ----------
    damped_frequency_rad_s : omega_d = omega_n sqrt(1 - zeta^2) [rad/s] (Eq. 9).
    frequency_hz : omega_d / (2 pi) [Hz].
    decay_rate_per_s : sigma = omega_n zeta [1/s]; positive = decaying (stable).
    real_part_per_s : -sigma [1/s], the real part of the pole, to plot next to
        eigenvalue real parts (Fig. 14).
    damping_ratio : zeta = sigma / omega_n [-] (negative for a growing mode).
    natural_frequency_rad_s : omega_n = sqrt(sigma^2 + omega_d^2) [rad/s].
    amplitude : channel -> A [channel SI unit], the envelope at the window start.
    phase_rad : channel -> phi [rad], mode = A e^{-sigma tau} cos(omega_d tau + phi).
    resolved : see :func:`ttw_core.fitting.fit_decay` ("not resolved" rule).
    note : why the mode is not resolved (empty when it is).
    """

    damped_frequency_rad_s: float
    damped_frequency_rad_s_se: float
    frequency_hz: float
    frequency_hz_se: float
    decay_rate_per_s: float
    decay_rate_per_s_se: float
    real_part_per_s: float
    real_part_per_s_se: float
    damping_ratio: float
    damping_ratio_se: float
    natural_frequency_rad_s: float
    natural_frequency_rad_s_se: float
    amplitude: dict[str, float]
    amplitude_se: dict[str, float]
    phase_rad: dict[str, float]
    phase_rad_se: dict[str, float]
    resolved: bool
    note: str = ""

    @property
    def pole(self) -> complex:
        """The continuous-time pole ``-sigma + j omega_d`` [1/s]."""
        return complex(self.real_part_per_s, self.damped_frequency_rad_s)

    @property
    def complex_amplitude(self) -> dict[str, complex]:
        """channel -> ``A e^{j phi}`` (delta_0k of Eq. 9 at the window start)."""
        return {c: complex(self.amplitude[c] * math.cos(self.phase_rad[c]),
                           self.amplitude[c] * math.sin(self.phase_rad[c])) for c in self.amplitude}

    def to_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["pole"] = self.pole
        out["complex_amplitude"] = self.complex_amplitude
        return _json(out)


@dataclass(frozen=True)
class RealTermEstimate:
    """A real (non-oscillatory) exponential ``g e^{-lambda tau}``.

    Attributes
    ----------
    decay_rate_per_s : lambda [1/s], positive = decaying.
    real_part_per_s : -lambda [1/s] (the real pole).
    amplitude : channel -> g [channel SI unit] at the window start (signed).
    resolved, note : as for :class:`ModeEstimate`: converged, finite
        variance, ``se(lambda) <= 10 % of max(|lambda|, 1/T)`` and ``|g| / se(g) >= 5``
        on at least one channel.
    """

    decay_rate_per_s: float
    decay_rate_per_s_se: float
    real_part_per_s: float
    real_part_per_s_se: float
    amplitude: dict[str, float]
    amplitude_se: dict[str, float]
    resolved: bool
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return _json({f.name: getattr(self, f.name) for f in fields(self)})


@dataclass(frozen=True)
class OrderCandidate:
    """One model order tried by the order selection.

    Attributes
    ----------
    n_modes : K.
    bic : Bayesian information criterion ``N ln(RSS/N) + P ln N`` (weighted RSS).
    rss : weighted residual sum of squares.
    n_parameters : P, all free parameters.
    converged : the nonlinear fit met its stopping test.
    n_real : R, real exponential terms of this candidate.
    rejected : why the fit may not be chosen (empty when it is a valid candidate):
        not converged, a mode collapsed to a real pair or holding less than half
        a period, a mode near or above the Nyquist frequency.
    """

    n_modes: int
    bic: float
    rss: float
    n_parameters: int
    converged: bool
    n_real: int = 0
    rejected: str = ""


@dataclass(frozen=True)
class OrderSelection:
    """How the number of modes was chosen.

    Attributes
    ----------
    method : ``"bic"`` (automatic) or ``"fixed"`` (given by the caller).
    n_modes : the K used.
    n_real : the R used (real exponential terms).
    candidates : every K tried, in order.
    singular_values : leading singular values of the initialising Hankel
        matrix, normalised by the largest (a gap after 2K + R + baseline values
        is the subspace view of the same question).
    note : a sentence for reports.
    """

    method: str
    n_modes: int
    candidates: tuple[OrderCandidate, ...]
    singular_values: tuple[float, ...]
    note: str = ""
    n_real: int = 0

    def to_dict(self) -> dict[str, Any]:
        return _json({"method": self.method, "n_modes": self.n_modes, "n_real": self.n_real,
                      "candidates": [{f.name: getattr(c, f.name) for f in fields(c)} for c in self.candidates],
                      "singular_values": self.singular_values, "note": self.note})


@dataclass(frozen=True)
class WhitenessTest:
    """Ljung-Box portmanteau test of the residuals of each channel.

    ``Q = n (n + 2) sum_{k=1..h} rho_k^2 / (n - k)`` compared with chi^2(h).
    The residuals are called white when every channel's p-value is at least
    ``alpha / C`` (Bonferroni over the C channels).

    Attributes
    ----------
    statistic : largest Q over the channels.
    p_value : smallest p-value over the channels times C (Bonferroni), capped at 1.
    lags : h.
    alpha : significance level.
    white : the decision.
    per_channel : channel -> (Q, p).
    """

    statistic: float
    p_value: float
    lags: int
    alpha: float
    white: bool
    per_channel: dict[str, tuple[float, float]]

    def to_dict(self) -> dict[str, Any]:
        return _json({"statistic": self.statistic, "p_value": self.p_value, "lags": self.lags,
                      "alpha": self.alpha, "white": self.white,
                      "per_channel": {c: {"statistic": q, "p_value": p} for c, (q, p) in self.per_channel.items()}})


@dataclass(frozen=True, eq=False)
class FitResult:
    """The Eq. 9 fit of one record (one or several channels with shared poles).

    Attributes
    ----------
    modes : damped modes sorted by increasing damped frequency.
    real_terms : real exponential terms (``n_real`` of them).
    channels : channel names, the column order of every (n, C) array.
    units : channel -> SI unit of the channel (``rad``, ``N m``, or ``""``).
    baseline : ``"none"``, ``"offset"`` or ``"drift"``.
    offset, offset_se : channel -> constant [unit] (empty when baseline is "none").
    drift_per_s, drift_per_s_se : channel -> linear trend [unit/s] (empty unless "drift").
    window : (start_s, stop_s) fitted, in the record's time base [s].
    window_method : ``"full"`` (whole record), ``"user"`` or ``"auto"``.
    n_samples : n, samples per channel in the window.
    sample_rate_hz : 1 / dt [Hz].
    time_s : (n,) sample times [s].
    observed, fitted_signal, residual : (n, C) arrays [channel units].
    residual_rms : channel -> RMS of the residual [unit].
    r_squared : 1 - RSS/TSS averaged over channels (TSS about the channel mean).
    r_squared_per_channel : channel -> R^2.
    whiteness : Ljung-Box test of the residuals.
    order : order-selection record.
    theta_names, theta, theta_covariance : the shared nonlinear parameters
        (sigma_k, omega_k, lambda_r) [1/s, rad/s] and their covariance.
    converged : the nonlinear least squares met its stopping test.
    n_iterations : Levenberg-Marquardt iterations of the final fit.
    notes : sentences a report should show (non-white residuals, unresolved modes, ...).
    source : log name, when fitted from a log.
    speed_mps : vehicle speed [m/s] from the log metadata (None for bare arrays).
    castor_trail_m : castor trail [m] from the log metadata, when known.
    """

    modes: tuple[ModeEstimate, ...]
    real_terms: tuple[RealTermEstimate, ...]
    channels: tuple[str, ...]
    units: dict[str, str]
    baseline: str
    offset: dict[str, float]
    offset_se: dict[str, float]
    drift_per_s: dict[str, float]
    drift_per_s_se: dict[str, float]
    window: tuple[float, float]
    window_method: str
    n_samples: int
    sample_rate_hz: float
    time_s: np.ndarray = field(repr=False)
    observed: np.ndarray = field(repr=False)
    fitted_signal: np.ndarray = field(repr=False)
    residual: np.ndarray = field(repr=False)
    residual_rms: dict[str, float]
    r_squared: float
    r_squared_per_channel: dict[str, float]
    whiteness: WhitenessTest
    order: OrderSelection
    theta_names: tuple[str, ...]
    theta: np.ndarray = field(repr=False)
    theta_covariance: np.ndarray = field(repr=False)
    converged: bool
    n_iterations: int
    notes: tuple[str, ...] = ()
    source: str | None = None
    speed_mps: float | None = None
    castor_trail_m: float | None = None
    _linear: np.ndarray = field(default=None, repr=False, compare=False)  # (p, C) unweighted

    # -- conveniences -------------------------------------------------------------
    @property
    def n_modes(self) -> int:
        return len(self.modes)

    @property
    def resolved_modes(self) -> tuple[ModeEstimate, ...]:
        return tuple(m for m in self.modes if m.resolved)

    @property
    def ljung_box_statistic(self) -> float:
        return self.whiteness.statistic

    @property
    def ljung_box_pvalue(self) -> float:
        return self.whiteness.p_value

    @property
    def white(self) -> bool:
        return self.whiteness.white

    @property
    def poles(self) -> np.ndarray:
        """(K,) complex poles ``-sigma_k + j omega_k`` [1/s], in ``modes`` order."""
        return np.array([m.pole for m in self.modes], dtype=complex)

    def _spec(self) -> ModelSpec:
        return ModelSpec(len(self.modes), len(self.real_terms), self.baseline)

    def fitted(self, t: np.ndarray) -> np.ndarray:
        """The fitted model at times ``t`` [s] (record time base), shape (len(t), C).

        Extrapolation outside ``window`` is the model's, not the data's.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        Phi = design_matrix(np.asarray(self.theta, dtype=float), self._spec(), t.size, 1.0,
                            tau=t - self.window[0])
        return Phi @ self._linear

    def to_dict(self, *, include_series: bool = False) -> dict[str, Any]:
        """JSON-friendly dict (plain floats, lists; complex as {re, im}; NaN/inf -> None).

        ``include_series=True`` adds ``time_s``, ``observed``, ``fitted_signal``
        and ``residual`` as lists (per channel).
        """
        out: dict[str, Any] = {
            "modes": [m.to_dict() for m in self.modes],
            "real_terms": [r.to_dict() for r in self.real_terms],
            "channels": list(self.channels),
            "units": dict(self.units),
            "baseline": self.baseline,
            "offset": self.offset, "offset_se": self.offset_se,
            "drift_per_s": self.drift_per_s, "drift_per_s_se": self.drift_per_s_se,
            "window": list(self.window), "window_method": self.window_method,
            "n_samples": self.n_samples, "sample_rate_hz": self.sample_rate_hz,
            "residual_rms": self.residual_rms, "r_squared": self.r_squared,
            "r_squared_per_channel": self.r_squared_per_channel,
            "whiteness": self.whiteness.to_dict(),
            "order": self.order.to_dict(),
            "theta_names": list(self.theta_names), "theta": self.theta,
            "theta_covariance": self.theta_covariance,
            "converged": self.converged, "n_iterations": self.n_iterations,
            "notes": list(self.notes), "source": self.source,
            "speed_mps": self.speed_mps, "castor_trail_m": self.castor_trail_m,
        }
        if include_series:
            out["time_s"] = self.time_s
            for name, arr in (("observed", self.observed), ("fitted_signal", self.fitted_signal),
                              ("residual", self.residual)):
                out[name] = {c: arr[:, i] for i, c in enumerate(self.channels)}
        return _json(out)
