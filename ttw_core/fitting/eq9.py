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
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..io.logs import SIGNALS, LogFormatError, TrackLog, check_time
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
from .noise import ARNoise, effective_fraction, fit_ar, whiten
from .whiteness import ljung_box
from .window import decay_window, noise_sigma, window_rows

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
DEFAULT_MAX_REAL = 2
# Weighted residual variance (1 = the estimated noise level) above which a start
# is retried from other starting points.
SUSPICIOUS_VARIANCE = 1.5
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
    """(window or None, method, note describing the automatic choice)."""
    if isinstance(win, str):
        if win == "full":
            return None, "full", ""
        if win == "auto":
            try:
                dw = decay_window(t, all_channels)
            except ValueError as exc:
                raise LogFormatError(f"automatic window failed: {exc}", field="window") from None
            return dw.bounds, "auto", dw.describe()
        raise ValueError(f"window must be None, 'auto' or (start_s, stop_s), got {win!r}")
    try:
        start, stop = (float(w) for w in win)
    except (TypeError, ValueError):
        raise ValueError(f"window must be None, 'auto' or (start_s, stop_s), got {win!r}") from None
    return (start, stop), "user", ""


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
# The fit: candidates, their validity, the order search
# ---------------------------------------------------------------------------------------------

def _bic(cost: float, n_total: int, n_params: int) -> float:
    return float(n_total * math.log(max(cost, 1e-300) / n_total) + n_params * math.log(n_total))


def _invalid_reason(sol, spec: ModelSpec, dt: float, T: float, n_total: int, n_channels: int,
                    automatic: bool = True) -> str:
    """Why a fitted candidate may not enter the order selection ("" when it may).

    With the number of modes given by the caller (``automatic=False``) a collapsed
    mode or one holding less than half a period is kept and reported unresolved.
    """
    if sol is None:
        return "the fit could not start (degenerate or infeasible starting values)"
    if not sol.converged:
        return f"the nonlinear least squares did not converge ({sol.n_iter} iterations)"
    K = spec.n_modes
    if K and np.max(sol.theta[1:2 * K:2]) >= RESOLUTION_RULES["max_nyquist_fraction"] * math.pi / dt:
        return (f"a mode at {np.max(sol.theta[1:2 * K:2]) / (2 * math.pi):.4g} Hz, at or above 90 % of the "
                f"Nyquist frequency")
    if not automatic:
        return ""
    if sol.collapsed:
        return "a mode collapsed to a non-oscillatory pair (omega_d -> 0): a real term, not a mode"
    lam = np.sort(sol.theta[2 * K:])
    if lam.size >= 2 and np.min(np.diff(lam)) * T < 0.1:
        return "two real terms coincide (a degenerate pair standing in for another term)"
    w = sol.theta[1:2 * K:2]
    if K and np.min(w) * T < math.pi:
        return (f"a mode at {np.min(w) / (2 * math.pi):.3g} Hz holds less than half a period in the window: "
                f"a non-oscillatory term, not a mode")
    if n_total <= spec.n_parameters(n_channels):
        return "more parameters than samples"
    return ""


@dataclass
class _Candidate:
    spec: ModelSpec
    sol: Any
    reason: str
    bic: float


def _best_real_start(resid: np.ndarray, Phi: np.ndarray, mask: np.ndarray, dt: float) -> float:
    """The rate lambda [1/s] whose e^{-lambda tau}, orthogonalised to the basis Phi, explains most of resid.

    Grid ``lambda T in {-3, -1, -0.3, 0.3, 1, 3, 10, 30, 100, 300}``: growing
    creep (capsize), slow and fast decays.
    """
    n = resid.shape[0]
    T = n * dt
    tau = np.arange(n) * dt
    best, arg = -1.0, 3.0 / T
    Q = None
    if Phi.shape[1]:
        Q, _ = np.linalg.qr(Phi * mask[:, None])
    for x in (-3.0, -1.0, -0.3, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0):
        col = np.exp(-(x / T) * tau) * mask
        if Q is not None:
            col = col - Q @ (Q.T @ col)
        nn = float(col @ col)
        if nn <= 1e-12 * n:
            continue
        gain = float(np.sum((col @ resid) ** 2)) / nn
        if gain > best:
            best, arg = gain, x / T
    return arg


