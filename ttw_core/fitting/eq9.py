"""Fit the decaying-exponential model of Amati et al. (2011) Eq. 9 to a free decay.

``delta(t) = sum_k delta_0k exp(omega_nk (-zeta_k + j sqrt(1 - zeta_k^2)) t)`` (real
part), here generalised to K modes, optional real exponentials and an offset or
a linear drift, fitted to one channel or to several channels jointly with shared
poles (delta and phi_l see the same modes). The fitted decay rates
``omega_nk zeta_k`` and damped frequencies ``omega_nk sqrt(1 - zeta_k^2)`` are the
"experimental" marks of Fig. 14; Fig. 15 shows such a fit (CT 29 mm, 77 km/h).

Pipeline: a strided Hankel matrix pencil (:mod:`.pencil`) gives starting poles;
variable projection with Levenberg-Marquardt steps and an analytic Jacobian
(:mod:`.varpro`) refines them to the least-squares (maximum-likelihood under
white Gaussian noise) estimate, whose scatter reaches the Cramer-Rao bound;
standard errors come from the Jacobian at the solution.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from ..io.logs import (
    SIGNALS,
    LogFormatError,
    TrackLog,
    noise_sigma,
    check_time,
    check_window,
    free_decay_window,
)
from . import varpro
from .basis import ModelSpec, design_matrix
from .linalg import dot
from .pencil import best_damped_sinusoid, pencil_poles, pole_energies
from .result import (
    FitResult,
    ModeEstimate,
    OrderCandidate,
    OrderSelection,
    RealTermEstimate,
    WhitenessTest,
)
from .whiteness import ljung_box

__all__ = ["fit_decay", "fit_log", "RESOLUTION_RULES"]

#: Thresholds of the "not resolved" rule (see :func:`fit_decay`).
RESOLUTION_RULES = {
    "min_periods": 0.5,          # (b) window >= half a damped period
    "max_rel_se_frequency": 0.05,  # (c) se(omega_d) / omega_d
    "max_se_decay_over_wn": 0.05,  # (d) se(sigma) / omega_n
    "min_amplitude_snr": 5.0,      # (e) max_c A_c / se(A_c)
    "max_nyquist_fraction": 0.9,   # (f) omega_d / (pi fs)
}

DEFAULT_MAX_MODES = 4
EXPLORE_ITER = 12
# Weighted residual variance (1 = the estimated noise level) above which a start
# is retried from other starting points.
SUSPICIOUS_VARIANCE = 1.5
# Safety factor on the estimated gain of one more mode (grid mismatch, re-optimisation).
SCREEN_MARGIN = 1.3
DEFAULT_LAGS = 20
DEFAULT_ALPHA = 0.01


# ---------------------------------------------------------------------------------------------
# Input handling
# ---------------------------------------------------------------------------------------------

def _inputs(signal_or_log, time_s, channels, window):
    """(t, {name: y}, units, window spec, extra {name: y} for detection, meta)."""
    meta: dict[str, Any] = {"source": None, "speed_mps": None, "castor_trail_m": None}
    if isinstance(signal_or_log, TrackLog):
        log = signal_or_log
        if time_s is not None:
            raise ValueError("time_s must not be given with a TrackLog (the log has its own time)")
        names = list(channels) if channels is not None else [c for c in log.channels if c != "steer_torque"]
        if not names:
            raise ValueError("the log has no response channel; pass channels=[...]")
        for c in names:
            if c not in log.channels:
                raise ValueError(f"channels: {c!r} is not in the log (has {sorted(log.channels)})")
        data = {c: log.channels[c] for c in names}
        units = {c: log.units[c] for c in names}
        meta.update(source=log.name or None, speed_mps=log.speed_mps, castor_trail_m=log.castor_trail_m)
        win = "auto" if window is None else window
        return log.time_s, data, units, win, dict(log.channels), meta
    if time_s is None:
        raise ValueError("time_s is required when fitting arrays (pass the (n,) sample times [s])")
    t = np.asarray(time_s, dtype=float)
    if isinstance(signal_or_log, Mapping):
        names = list(channels) if channels is not None else list(signal_or_log)
        for c in names:
            if c not in signal_or_log:
                raise ValueError(f"channels: {c!r} is not among the signals {list(signal_or_log)}")
        data = {c: np.asarray(signal_or_log[c], dtype=float) for c in names}
    else:
        y = np.asarray(signal_or_log, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if y.ndim != 2:
            raise ValueError(f"signal must be (n,) or (n, C), got shape {y.shape}")
        if y.shape[0] != t.size and y.shape[1] == t.size:
            raise ValueError(f"signal has shape {y.shape}: samples must run along axis 0 (n, C)")
        if channels is None:
            names = ["signal"] if y.shape[1] == 1 else [f"channel_{i}" for i in range(y.shape[1])]
        else:
            names = [str(c) for c in channels]
            if len(names) != y.shape[1]:
                raise ValueError(f"channels has {len(names)} names for {y.shape[1]} signal columns")
        if len(set(names)) != len(names):
            raise ValueError(f"channels must be unique, got {names}")
        data = {c: y[:, i] for i, c in enumerate(names)}
    for c, y in data.items():
        if y.shape != t.shape:
            raise ValueError(f"signal {c!r} has shape {y.shape}, time_s has {t.shape}")
    units = {c: SIGNALS[c][0] if c in SIGNALS else "" for c in data}
    win = "full" if window is None else window
    return t, data, units, win, dict(data), meta


def _resolve_window(t, all_channels, win):
    if isinstance(win, str):
        if win == "full":
            return None, "full"
        if win == "auto":
            try:
                return free_decay_window(t, all_channels), "auto"
            except ValueError as exc:
                raise LogFormatError(f"automatic window failed: {exc}", field="window") from None
        raise ValueError(f"window must be None, 'auto' or (start_s, stop_s), got {win!r}")
    try:
        start, stop = (float(w) for w in win)
    except (TypeError, ValueError):
        raise ValueError(f"window must be None, 'auto' or (start_s, stop_s), got {win!r}") from None
    return (start, stop), "user"


# ---------------------------------------------------------------------------------------------
# Starting values
# ---------------------------------------------------------------------------------------------

class _Starts:
    """Candidate poles from one pencil, ranked by energy."""

    def __init__(self, Yw, dt, n_poles, baseline):
        n = Yw.shape[0]
        self.T = n * dt
        self.dt = dt
        pr = pencil_poles(Yw, dt, n_poles)
        self.pencil = pr
        p = pr.poles
        energy = pole_energies(Yw, dt, p, with_offset=baseline != "none")
        nyq = min(pr.nyquist_rad_s, math.pi / dt)
        tiny = np.abs(p) * self.T < 0.5                          # indistinguishable from a baseline
        fast = -p.real * pr.stride * dt > 2.0                      # gone within one strided lag
        # An oscillatory start needs a quarter period in the window: slower
        # complex pairs are the pencil's rendering of offset and drift.
        cplx = (p.imag * self.T >= 0.5 * np.pi) & (p.imag < 0.95 * nyq) & ~fast
        real = (np.abs(p.imag) <= 1e-9 * np.abs(p)) & ~fast & ~(tiny & (baseline != "none"))
        oc = np.flatnonzero(cplx)[np.argsort(-energy[cplx])]
        orl = np.flatnonzero(real)[np.argsort(-energy[real])]
        self.modes = [(-p[i].real, p[i].imag) for i in oc]
        self.reals = [-p[i].real for i in orl]
        self.Yw = Yw

    def theta(self, K, R, exclude=()):
        modes = list(self.modes[:K])
        if len(modes) < K:
            modes += self._fft_guesses(K - len(modes), [w for _, w in modes] + list(exclude))
        reals = list(self.reals[:R])
        k = 0
        while len(reals) < R:
            reals.append((3.0 + 7.0 * k) / self.T)
            k += 1
        return np.array([v for m in modes for v in m] + reals, dtype=float)

    def _fft_guesses(self, count, taken):
        """Periodogram peaks away from the frequencies already taken.

        sigma from the half-power width of the peak (a damped mode's spectrum is
        Lorentzian with half-power half-width sigma), at least 1/T.
        """
        from scipy.signal import find_peaks, peak_widths

        Y = self.Yw - self.Yw.mean(axis=0)
        n = Y.shape[0]
        nfft = 1 << int(math.ceil(math.log2(4 * n)))
        A = np.sqrt(np.sum(np.abs(np.fft.rfft(Y, nfft, axis=0)) ** 2, axis=1))
        w = 2 * np.pi * np.fft.rfftfreq(nfft, self.dt)
        guard = 2 * np.pi / self.T
        peaks, _ = find_peaks(A)
        peaks = peaks[w[peaks] > guard]
        peaks = peaks[np.argsort(-A[peaks])]
        out = []
        if peaks.size:
            widths = peak_widths(A, peaks, rel_height=1 - 1 / math.sqrt(2))[0] * (w[1] - w[0])
            for i, width in zip(peaks, widths):
                if all(abs(w[i] - u) > guard for u in taken):
                    out.append((max(0.5 * width, 1.0 / self.T), float(w[i])))
                    taken = list(taken) + [w[i]]
                    if len(out) == count:
                        break
        while len(out) < count:  # degenerate spectra only
            out.append((2.0 / self.T, (len(out) + 2) * 2 * guard))
        return out

    def fft_theta(self, K, R):
        """A start from periodogram peaks only (the fallback when the pencil start fails)."""
        th = self.theta(0, R)
        modes = self._fft_guesses(K, [])
        return np.array([v for m in modes for v in m] + list(th), dtype=float)


def _nested_start(prev: varpro.VarproSolution, prev_spec: ModelSpec, Yw, dt, n_modes: int) -> np.ndarray:
    """The K-1 solution's modes (collapsed ones dropped) plus greedy new modes up to ``n_modes``.

    Each new mode is the damped sinusoid that best explains what the kept modes
    leave (:func:`~ttw_core.fitting.pencil.best_damped_sinusoid`).
    """
    K0, R = prev_spec.n_modes, prev_spec.n_real
    th = prev.theta
    modes = [(float(th[2 * k]), float(th[2 * k + 1])) for k in range(K0) if k not in prev.collapsed]
    reals = list(th[2 * K0:])
    if len(modes) == K0:
        resid = prev.residual
    else:
        spec = ModelSpec(len(modes), R, prev_spec.baseline)
        ev = varpro.evaluate(np.array([v for m in modes for v in m] + reals), Yw, dt, spec)
        resid = Yw if ev is None else ev[3]
    n = Yw.shape[0]
    tau = np.arange(n) * dt
    while len(modes) < n_modes:
        s_, w_ = best_damped_sinusoid(resid, dt, [w for _, w in modes])
        modes.append((s_, w_))
        env = np.exp(-s_ * tau)
        B = np.column_stack([env * np.cos(w_ * tau), env * np.sin(w_ * tau), np.ones(n)])
        resid = resid - B @ np.linalg.lstsq(B, resid, rcond=None)[0]
    return np.array([v for m in modes for v in m] + reals, dtype=float)


# ---------------------------------------------------------------------------------------------
# The fit
# ---------------------------------------------------------------------------------------------

def _extra_mode_gain(residual: np.ndarray, dt: float) -> float:
    """Upper estimate of the RSS reduction one more damped mode could bring.

    ``max over (sigma, omega) of sum_c 2 |sum_i r_ic e^{(-sigma + j omega) tau_i}|^2 / sum_i e^{-2 sigma tau_i}``:
    the projection of the residual on a damped cosine/sine pair, ignoring its
    overlap with the fitted basis (which can only lower the true reduction),
    on a grid of decay rates ``sigma T in {-1, 0, 1, 3, 9, ..., 729}`` (a factor
    3 loses at most 7 % of the projection between grid points) and a 2x
    zero-padded frequency grid.
    """
    n, C = residual.shape
    T = n * dt
    tau = np.arange(n) * dt
    best = 0.0
    from scipy.fft import next_fast_len, rfft

    for x in (-1.0, 0.0, 1.0, 3.0, 9.0, 27.0, 81.0, 243.0, 729.0):
        sigma = x / T
        env = np.exp(-sigma * tau)
        m = n
        if sigma > 0:
            m = int(min(n, max(32, math.ceil(12.0 / (sigma * dt)))))   # e^-12: the rest is negligible
        w2 = float(np.sum(env[:m] ** 2))
        X = rfft(residual[:m] * env[:m, None], next_fast_len(2 * m, real=True), axis=0)
        P = np.sum(np.abs(X[1:-1]) ** 2, axis=1)
        best = max(best, 2.0 * float(P.max()) / w2)
    return best


def _bic(cost: float, n_total: int, n_params: int) -> float:
    return float(n_total * math.log(max(cost, 1e-300) / n_total) + n_params * math.log(n_total))


def _better(sol, other):
    """The lower-cost of two solutions (either may be None)."""
    if sol is None:
        return other
    if other is not None and other.cost < sol.cost:
        return other
    return sol


def _suspicious(sol, spec, n_total, n_channels, prev) -> bool:
    """A start worth a second opinion: failed, unconverged, collapsed, worse than K-1, or a
    residual variance well above the noise level the weights were scaled to (1)."""
    if sol is None or not sol.converged or sol.collapsed:
        return True
    if prev is not None and sol.cost > prev.cost * (1 + 1e-9):
        return True
    dof = n_total - spec.n_parameters(n_channels)
    return dof <= 0 or sol.cost / dof > SUSPICIOUS_VARIANCE


def _fit_order(K, R, baseline, Yw, dt, starts, prev, prev_spec, max_iter=60, depth=0, retry=True):
    """Fit K modes: pencil start; if that looks wrong, also a periodogram start and a start
    nested on the K-1 solution (fitted here when not given); keep the lowest cost.

    ``retry=False`` (exploring orders) retries only when the fit failed or is
    worse than the K-1 solution (an excess residual variance is expected there).
    """
    spec = ModelSpec(K, R, baseline)
    n, C = Yw.shape
    sol = varpro.solve(Yw, dt, spec, starts.theta(K, R), max_iter=max_iter)
    if retry:
        again = _suspicious(sol, spec, n * C, C, prev)
    else:
        again = sol is None or (prev is not None and sol.cost > prev.cost * (1 + 1e-9))
    if K >= 1 and again:
        sol = _better(sol, varpro.solve(Yw, dt, spec, starts.fft_theta(K, R), max_iter=max_iter))
        if prev is None and depth < 2:
            prev_spec, prev = _fit_order(K - 1, R, baseline, Yw, dt, starts, None, None, max_iter, depth + 1)
        if prev is not None and prev_spec is not None and prev_spec.n_modes == K - 1:
            sol = _better(sol, varpro.solve(Yw, dt, spec, _nested_start(prev, prev_spec, Yw, dt, K),
                                            max_iter=max_iter))
    return spec, sol


def fit_decay(signal_or_log, *, time_s=None, channels: Sequence[str] | None = None, n_modes: int | None = None,
              n_real: int = 0, baseline: str = "offset", window=None, max_modes: int = DEFAULT_MAX_MODES,
              lags: int = DEFAULT_LAGS, alpha: float = DEFAULT_ALPHA) -> FitResult:
    """Fit Eq. 9 (K damped modes + real terms + baseline) to a free decay.

    Parameters
    ----------
    signal_or_log : a :class:`~ttw_core.io.TrackLog`; or an (n,) / (n, C) array;
        or a mapping name -> (n,) array. Values in SI (rad, N m).
    time_s : (n,) uniformly spaced sample times [s]; required for arrays.
    channels : channels to fit jointly (shared poles). Default: every angle
        channel of a log; every column of an array (names ``signal`` or
        ``channel_i`` unless given here).
    n_modes : K; None chooses it automatically (order-selection rule below).
    n_real : R, real (non-oscillatory) exponential terms.
    baseline : ``"offset"`` (default), ``"drift"`` (offset + linear trend) or ``"none"``.
    window : ``(start_s, stop_s)``; ``"auto"`` for :func:`ttw_core.io.free_decay_window`
        (impulse detection from ``steer_torque`` when present, else from the
        response); None means ``"auto"`` for a TrackLog and the whole record for arrays.
    max_modes : largest K tried by the automatic selection.
    lags : Ljung-Box lags h (capped at n // 5).
    alpha : Ljung-Box significance level.

    Returns
    -------
    FitResult

    Notes
    -----
    **Model.** ``y_c(tau) = sum_k A_kc e^{-sigma_k tau} cos(omega_k tau + phi_kc)
    + sum_r g_rc e^{-lambda_r tau} + o_c [+ d_c tau]`` with ``tau = t - window[0]``:
    the real part of Eq. 9 with ``sigma_k = omega_nk zeta_k`` and
    ``omega_k = omega_nk sqrt(1 - zeta_k^2)``. Channels are weighted by their
    noise level (robust second-difference estimate, then the residual RMS).

    **Order selection** (``n_modes=None``). K = 0, 1, ..., ``max_modes`` are
    fitted in turn and scored by BIC = ``N ln(RSS/N) + P ln N`` (N samples over
    all channels, RSS noise-weighted, P all free parameters: 2 per mode and
    ``2K + R + baseline`` per channel). The chosen K is the first local
    minimum: the search stops at the first K whose BIC exceeds that of K - 1.
    ``order.singular_values`` gives the subspace view (a gap after the signal
    rank) for reports; it does not decide.

    **"Not resolved" rule.** A mode is reported ``resolved=True`` only if
    (a) the fit converged and its Fisher information is non-singular;
    (b) the window holds at least half a damped period, ``omega_d T >= pi``;
    (c) ``se(omega_d) / omega_d <= 5 %``; (d) ``se(sigma) <= 5 % of omega_n``
    (the damping ratio known to about +-0.05); (e) its amplitude is significant
    on at least one channel, ``A / se(A) >= 5``; (f) ``omega_d`` is below 90 % of
    the Nyquist frequency. Otherwise the numbers are kept for inspection,
    ``resolved`` is False and ``note`` says which test failed; a report or a
    Fig. 14 overlay should show resolved modes only. Real terms use (a), (e)
    and ``se(lambda) <= 10 % of max(|lambda|, 1/T)``.

    **Whiteness.** Ljung-Box on each channel's residual with h lags: white when
    every ``p >= alpha / C``. Not white means the decaying-exponential model
    does not explain the data (unmodelled dynamics, nonlinear damping,
    forcing inside the window, wrong K) or the noise is coloured (e.g. by an
    anti-aliasing filter); in both cases the standard errors are optimistic.

    Standard errors are ``s^2 (J^T J)^-1`` of the joint fit (s^2 the residual
    variance) propagated by the delta method; they assume white noise.

    References
    ----------
    Amati, Festini, Pelizza, Tonoli (2011), VSD 49(6): Eq. 9, Figs. 14-15.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5000) * 1e-3
    >>> y = np.exp(-1.5 * t) * np.cos(2 * np.pi * 2.0 * t) + 0.5 * np.exp(-6 * t) * np.sin(2 * np.pi * 8.0 * t)
    >>> fit = fit_decay(y, time_s=t)
    >>> [round(m.frequency_hz, 6) for m in fit.modes], [round(m.decay_rate_per_s, 6) for m in fit.modes]
    ([2.0, 8.0], [1.5, 6.0])
    """
    if baseline not in ("none", "offset", "drift"):
        raise ValueError(f"baseline must be 'none', 'offset' or 'drift', got {baseline!r}")
    if n_modes is not None and (int(n_modes) != n_modes or n_modes < 0):
        raise ValueError(f"n_modes must be None or an integer >= 0, got {n_modes!r}")
    if int(n_real) != n_real or n_real < 0:
        raise ValueError(f"n_real must be an integer >= 0, got {n_real!r}")
    if int(max_modes) != max_modes or max_modes < 1:
        raise ValueError(f"max_modes must be an integer >= 1, got {max_modes!r}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if int(lags) != lags or lags < 1:
        raise ValueError(f"lags must be an integer >= 1, got {lags!r}")
    n_real = int(n_real)
    t_all, data, units, win, all_channels, meta = _inputs(signal_or_log, time_s, channels, window)
    check_time(t_all)
    win_range, win_method = _resolve_window(t_all, all_channels, win)
    i0, i1 = check_window(t_all, data, win_range)
    t = t_all[i0:i1]
    dt = check_time(t)
    names = tuple(data)
    Y = np.column_stack([np.asarray(data[c], dtype=float)[i0:i1] for c in names])
    n, C = Y.shape

    # Channel weights: robust noise level first, residual RMS after the first fit.
    sig = np.array([noise_sigma(Y[:, c]) for c in range(C)])
    spread = np.array([np.std(Y[:, c]) for c in range(C)])
    sig = np.where(sig > 1e-9 * np.maximum(spread, 1e-300), sig, np.where(spread > 0, spread * 1e-3, 1.0))
    Yw = Y / sig

    k_max = int(n_modes) if n_modes is not None else int(max_modes)
    nb = {"none": 0, "offset": 1, "drift": 2}[baseline]
    starts = _Starts(Yw, dt, 2 * k_max + n_real + nb + 2, baseline)

    n_total = n * C
    candidates: list[OrderCandidate] = []
    fits: dict[int, tuple[ModelSpec, varpro.VarproSolution]] = {}
    if n_modes is not None:
        spec, sol = _fit_order(int(n_modes), n_real, baseline, Yw, dt, starts, None, None)
        if sol is None:
            raise RuntimeError("the nonlinear fit could not start (degenerate starting poles)")
        fits[spec.n_modes] = (spec, sol)
        candidates.append(OrderCandidate(spec.n_modes, _bic(sol.cost, n_total, spec.n_parameters(C)), sol.cost,
                                         spec.n_parameters(C), sol.converged))
        chosen = spec.n_modes
        method = "fixed"
    else:
        prev = prev_spec = None
        chosen = None
        exact = 1e-20 * float(np.sum(Yw ** 2))
        for K in range(0, k_max + 1):
            # Exploratory fits are capped: a real extra mode converges fast from
            # its pencil or nested start; a spurious one wanders in flat directions
            # and, unconverged, only scores worse (which stops the search).
            spec, sol = _fit_order(K, n_real, baseline, Yw, dt, starts, prev, prev_spec, max_iter=EXPLORE_ITER,
                                   retry=False)
            if sol is None:
                break
            bic = _bic(sol.cost, n_total, spec.n_parameters(C))
            candidates.append(OrderCandidate(K, bic, sol.cost, spec.n_parameters(C), sol.converged))
            fits[K] = (spec, sol)
            if len(candidates) >= 2 and bic > candidates[-2].bic:
                chosen = candidates[-2].n_modes
                break
            if sol.cost <= exact:      # an exact fit: more modes cannot explain anything
                chosen = K
                break
            if K < k_max:
                # Screen: skip fitting K + 1 when even an optimistic estimate of what one
                # more mode could explain would not lower the BIC.
                gain = SCREEN_MARGIN * _extra_mode_gain(sol.residual, dt)
                p_next = ModelSpec(K + 1, n_real, baseline).n_parameters(C)
                if gain < sol.cost and _bic(sol.cost - gain, n_total, p_next) > bic:
                    chosen = K
                    break
            prev, prev_spec = sol, spec
        if chosen is None:
            chosen = candidates[-1].n_modes
        method = "bic"
    spec, sol = fits[chosen]
    if not sol.converged:
        sol = _better(sol, varpro.solve(Yw, dt, spec, sol.theta))
    if method == "bic" and spec.n_modes >= 1:
        prev_fit = fits.get(spec.n_modes - 1)
        if _suspicious(sol, spec, n_total, C, None if prev_fit is None else prev_fit[1]):
            _, alt = _fit_order(spec.n_modes, n_real, baseline, Yw, dt, starts,
                                None if prev_fit is None else prev_fit[1],
                                None if prev_fit is None else prev_fit[0])
            sol = _better(sol, alt)

    # Multi-channel: re-weight by the residual RMS and refine (twice).
    if C > 1:
        for _ in range(2):
            dof = max(n - spec.n_linear - spec.n_nonlinear / C, 1.0)
            rms_w = np.sqrt(np.sum(sol.residual ** 2, axis=0) / dof)
            rms_w = np.where(rms_w > 0, rms_w, 1.0)
            sig = sig * rms_w
            Yw = Y / sig
            new = varpro.solve(Yw, dt, spec, sol.theta)
            if new is None:
                break
            sol = new

    return _assemble_result(Y, Yw, sig, t, dt, names, units, spec, sol, candidates, method, starts,
                            win_method, lags, alpha, meta)


def fit_log(log: TrackLog, *, channels: Sequence[str] | None = None, n_modes: int | None = None, n_real: int = 0,
            baseline: str = "drift", window="auto", **kwargs) -> FitResult:
    """Fit a track log's free decay with the automatic window (and a drift baseline).

    A convenience over :func:`fit_decay` for logs: ``window="auto"`` (override
    with ``(start_s, stop_s)``), ``baseline="drift"`` because real logs drift.
    """
    if not isinstance(log, TrackLog):
        raise TypeError(f"fit_log takes a TrackLog, got {type(log).__name__}; use fit_decay for arrays")
    return fit_decay(log, channels=channels, n_modes=n_modes, n_real=n_real, baseline=baseline, window=window,
                     **kwargs)


# ---------------------------------------------------------------------------------------------
# Result assembly
# ---------------------------------------------------------------------------------------------

def _se(var: float) -> float:
    return float(math.sqrt(var)) if np.isfinite(var) and var >= 0 else math.inf


def _quad(g: np.ndarray, cov: np.ndarray) -> float:
    if not np.all(np.isfinite(cov)):
        return math.inf
    return float(g @ cov @ g)


def _assemble_result(Y, Yw, sig, t, dt, names, units, spec, sol, candidates, method, starts, win_method,
                     lags, alpha, meta) -> FitResult:
    n, C = Y.shape
    K, R, p, m = spec.n_modes, spec.n_real, spec.n_linear, spec.n_nonlinear
    T = n * dt
    theta = sol.theta.copy()
    Lw = sol.L.copy()
    # Sort the modes by damped frequency (theta pairs and the matching rows of L).
    order = np.argsort(theta[1:2 * K:2]) if K else np.array([], dtype=int)
    perm_theta = np.concatenate([np.ravel([[2 * k, 2 * k + 1] for k in order]).astype(int),
                                 np.arange(2 * K, m)]).astype(int)
    theta = theta[perm_theta]
    perm_lin = np.concatenate([np.ravel([[2 * k, 2 * k + 1] for k in order]).astype(int),
                               np.arange(2 * K, p)]).astype(int)
    Lw = Lw[perm_lin]
    L = Lw * sig[None, :]

    n_total = n * C
    n_params = spec.n_parameters(C)
    s2 = sol.cost / (n_total - n_params) if n_total > n_params else math.inf
    cov_w = varpro.full_covariance(theta, Lw, Yw, dt, spec, s2) if n_params else np.zeros((0, 0))
    scale = np.concatenate([np.ones(m)] + [np.full(p, sig[c]) for c in range(C)])
    cov = cov_w * np.outer(scale, scale) if n_params else cov_w
    cov_theta = cov[:m, :m]
    fisher_ok = bool(np.all(np.isfinite(np.diag(cov)))) if n_params else True

    def lin_index(i, c):
        return m + c * p + i

    Phi = design_matrix(theta, spec, n, dt)
    fitted = dot(Phi, L)
    resid = Y - fitted
    rss_c = np.sum(resid ** 2, axis=0)
    tss_c = np.sum((Y - Y.mean(axis=0)) ** 2, axis=0)
    r2_c = np.where(tss_c > 0, 1.0 - rss_c / np.where(tss_c > 0, tss_c, 1.0), np.where(rss_c == 0, 1.0, np.nan))
    rms_c = np.sqrt(rss_c / n)

    rules = RESOLUTION_RULES
    nyquist = math.pi / dt
    modes = []
    notes: list[str] = []
    for k in range(K):
        s_, w_ = float(theta[2 * k]), float(theta[2 * k + 1])
        c2 = cov_theta[2 * k:2 * k + 2, 2 * k:2 * k + 2]
        wn = math.hypot(s_, w_)
        var_s, var_w = c2[0, 0], c2[1, 1]
        g_wn = np.array([s_ / wn, w_ / wn])
        g_z = np.array([w_ ** 2 / wn ** 3, -s_ * w_ / wn ** 3])
        amp, amp_se, ph, ph_se = {}, {}, {}, {}
        snr = 0.0
        for c, name in enumerate(names):
            a, b = float(L[2 * k, c]), float(L[2 * k + 1, c])
            ia, ib = lin_index(2 * k, c), lin_index(2 * k + 1, c)
            cab = cov[np.ix_([ia, ib], [ia, ib])]
            A = math.hypot(a, b)
            amp[name] = A
            ph[name] = math.atan2(-b, a)
            if A > 0:
                amp_se[name] = _se(_quad(np.array([a / A, b / A]), cab))
                ph_se[name] = _se(_quad(np.array([b / A ** 2, -a / A ** 2]), cab))
            else:
                amp_se[name] = ph_se[name] = math.inf
            if amp_se[name] > 0:
                snr = max(snr, A / amp_se[name])
            elif A > 0:
                snr = math.inf
        se_w, se_s = _se(var_w), _se(var_s)
        fails = []
        if not sol.converged:
            fails.append("the fit did not converge")
        if w_ * T < 1e-3:
            fails.append("the mode collapsed to a non-oscillatory pair (omega_d -> 0)")
        if not np.all(np.isfinite(c2)):
            fails.append("the Fisher information is singular")
        if w_ * T < 2 * math.pi * rules["min_periods"]:
            fails.append(f"the window holds {w_ * T / (2 * math.pi):.2f} damped periods "
                         f"(< {rules['min_periods']})")
        if not se_w <= rules["max_rel_se_frequency"] * w_:
            fails.append(f"relative SE of the frequency {se_w / w_:.1%} (> {rules['max_rel_se_frequency']:.0%})")
        if not se_s <= rules["max_se_decay_over_wn"] * wn:
            fails.append(f"SE of the decay rate {se_s:.3g} 1/s (> {rules['max_se_decay_over_wn']:.0%} of omega_n "
                         f"= {rules['max_se_decay_over_wn'] * wn:.3g} 1/s)")
        if not snr >= rules["min_amplitude_snr"]:
            fails.append(f"amplitude/SE {snr:.2g} (< {rules['min_amplitude_snr']:g}) on every channel")
        if w_ > rules["max_nyquist_fraction"] * nyquist:
            fails.append("frequency near the Nyquist frequency")
        resolved = not fails
        note = "" if resolved else "not resolved: " + "; ".join(fails)
        modes.append(ModeEstimate(
            damped_frequency_rad_s=w_, damped_frequency_rad_s_se=se_w,
            frequency_hz=w_ / (2 * math.pi), frequency_hz_se=se_w / (2 * math.pi),
            decay_rate_per_s=s_, decay_rate_per_s_se=se_s,
            real_part_per_s=-s_, real_part_per_s_se=se_s,
            damping_ratio=s_ / wn, damping_ratio_se=_se(_quad(g_z, c2)),
            natural_frequency_rad_s=wn, natural_frequency_rad_s_se=_se(_quad(g_wn, c2)),
            amplitude=amp, amplitude_se=amp_se, phase_rad=ph, phase_rad_se=ph_se,
            resolved=resolved, note=note))
        if not resolved:
            notes.append(f"mode {k + 1} ({w_ / (2 * math.pi):.3g} Hz) {note}")

    reals = []
    for r in range(R):
        lam = float(theta[2 * K + r])
        se_l = _se(cov_theta[2 * K + r, 2 * K + r])
        amp, amp_se = {}, {}
        snr = 0.0
        for c, name in enumerate(names):
            g = float(L[2 * K + r, c])
            i = lin_index(2 * K + r, c)
            amp[name] = g
            amp_se[name] = _se(cov[i, i])
            if amp_se[name] > 0:
                snr = max(snr, abs(g) / amp_se[name])
        fails = []
        if not sol.converged:
            fails.append("the fit did not converge")
        if not np.isfinite(cov_theta[2 * K + r, 2 * K + r]):
            fails.append("the Fisher information is singular")
        if not se_l <= 0.1 * max(abs(lam), 1.0 / T):
            fails.append(f"SE of the rate {se_l:.3g} 1/s (> 10 % of max(|lambda|, 1/T))")
        if not snr >= rules["min_amplitude_snr"]:
            fails.append(f"amplitude/SE {snr:.2g} (< {rules['min_amplitude_snr']:g})")
        reals.append(RealTermEstimate(lam, se_l, -lam, se_l, amp, amp_se, not fails,
                                      "" if not fails else "not resolved: " + "; ".join(fails)))

    offset, offset_se, drift, drift_se = {}, {}, {}, {}
    if spec.n_baseline >= 1:
        for c, name in enumerate(names):
            i = 2 * K + R
            offset[name] = float(L[i, c])
            offset_se[name] = _se(cov[lin_index(i, c), lin_index(i, c)])
    if spec.n_baseline == 2:
        for c, name in enumerate(names):
            i = 2 * K + R + 1
            drift[name] = float(L[i, c])
            drift_se[name] = _se(cov[lin_index(i, c), lin_index(i, c)])

    h = int(min(lags, max(1, n // 5)))
    per = {}
    for c, name in enumerate(names):
        per[name] = ljung_box(resid[:, c], h)
    q_max = max(q for q, _ in per.values())
    p_min = min(pv for _, pv in per.values())
    white = all(pv >= alpha / C for _, pv in per.values())
    whiteness = WhitenessTest(statistic=q_max, p_value=min(1.0, p_min * C), lags=h, alpha=alpha, white=white,
                              per_channel=per)
    if not white:
        notes.append(f"residuals are not white (Ljung-Box Q = {q_max:.4g}, p = {min(1.0, p_min * C):.2g} < "
                     f"{alpha:g}, {h} lags): the Eq. 9 model does not explain all of the data, or the noise is "
                     f"coloured; the standard errors are then optimistic")
    if not white and method == "bic":
        notes.append("the number of modes was chosen by BIC, which assumes white noise: with non-white "
                     "residuals it tends to add modes; check the extra modes or fix n_modes")

    sv = starts.pencil.singular_values
    sv_norm = tuple(float(v) for v in (sv / sv[0] if sv.size and sv[0] > 0 else sv)[:12])
    if method == "bic":
        tried = ", ".join(f"K={c.n_modes}: {c.bic:.6g}" for c in candidates)
        order_note = f"K = {spec.n_modes} chosen by BIC (first local minimum; {tried})"
    else:
        order_note = f"K = {spec.n_modes} given by the caller"
    order_sel = OrderSelection(method, spec.n_modes, tuple(candidates), sv_norm, order_note)
    if spec.n_modes == 0:
        notes.append("no oscillatory mode found")
    if not sol.converged:
        notes.append(f"the nonlinear least squares stopped without meeting its convergence test "
                     f"({sol.n_iter} iterations)")

    return FitResult(
        modes=tuple(modes), real_terms=tuple(reals), channels=names, units=dict(units), baseline=spec.baseline,
        offset=offset, offset_se=offset_se, drift_per_s=drift, drift_per_s_se=drift_se,
        window=(float(t[0]), float(t[-1])), window_method=win_method, n_samples=n, sample_rate_hz=1.0 / dt,
        time_s=t.copy(), observed=Y, fitted_signal=fitted, residual=resid,
        residual_rms={c: float(rms_c[i]) for i, c in enumerate(names)},
        r_squared=float(np.nanmean(r2_c)), r_squared_per_channel={c: float(r2_c[i]) for i, c in enumerate(names)},
        whiteness=whiteness, order=order_sel, theta_names=spec.theta_names(), theta=theta,
        theta_covariance=cov_theta.copy(), converged=bool(sol.converged), n_iterations=int(sol.n_iter),
        notes=tuple(notes), source=meta["source"], speed_mps=meta["speed_mps"],
        castor_trail_m=meta["castor_trail_m"], _linear=L)