def _fit_candidate(K, R, baseline, Yw, mask, dt, starts, done, seeds, n_total, automatic=True) -> _Candidate:
    """Fit (K modes, R real terms): from the pencil; also nested on the (K-1, R) and (K, R-1) fits and
    a seed (an earlier fit of the same shape) when the first start is invalid or no better than its parents.
    Keeps the lowest-cost valid solution."""
    spec = ModelSpec(K, R, baseline)
    n, C = Yw.shape
    T = n * dt
    parents = [done.get((K - 1, R)), done.get((K, R - 1))]
    parent_cost = min((p.sol.cost for p in parents if p is not None and not p.reason), default=math.inf)
    trials = []
    if (K, R) in seeds:
        trials.append(np.asarray(seeds[(K, R)], dtype=float))
    trials.append(starts.theta(K, R))
    p = done.get((K - 1, R))
    if K >= 1 and p is not None and p.sol is not None:
        trials.append(_nested_start(p.sol, p.spec, Yw, dt, K))
    p = done.get((K, R - 1))
    if R >= 1 and p is not None and p.sol is not None:
        th = p.sol.theta
        Phi = design_matrix(th, p.spec, n, dt)
        lam = _best_real_start(p.sol.residual, Phi, mask, dt)
        trials.append(np.concatenate([th, [lam]]))
    if K >= 1:
        trials.append(starts.fft_theta(K, R))
    best = None
    for i, th0 in enumerate(trials):
        # A valid fit no worse than its parents is kept; otherwise the next start is tried.
        if i >= 1 and best is not None and not best.reason and best.sol.cost <= parent_cost * (1 + 1e-9):
            break
        sol = varpro.solve(Yw, dt, spec, th0, mask=mask)
        reason = _invalid_reason(sol, spec, dt, T, n_total, C, automatic)
        cand = _Candidate(spec, sol, reason, _bic(sol.cost, n_total, spec.n_parameters(C)) if sol else math.inf)
        if best is None or (best.reason and not reason) or \
                (bool(best.reason) == bool(reason) and sol is not None and
                 (best.sol is None or sol.cost < best.sol.cost)):
            best = cand
    return best


def _search(Yw, mask, dt, baseline, Ks, Rs, starts, seeds=None, automatic=True):
    """Fit every (K, R) in turn (K ascending; for each K every R) and choose by BIC among valid fits.

    The search over K stops at the first K whose best valid BIC is above that of K - 1
    (first local minimum). Returns (chosen (K, R) or None, {(K, R): _Candidate}).
    """
    seeds = seeds or {}
    n_total = int(mask.sum()) * Yw.shape[1]
    done: dict[tuple[int, int], _Candidate] = {}
    best_prev = None
    for K in Ks:
        best_k = None
        for R in Rs:
            cand = _fit_candidate(K, R, baseline, Yw, mask, dt, starts, done, seeds, n_total, automatic)
            done[(K, R)] = cand
            if not cand.reason and (best_k is None or cand.bic < best_k.bic):
                best_k = cand
        if best_prev is not None and best_k is not None and best_k.bic > best_prev.bic:
            break
        if best_k is not None and (best_prev is None or best_k.bic < best_prev.bic):
            best_prev = best_k
    valid = [(c.bic, key) for key, c in done.items() if not c.reason]
    if not valid:
        return None, done
    chosen = min(valid)[1]
    # Structure left in the residual (quantisation of a slow signal, noise colour beyond the noise
    # model) makes N ln(RSS/N) reward extra modes: rescore with the effective sample size of the
    # chosen fit's residual, BIC = N_eff ln(RSS/N) + P ln N_eff.
    frac = effective_fraction(done[chosen].sol.residual, mask > 0)
    if frac < 1.0:
        C = Yw.shape[1]
        for c in done.values():
            if c.sol is not None:
                c.bic = _bic_eff(c.sol.cost, n_total, c.spec.n_parameters(C), frac)
        chosen = min((c.bic, key) for key, c in done.items() if not c.reason)[1]
    if automatic:
        chosen = _prune_unresolved(chosen, done, Yw, mask, dt)
    return chosen, done


def _unresolved_modes(cand: _Candidate, Yw, mask, dt) -> int:
    """How many modes of a candidate fail the "not resolved" rule's tests (c) or (e) (see :func:`fit_decay`)."""
    sol, spec = cand.sol, cand.spec
    n, C = Yw.shape
    K, m, p = spec.n_modes, spec.n_nonlinear, spec.n_linear
    n_total = int(mask.sum()) * C
    s2 = sol.cost / max(n_total - spec.n_parameters(C), 1)
    cov = varpro.full_covariance(sol.theta, sol.L, Yw, dt, spec, s2, mask=mask)
    rules = RESOLUTION_RULES
    bad = 0
    for k in range(K):
        w_ = float(sol.theta[2 * k + 1])
        se_w = _se(cov[2 * k + 1, 2 * k + 1])
        snr = 0.0
        for c in range(C):
            a, b = float(sol.L[2 * k, c]), float(sol.L[2 * k + 1, c])
            A = math.hypot(a, b)
            idx = [m + c * p + 2 * k, m + c * p + 2 * k + 1]
            if A > 0:
                snr = max(snr, A / max(_se(_quad(np.array([a / A, b / A]), cov[np.ix_(idx, idx)])), 1e-300))
        # Only what says the data do not show the mode at all: its frequency undetermined (c) or its
        # amplitude insignificant (e). A real but heavily damped mode may fail (d) alone and is kept.
        ok = se_w <= rules["max_rel_se_frequency"] * w_ and snr >= rules["min_amplitude_snr"]
        bad += not ok
    return bad


def _prune_unresolved(chosen, done, Yw, mask, dt):
    """Structure the noise model does not capture (quantisation of a slow, small signal) can make BIC
    add modes that the data do not show. When the chosen fit has u modes with an undetermined frequency
    or an insignificant amplitude, the best valid fit with u fewer modes is taken instead (at most twice)."""
    for _ in range(2):
        u = _unresolved_modes(done[chosen], Yw, mask, dt)
        if u == 0:
            break
        alts = [(c.bic, key) for key, c in done.items() if not c.reason and key[0] == chosen[0] - u]
        if not alts:
            break
        chosen = min(alts)[1]
    return chosen


def _bic_eff(cost: float, n_total: int, n_params: int, frac: float) -> float:
    n_eff = max(frac * n_total, n_params + 1.0)
    return float(n_eff * math.log(max(cost, 1e-300) / n_total) + n_params * math.log(n_eff))


def _order_candidates(done) -> list[OrderCandidate]:
    out = []
    for (K, R), c in done.items():
        out.append(OrderCandidate(K, c.bic, math.inf if c.sol is None else c.sol.cost,
                                  c.spec.n_parameters(1), bool(c.sol is not None and c.sol.converged),
                                  n_real=R, rejected=c.reason))
    return out


def fit_decay(signal_or_log, *, time_s=None, channels: Sequence[str] | None = None, n_modes: int | None = None,
              n_real: int | None = None, baseline: str = "offset", window=None, max_modes: int = DEFAULT_MAX_MODES,
              max_real: int = DEFAULT_MAX_REAL, noise_model: str = "ar", lags: int = DEFAULT_LAGS,
              alpha: float = DEFAULT_ALPHA) -> FitResult:
    """Fit Eq. 9 (K damped modes + R real terms + baseline) to a free decay.

    Parameters
    ----------
    signal_or_log : a :class:`~ttw_core.io.TrackLog`; or an (n,) / (n, C) array;
        or a mapping name -> (n,) array. Values in SI (rad, N m). NaN samples
        inside the window are masked (left out of the fit) and listed in ``notes``.
    time_s : (n,) uniformly spaced sample times [s]; required for arrays.
    channels : channels to fit jointly (shared poles). Default: every angle
        channel of a log (delta and phi_l together when both exist); every
        column of an array (names ``signal`` or ``channel_i`` unless given here).
    n_modes : K; None chooses it automatically (order selection below).
    n_real : R, real (non-oscillatory) exponential terms: the capsize root
        (growing or decaying) and fast real roots; None chooses 0..``max_real``.
    baseline : ``"offset"`` (default), ``"drift"`` (offset + linear trend) or ``"none"``.
    window : ``(start_s, stop_s)``; ``"auto"`` for :func:`ttw_core.fitting.window.decay_window`
        (impulse detection from ``steer_torque`` when present, else from the
        steer rate); None means ``"auto"`` for a TrackLog and the whole record for arrays.
    max_modes, max_real : largest K and R tried by the automatic selection.
    noise_model : ``"ar"`` (default): an AR(p) noise model, p chosen from the
        residuals (0 = white), and the fit repeated on the prewhitened record
        (:mod:`.noise`: why); ``"white"``: ordinary least squares.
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
    ``omega_k = omega_nk sqrt(1 - zeta_k^2)``, plus the real roots of the
    vehicle (a non-oscillatory term is a real term, never a 0 Hz mode).
    Channels are weighted by their noise level (robust second-difference
    estimate, then the residual RMS).

    **Order selection.** Every (K, R) with K = 0, 1, ... and R = 0..``max_real``
    is fitted (starts: the matrix pencil, the (K-1, R) fit plus a greedy mode,
    the (K, R-1) fit plus a greedy real term, periodogram peaks) and scored by
    BIC = ``N ln(RSS/N) + P ln N`` (N finite samples over all channels, RSS
    noise-weighted, P all free parameters). A fit is a candidate only if it
    converged, no mode collapsed to a real pair, no two real terms coincide,
    every mode holds at least half a period in the window, and every damped
    frequency is below 90 % of the Nyquist frequency; the rejected fits are listed in ``order.candidates``
    with the reason. The search over K stops at the first local minimum of
    the best valid BIC. The valid fits are then rescored with the effective
    sample size of the chosen fit's residual, ``N_eff ln(RSS/N) + P ln N_eff``
    (Geyer's initial positive sequence; N_eff = N for white residuals), so that
    structure left in the residual (quantisation of a small, slow signal) does
    not buy extra modes; the lowest is chosen. If it holds modes with an
    undetermined frequency (rule c) or an insignificant amplitude (rule e),
    the best valid fit with that many fewer modes is taken instead. If no fit
    is valid, the result has ``converged=False`` and the reason in ``notes``.
    With the AR noise model the selection is repeated on the prewhitened
    record (orders next to the first choice), where BIC's white-noise
    assumption holds.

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

    **Standard errors** are ``s^2 (J^T J)^-1`` of the (prewhitened) joint fit,
    propagated by the delta method: under the AR noise model they hold for
    coloured noise. When the (prewhitened) residual still fails Ljung-Box, the
    covariance is multiplied by ``N / N_eff`` of that residual, and a note says so. **Whiteness:** Ljung-Box on each channel's (prewhitened)
    residual with h lags: white when every ``p >= alpha / C``. Not white means
    the model does not explain the data (unmodelled dynamics, nonlinear
    damping, forcing inside the window) or the noise model is too simple.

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
    if n_real is not None and (int(n_real) != n_real or n_real < 0):
        raise ValueError(f"n_real must be None or an integer >= 0, got {n_real!r}")
    if int(max_modes) != max_modes or max_modes < 1:
        raise ValueError(f"max_modes must be an integer >= 1, got {max_modes!r}")
    if int(max_real) != max_real or max_real < 0:
        raise ValueError(f"max_real must be an integer >= 0, got {max_real!r}")
    if noise_model not in ("ar", "white"):
        raise ValueError(f"noise_model must be 'ar' or 'white', got {noise_model!r}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if int(lags) != lags or lags < 1:
        raise ValueError(f"lags must be an integer >= 1, got {lags!r}")
    t_all, data, units, win, all_channels, meta = _inputs(signal_or_log, time_s, channels, window)
    check_time(t_all)
    win_range, win_method, win_note = _resolve_window(t_all, all_channels, win)
    i0, i1, bad_rows = window_rows(t_all, data, win_range)
    t = t_all[i0:i1]
    dt = check_time(t)
    names = tuple(data)
    Y = np.column_stack([np.asarray(data[c], dtype=float)[i0:i1] for c in names])
    n, C = Y.shape
    valid = np.all(np.isfinite(Y), axis=1)
    mask = valid.astype(float)
    notes: list[str] = []
    if win_note:
        notes.append(win_note)
    if bad_rows.size:
        notes.append(_dropout_note(bad_rows, t_all, Y, names, valid, i0))
    Y0 = np.where(valid[:, None], Y, 0.0)
    Yfill = np.column_stack([np.interp(np.arange(n), np.flatnonzero(valid), Y[valid, c]) for c in range(C)]) \
        if bad_rows.size else Y

    # Channel weights: robust noise level first, residual RMS after the fit.
    sig = np.array([noise_sigma(Y[valid, c]) for c in range(C)])
    spread = np.array([np.std(Y[valid, c]) for c in range(C)])
    sig = np.where(sig > 1e-9 * np.maximum(spread, 1e-300), sig, np.where(spread > 0, spread * 1e-3, 1.0))

    Ks = [int(n_modes)] if n_modes is not None else list(range(0, int(max_modes) + 1))
    Rs = [int(n_real)] if n_real is not None else list(range(0, int(max_real) + 1))
    k_top, r_top = max(Ks), max(Rs)
    nb = {"none": 0, "offset": 1, "drift": 2}[baseline]
    starts = _Starts(Yfill / sig, dt, 2 * k_top + r_top + nb + 2, baseline)

    Yw = Y0 / sig
    auto_k = n_modes is None
    chosen, done = _search(Yw, mask, dt, baseline, Ks, Rs, starts, automatic=auto_k)
    ar_models = [ARNoise((), 1.0, 1.0)] * C
    Zw, zmask, whitened = Yw, mask, False
    if chosen is not None and noise_model == "ar":
        res = done[chosen].sol.residual
        ar_models = [fit_ar(res[:, c], valid) for c in range(C)]
        if any(m.order for m in ar_models):
            Zw, vz = whiten(Yw, ar_models, valid)
            zmask = vz.astype(float)
            seeds = {key: c.sol.theta for key, c in done.items() if c.sol is not None}
            # Only the orders next to the white-noise choice are refitted (from their white fits).
            Kw = [k for k in Ks if abs(k - chosen[0]) <= 1]
            chosen_w, done_w = _search(Zw, zmask, dt, baseline, Kw, Rs, starts, seeds=seeds, automatic=auto_k)
            if chosen_w is not None:
                chosen, done, whitened = chosen_w, done_w, True
            else:
                notes.append("the fit on the prewhitened record found no valid order; the white-noise fit is "
                             "reported and its standard errors assume white noise")
                Zw, zmask, ar_models = Yw, mask, [ARNoise((), 1.0, 1.0)] * C
    candidates = _order_candidates(done)
    if chosen is None:
        # Nothing valid: report the lowest-BIC attempt, not converged, with the reasons.
        tried = [(c.bic, key) for key, c in done.items() if c.sol is not None]
        reasons = "; ".join(f"K={K}, R={R}: {c.reason}" for (K, R), c in done.items())
        if not tried:
            raise RuntimeError(f"the nonlinear fit could not start for any order ({reasons})")
        chosen = min(tried)[1]
        notes.append(f"no order gave a valid fit, so none is reported as converged ({reasons})")
    cand = done[chosen]
    spec, sol = cand.spec, cand.sol
    valid_fit = not cand.reason

    # Multi-channel: re-weight by the residual RMS and refine (twice).
    if C > 1 and valid_fit:
        nv = float(zmask.sum())
        for _ in range(2):
            dof = max(nv - spec.n_linear - spec.n_nonlinear / C, 1.0)
            rms_w = np.sqrt(np.sum(sol.residual ** 2, axis=0) / dof)
            rms_w = np.where(rms_w > 0, rms_w, 1.0)
            sig = sig * rms_w
            Yw = Y0 / sig
            Zw = Zw / rms_w
            new = varpro.solve(Zw, dt, spec, sol.theta, mask=zmask)
            if new is None or _invalid_reason(new, spec, dt, n * dt, int(zmask.sum()) * C, C, auto_k):
                break
            sol = new
    method = "bic" if (n_modes is None or n_real is None) else "fixed"
    return _assemble_result(Y, valid, sig, t, dt, names, units, spec, sol, valid_fit, candidates, method,
                            starts, win_method, lags, alpha, meta, notes, ar_models if whitened else None,
                            Zw, zmask)


def _dropout_note(bad_rows, t_all, Y, names, valid, i0) -> str:
    rows = bad_rows.tolist()
    shown = ", ".join(f"{r} (t = {t_all[r]:.4g} s)" for r in rows[:5]) + (", ..." if len(rows) > 5 else "")
    cols = [names[c] for c in range(Y.shape[1]) if np.any(~np.isfinite(Y[:, c]))]
    return (f"{len(rows)} sample row(s) with NaN/inf in {', '.join(cols)} inside the window were masked "
            f"(left out of the fit): rows {shown}")


def fit_log(log: TrackLog, *, channels: Sequence[str] | None = None, n_modes: int | None = None,
            n_real: int | None = None, baseline: str = "drift", window="auto", **kwargs) -> FitResult:
    """Fit a track log's free decay with the automatic window (and a drift baseline).

    A convenience over :func:`fit_decay` for logs: ``window="auto"`` (override
    with ``(start_s, stop_s)``), ``baseline="drift"`` because real logs drift,
    every angle channel jointly (shared poles), real terms and the AR noise
    model chosen automatically.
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


def _assemble_result(Y, valid, sig, t, dt, names, units, spec, sol, valid_fit, candidates, method, starts,
                     win_method, lags, alpha, meta, notes, ar_models, Zw, zmask) -> FitResult:
    """The FitResult of a (possibly prewhitened) weighted fit ``sol`` of ``Zw`` (rows ``zmask``).

    With an AR noise model the fitted linear coefficients belong to the filtered
    basis ``Phi_f = Phi D_c`` of each channel; the coefficients of the record
    itself are ``D_c^-1`` times them (``D_c`` from the filtered basis, exact for
    exponentials), and so is their covariance (the dependence of ``D_c`` on the
    poles is neglected: it is second order).
    """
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

    n_valid = int(zmask.sum())
    n_total = n_valid * C
    n_params = spec.n_parameters(C)
    s2 = sol.cost / (n_total - n_params) if n_total > n_params else math.inf
    cov_w = varpro.full_covariance(theta, Lw, Zw, dt, spec, s2, mask=zmask) if n_params else np.zeros((0, 0))
    Phi = design_matrix(theta, spec, n, dt)
    if ar_models is not None and p:
        G = np.eye(m + p * C)
        for c, ar in enumerate(ar_models):
            Phi_f = Phi.copy()
            for j, a in enumerate(ar.coefficients, start=1):
                Phi_f[j:] -= a * Phi[:-j]
            q = max(ar.order, 1)
            D = np.linalg.lstsq(Phi[q:], Phi_f[q:], rcond=None)[0]
            if np.linalg.cond(D) < 1e10:
                Dinv = np.linalg.inv(D)
                Lw[:, c] = Dinv @ Lw[:, c]
            else:
                # The filter (nearly) annihilates a term (a root of the AR polynomial on a pole): its
                # coefficient comes from the record itself, by least squares with the poles fixed.
                Dinv = np.linalg.pinv(D, rcond=1e-10)
                yc = np.where(valid, Y[:, c], 0.0) / sig[c]
                Lw[:, c] = np.linalg.lstsq(Phi * valid[:, None], yc, rcond=None)[0]
            sl = slice(m + c * p, m + (c + 1) * p)
            G[sl, sl] = Dinv
        if n_params:
            # Undetermined directions carry inf variances: transform the finite part, keep the infs
            # (a coefficient mixed with an undetermined one stays undetermined).
            bad = ~np.isfinite(np.diag(cov_w))
            fin = np.where(np.isfinite(cov_w), cov_w, 0.0)
            fin[bad, :] = 0.0
            fin[:, bad] = 0.0
            cov_w = G @ fin @ G.T
            Ga = np.abs(G)
            spread = ((Ga > 1e-6 * Ga.max(axis=1, keepdims=True)) @ bad.astype(float)) > 0
            cov_w[np.diag_indices_from(cov_w)] = np.where(spread, np.inf, np.diag(cov_w))
    L = Lw * sig[None, :]
    scale = np.concatenate([np.ones(m)] + [np.full(p, sig[c]) for c in range(C)])
    cov = cov_w * np.outer(scale, scale) if n_params else cov_w
    cov_theta = cov[:m, :m]

    def lin_index(i, c):
        return m + c * p + i

    fitted = dot(Phi, L)
    resid = np.where(valid[:, None], Y - fitted, np.nan)
    rv = resid[valid]
    Yv = Y[valid]
    rss_c = np.sum(rv ** 2, axis=0)
    tss_c = np.sum((Yv - Yv.mean(axis=0)) ** 2, axis=0)
    r2_c = np.where(tss_c > 0, 1.0 - rss_c / np.where(tss_c > 0, tss_c, 1.0), np.where(rss_c == 0, 1.0, np.nan))
    rms_c = np.sqrt(rss_c / max(len(rv), 1))

    notes = list(notes)
    # Whiteness of what the noise model leaves: the prewhitened residual when an AR model was used.
    wres = sol.residual
    keep = zmask > 0
    h = int(min(lags, max(1, int(keep.sum()) // 5)))
    per = {}
    for c, name in enumerate(names):
        per[name] = ljung_box(wres[keep, c], h)
    q_max = max(q for q, _ in per.values())
    p_min = min(pv for _, pv in per.values())
    white = all(pv >= alpha / C for _, pv in per.values())
    whiteness = WhitenessTest(statistic=q_max, p_value=min(1.0, p_min * C), lags=h, alpha=alpha, white=white,
                              per_channel=per)
    if ar_models is not None:
        notes.append("noise model: " + "; ".join(f"{c} {ar.describe()}" for c, ar in zip(names, ar_models))
                     + ": the poles and their standard errors come from the prewhitened record (GLS)")
    if not white:
        # What the noise model leaves is still correlated: inflate the covariance by N / N_eff of it.
        frac = effective_fraction(wres, keep)
        what = "prewhitened " if ar_models is not None else ""
        notes.append(f"the {what}residuals are not white (Ljung-Box Q = {q_max:.4g}, p = {min(1.0, p_min * C):.2g}"
                     f" < {alpha:g}, {h} lags): the Eq. 9 model does not explain all of the data, or the noise "
                     f"is coloured beyond the noise model; the standard errors are inflated by "
                     f"sqrt(N / N_eff) = {1 / math.sqrt(frac):.2f} (N_eff from the residual's autocorrelation)")
        cov = cov / frac
        cov_theta = cov[:m, :m]

    rules = RESOLUTION_RULES
    nyquist = math.pi / dt
    modes = []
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
        if not valid_fit:
            fails.append("no valid fit (see notes)")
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
        if not valid_fit:
            fails.append("no valid fit (see notes)")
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

    sv = starts.pencil.singular_values
    sv_norm = tuple(float(v) for v in (sv / sv[0] if sv.size and sv[0] > 0 else sv)[:12])
    if method == "bic":
        tried = ", ".join(f"K={c.n_modes} R={c.n_real}: " + (f"{c.bic:.6g}" if not c.rejected else "rejected")
                          for c in candidates)
        order_note = (f"K = {spec.n_modes} modes and R = {spec.n_real} real terms chosen by BIC among the valid "
                      f"fits ({tried})")
    else:
        order_note = f"K = {spec.n_modes}, R = {spec.n_real} given by the caller"
    order_sel = OrderSelection(method, spec.n_modes, tuple(candidates), sv_norm, order_note, n_real=spec.n_real)
    if spec.n_modes == 0:
        notes.append("no oscillatory mode found")
    if not valid_fit:
        notes.append(f"the fit is not valid: {next((c.rejected for c in candidates if c.n_modes == spec.n_modes and c.n_real == spec.n_real), '')}")

    return FitResult(
        modes=tuple(modes), real_terms=tuple(reals), channels=names, units=dict(units), baseline=spec.baseline,
        offset=offset, offset_se=offset_se, drift_per_s=drift, drift_per_s_se=drift_se,
        window=(float(t[0]), float(t[-1])), window_method=win_method, n_samples=n, sample_rate_hz=1.0 / dt,
        time_s=t.copy(), observed=Y, fitted_signal=fitted, residual=resid,
        residual_rms={c: float(rms_c[i]) for i, c in enumerate(names)},
        r_squared=float(np.nanmean(r2_c)), r_squared_per_channel={c: float(r2_c[i]) for i, c in enumerate(names)},
        whiteness=whiteness, order=order_sel, theta_names=spec.theta_names(), theta=theta,
        theta_covariance=cov_theta.copy(), converged=bool(valid_fit), n_iterations=int(sol.n_iter),
        notes=tuple(notes), source=meta["source"], speed_mps=meta["speed_mps"],
        castor_trail_m=meta["castor_trail_m"], _linear=L)
