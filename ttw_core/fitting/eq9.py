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

Modules: :mod:`.inputs` (the record, the window, the block-averaged search
record), :mod:`.starts` (starting values), :mod:`.order` (which fits compete,
the choice of K and R), :mod:`.rules` (the "not resolved" rule),
:mod:`.assemble` (covariance, whiteness and the :class:`FitResult`),
:mod:`.quantisation` (the mean bias of readings whose noise is below an ADC step).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from ..io.logs import TrackLog, check_time
from . import varpro
from .assemble import Solved, assemble_result
from .basis import ModelSpec, design_matrix
from .inputs import (
    SEARCH_RATE_HZ,
    block_average,
    check_options,
    decimation_factor,
    dropout_note,
    fit_inputs,
    resolve_window,
)
from .noise import fit_ar, whiten
from .quantisation import MAX_CORRECTED_NOISE_STEPS, detect_step, expected_reading, noise_sd_mle
from .order import (invalid_reason, order_candidates, representatives, select_order, unresolved_modes,
                    with_real_terms)
from .result import FitResult
from .rules import RESOLUTION_RULES
from .starts import StartValues
from .window import noise_sigma, window_rows

__all__ = ["fit_decay", "fit_log", "RESOLUTION_RULES"]

DEFAULT_MAX_MODES = 4
DEFAULT_MAX_REAL = 2
DEFAULT_LAGS = 20
DEFAULT_ALPHA = 0.01
#: Valid orders of the search tried in turn (by BIC) when the refit of the chosen one on the record is not valid.
MAX_REFIT_TRIES = 3
#: Fixed-point rounds of the quantisation-bias correction (:func:`_debias_quantisation`).
QUANTISATION_ITERATIONS = 3


def fit_decay(signal_or_log, *, time_s=None, channels: Sequence[str] | None = None, n_modes: int | None = None,
              n_real: int | None = None, baseline: str = "offset", window=None, max_modes: int = DEFAULT_MAX_MODES,
              max_real: int = DEFAULT_MAX_REAL, noise_model: str = "ar", lags: int = DEFAULT_LAGS,
              alpha: float = DEFAULT_ALPHA, search_rate_hz: float | None = None,
              quantisation_correction: bool = True, real_terms: str = "bic",
              robust_intervals: bool = True) -> FitResult:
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
    search_rate_hz : when given, the order search runs on the record block-averaged
        down to at least this rate [Hz] (:func:`~ttw_core.fitting.inputs.block_average`:
        the same poles, q times fewer samples), and only the chosen order is
        refitted on the record itself, from which every estimate and standard error
        comes. Use it only when every mode lies far below ``search_rate_hz / 2``;
        :func:`fit_log` uses 200 Hz (the TTW's modes lie below 15 Hz, Fig. 14).
        None (default): the search runs on the record itself.
    real_terms : how R is chosen when ``n_real`` is None: ``"bic"`` (default: the
        BIC's choice among the valid fits of each K) or ``"all_valid"`` (the largest R
        whose fit is valid: real terms as nuisance terms, the default of
        :func:`fit_log`, because a vehicle's real roots are in a track log's response;
        :func:`~ttw_core.fitting.order.with_real_terms` gives the evidence).
    quantisation_correction : when True (default), channels whose readings lie on a
        uniform grid (an ADC) with noise below one step are refitted on the readings
        less their mean quantisation bias (:func:`_debias_quantisation`,
        :mod:`.quantisation`), and a note says so.
    robust_intervals : when True (default), a real term the data barely show (its
        amplitudes' Wald statistic below ``sqrt(ln n)``) widens the modes' standard
        errors to the union of their intervals over the rates the data do not reject
        (:mod:`.weakid`, Andrews & Cheng 2012), and a note says so; False keeps the
        Wald standard errors at the estimate. The "not resolved" rule reads the
        Wald errors either way (whether the data show a mode is a matter of their
        information about it; how well its value is known, of the reported errors).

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
    converged (a stall at a statistically flat optimum counts:
    :data:`~ttw_core.fitting.varpro.STALL_CHI2`), no mode collapsed to a real pair, no two real terms coincide,
    every mode holds at least half a period in the window, and every damped
    frequency is below 90 % of the Nyquist frequency; the rejected fits are listed in ``order.candidates``
    with the reason. The search over K stops at the first local minimum of
    the best valid BIC. The valid fits are then rescored with the effective
    sample size of the chosen fit's residual, ``N_eff ln(RSS/N) + P ln N_eff``
    (Geyer's initial positive sequence; N_eff = N for white residuals), so that
    structure left in the residual (quantisation of a small, slow signal) does
    not buy extra modes; the lowest is chosen. If no fit is valid, the
    result has ``converged=False`` and the reason in ``notes``. With the AR
    noise model the selection is repeated on the prewhitened record (orders
    from one below to one above the first choice), where BIC's white-noise
    assumption holds.

    **Refit.** The chosen order is fitted again on the record itself (white
    noise first, then prewhitened by the AR model of that fit's residual); when that
    refit is not valid, the next valid orders of the search by BIC are tried.
    Modes of the refit that the data do not show (amplitude below 5 standard
    errors, or frequency known to no better than 50 %:
    :func:`~ttw_core.fitting.rules.shows_mode`) are dropped by taking the best
    valid order with that many fewer modes. A mode with a significant amplitude
    but a frequency known only to, say, 10 % is kept and reported unresolved:
    dropping it would leave its early energy to bias the other modes.

    **"Not resolved" rule** (:mod:`.rules`). A mode is reported ``resolved=True`` only if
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
    covariance is multiplied by ``N / N_eff`` of that residual, and a note says so.
    When a real term is weakly identified, the modes' standard errors are those of
    the union interval of :mod:`.weakid` (``robust_intervals``).
    **Whiteness:** Ljung-Box on each channel's (prewhitened)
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
    check_options(n_modes, n_real, baseline, max_modes, max_real, noise_model, lags, alpha, real_terms)
    t_all, data, units, win, all_channels, meta = fit_inputs(signal_or_log, time_s, channels, window)
    check_time(t_all)
    win_range, win_method, win_note = resolve_window(t_all, all_channels, win)
    i0, i1, bad_rows = window_rows(t_all, data, win_range)
    t = t_all[i0:i1]
    dt = check_time(t)
    names = tuple(data)
    Y = np.column_stack([np.asarray(data[c], dtype=float)[i0:i1] for c in names])
    valid = np.all(np.isfinite(Y), axis=1)
    notes = [win_note] if win_note else []
    if bad_rows.size:
        notes.append(dropout_note(bad_rows, t_all, Y, names))
    sig = _channel_weights(Y, valid)
    Y0 = np.where(valid[:, None], Y, 0.0)

    Ks = [int(n_modes)] if n_modes is not None else list(range(0, int(max_modes) + 1))
    Rs = [int(n_real)] if n_real is not None else list(range(0, int(max_real) + 1))
    auto_k = n_modes is None
    q = decimation_factor(dt, Y.shape[0], search_rate_hz) if search_rate_hz else 1
    coarse = block_average(Y0 / sig, valid, dt, q)
    starts = StartValues(_filled(coarse.Y, coarse.mask > 0), coarse.dt,
                         2 * max(Ks) + max(Rs) + {"none": 0, "offset": 1, "drift": 2}[baseline] + 2, baseline)
    found = select_order(coarse.Y, coarse.mask > 0, coarse.dt, baseline, Ks, Rs, starts, noise_model, auto_k,
                         real_terms)
    notes += found.notes
    fit, refit_notes = _refit(found, Y0, valid, sig, dt, noise_model, auto_k)
    notes += refit_notes
    Y_fit = Y
    if fit.valid and quantisation_correction:
        fit, Y_fit, q_note = _debias_quantisation(fit, Y, valid, sig, dt, names, noise_model, auto_k)
        notes += q_note
    method = "bic" if (n_modes is None or n_real is None) else "fixed"
    search_note = "" if q == 1 else f" on the record block-averaged over {q} samples ({1 / coarse.dt:.4g} Hz)"
    if n_real is None and real_terms == "all_valid":
        search_note += ", R then raised to every real term with a valid fit (real_terms='all_valid')"
    res = assemble_result(fit, Y_fit, valid, t, dt, names, units, order_candidates(found.done), method,
                          starts.pencil.singular_values, win_method, lags, alpha, meta, notes, search_note,
                          robust_intervals)
    if Y_fit is not Y:
        res = dataclasses.replace(res, observed=Y, residual=np.where(valid[:, None], Y - res.fitted_signal, np.nan))
    return res


def _debias_quantisation(fit: Solved, Y, valid, sig, dt, names, noise_model: str, automatic: bool):
    """Refit the chosen order on the readings less their quantisation bias (:mod:`.quantisation`).

    Channels on a uniform grid whose noise (:func:`~ttw_core.fitting.quantisation.noise_sd_mle`) is below
    ``MAX_CORRECTED_NOISE_STEPS`` steps get ``q - (E[q | mu_hat] - mu_hat)``, ``mu_hat`` the current fit;
    ``QUANTISATION_ITERATIONS`` rounds. Returns (fit, corrected record, notes); the input fit and record
    when no channel needs it or a refit is not valid.
    """
    quant = [detect_step(Y[valid, c]) for c in range(Y.shape[1])]
    if not any(quant):
        return fit, Y, []
    n = Y.shape[0]
    spec, cur, Yc = fit.spec, fit, Y
    used: dict[int, float] = {}
    for it in range(QUANTISATION_ITERATIONS):
        Phi = design_matrix(cur.sol.theta, spec, n, dt)
        coef = np.linalg.lstsq(Phi[valid], Y[valid], rcond=None)[0]
        mu = Phi @ coef
        Ynew = Y.copy()
        for c, qz in enumerate(quant):
            if qz is None:
                continue
            s = noise_sd_mle(Y[valid, c], mu[valid, c], qz)
            if it == 0 and s >= MAX_CORRECTED_NOISE_STEPS * qz.step:
                continue
            if it > 0 and c not in used:
                continue
            used[c] = s / qz.step
            Ynew[:, c] = Y[:, c] - (expected_reading(mu[:, c], qz, s) - mu[:, c])
        if not used:
            return fit, Y, []
        new, _ = _fit_on_record(spec, cur.sol.theta, np.where(valid[:, None], Ynew, 0.0), valid, sig, dt,
                                noise_model, automatic)
        if new is None:
            break
        cur, Yc = new, Ynew
    if cur is fit:
        return fit, Y, []
    what = ", ".join(f"{names[c]} (step {quant[c].step:.3g}, noise {used[c]:.2f} steps)" for c in sorted(used))
    return cur, Yc, [f"quantisation: the readings' mean bias E[q | mu] - mu removed before the fit on {what}"]


def _channel_weights(Y: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(C,) robust noise level of each channel (second differences, :func:`~ttw_core.fitting.window.noise_sigma`:
    grouped per step on an ADC's readings), guarded against noise-free records."""
    C = Y.shape[1]
    sig = np.array([noise_sigma(Y[valid, c]) for c in range(C)])
    spread = np.array([np.std(Y[valid, c]) for c in range(C)])
    return np.where(sig > 1e-9 * np.maximum(spread, 1e-300), sig, np.where(spread > 0, spread * 1e-3, 1.0))


def _filled(Y: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Invalid rows linearly interpolated (for the matrix pencil's starting values only)."""
    if valid.all() or not valid.any():
        return Y
    idx = np.arange(Y.shape[0])
    return np.column_stack([np.interp(idx, idx[valid], Y[valid, c]) for c in range(Y.shape[1])])


def _refit(found, Y0, valid, sig, dt, noise_model: str, automatic: bool) -> tuple[Solved, list[str]]:
    """The chosen order fitted on the record itself (the next valid orders of the search when it fails there).

    Returns the solution to report and notes. When no order of the search is
    valid, the lowest-BIC attempt is reported as not converged, with the reasons.
    """
    done = found.done
    ranked = sorted((c.bic, key) for key, c in done.items() if not c.reason)
    if found.chosen is not None:
        # With real terms as nuisance terms, one that keeps the chosen fit from converging on the record is
        # dropped before a mode is: the same K with fewer real terms comes next, then the other valid orders by BIC.
        K, R = found.chosen
        fewer = [(0.0, (K, r)) for r in range(R - 1, -1, -1) if (K, r) in done and not done[(K, r)].reason
                 and found.real_terms == "all_valid"]
        first = {found.chosen} | {k for _, k in fewer}
        ranked = [(0.0, found.chosen)] + fewer + [x for x in ranked if x[1] not in first]
    tried = []
    for _, key in ranked[:MAX_REFIT_TRIES]:
        fit, why = _fit_on_record(done[key].spec, done[key].sol.theta, Y0, valid, sig, dt, noise_model, automatic)
        if fit is not None:
            notes = [] if key == found.chosen or found.chosen is None else [
                f"the chosen order K={found.chosen[0]}, R={found.chosen[1]} gave no valid fit on the record "
                f"({'; '.join(tried)}); K={key[0]}, R={key[1]} is reported"]
            return (_pruned(fit, key, found, Y0, valid, sig, dt, noise_model, notes + why) if automatic
                    else (fit, notes + why))
        tried.append(f"K={key[0]}, R={key[1]}: {why[0]}")
    attempts = [(c.bic, key) for key, c in done.items() if c.sol is not None]
    reasons = "; ".join(f"K={K}, R={R}: {c.reason or 'not valid on the record'}" for (K, R), c in done.items())
    mask = valid.astype(float)
    Yw = Y0 / sig
    # Report the lowest-BIC attempt that can be evaluated on the record; the baseline alone (K = R = 0, linear
    # least squares) always can.
    for _, key in sorted(attempts) + [(math.inf, None)]:
        spec = done[key].spec if key is not None else ModelSpec(0, 0, next(iter(done.values())).spec.baseline)
        theta = done[key].sol.theta if key is not None else np.zeros(0)
        sol = varpro.solve(Yw, dt, spec, theta, mask=mask) if key is not None else None
        if sol is None:
            ev = varpro.evaluate(theta, Yw, dt, spec, mask=mask)
            if ev is None:
                continue
            sol = varpro.VarproSolution(theta, ev[2], ev[3], ev[0], 0, False)
        what = "" if key is not None else "; the baseline alone is shown"
        return Solved(spec, dataclasses.replace(sol, converged=False) if key is None else sol, False, Yw, mask, sig,
                      None), [f"no order gave a valid fit, so none is reported as converged ({reasons}){what}"]
    raise AssertionError("the baseline-only model is always evaluable")


def _pruned(fit: Solved, key, found, Y0, valid, sig, dt, noise_model: str, notes: list[str]):
    """Modes the data do not show (rule tests (c) or (e) on the refit) are dropped: the best valid order of the
    search with that many fewer modes is refitted instead (at most twice)."""
    for _ in range(2):
        u = unresolved_modes(fit, fit.Zw, fit.zmask, dt)
        if u == 0:
            break
        # Nuisance real terms beyond the BIC's choice go before a mode does.
        alt = representatives(found.done).get(key[0])
        if found.real_terms != "all_valid" or alt is None or alt[1] >= key[1]:
            alt = with_real_terms(found.done, representatives(found.done).get(key[0] - u), found.real_terms,
                                  *(found.record or ()))
        if alt is None:
            break
        new, why = _fit_on_record(found.done[alt].spec, found.done[alt].sol.theta, Y0, valid, sig, dt, noise_model,
                                  True)
        if new is None:
            break
        notes = notes + [f"K={key[0]}, R={key[1]} held {u} mode(s) the data do not show (frequency SE > "
                         f"{RESOLUTION_RULES['max_rel_se_frequency']:.0%} or amplitude < "
                         f"{RESOLUTION_RULES['min_amplitude_snr']:g} SE): K={alt[0]}, R={alt[1]} is reported"] + why
        fit, key = new, alt
    return fit, notes


def _fit_on_record(spec: ModelSpec, theta, Y0, valid, sig, dt, noise_model: str, automatic: bool):
    """(Solved, notes) of one order on the record: white-noise fit from ``theta``, then (AR noise model) the
    prewhitened fit; channels re-weighted by their residual RMS. (None, [reason]) when not valid."""
    n, C = Y0.shape
    T = n * dt
    mask = valid.astype(float)
    Yw = Y0 / sig
    sol = varpro.solve(Yw, dt, spec, theta, mask=mask)
    reason = invalid_reason(sol, spec, dt, T, int(mask.sum()) * C, C, automatic)
    if reason:
        return None, [reason]
    notes: list[str] = []
    Zw, zmask, ar_models = Yw, mask, None
    if noise_model == "ar":
        ar = [fit_ar(sol.residual[:, c], valid) for c in range(C)]
        if any(m.order for m in ar):
            Zf, vz = whiten(Yw, ar, valid)
            solw = varpro.solve(Zf, dt, spec, sol.theta, mask=vz.astype(float))
            if invalid_reason(solw, spec, dt, T, int(vz.sum()) * C, C, automatic):
                notes.append("the fit on the prewhitened record is not valid; the white-noise fit is reported and "
                             "its standard errors assume white noise")
            else:
                sol, Zw, zmask, ar_models = solw, Zf, vz.astype(float), ar
    sig = sig.copy()
    if C > 1:
        # Re-weight the channels by their residual RMS and refine (twice).
        nv = float(zmask.sum())
        for _ in range(2):
            dof = max(nv - spec.n_linear - spec.n_nonlinear / C, 1.0)
            rms_w = np.sqrt(np.sum(sol.residual ** 2, axis=0) / dof)
            rms_w = np.where(rms_w > 0, rms_w, 1.0)
            sig = sig * rms_w
            Zw = Zw / rms_w
            new = varpro.solve(Zw, dt, spec, sol.theta, mask=zmask)
            if new is None or invalid_reason(new, spec, dt, T, int(zmask.sum()) * C, C, automatic):
                break
            sol = new
    return Solved(spec, sol, True, Zw, zmask, sig, ar_models), notes


def fit_log(log: TrackLog, *, channels: Sequence[str] | None = None, n_modes: int | None = None,
            n_real: int | None = None, baseline: str = "drift", window="auto",
            search_rate_hz: float | None = SEARCH_RATE_HZ, real_terms: str = "all_valid", **kwargs) -> FitResult:
    """Fit a track log's free decay with the automatic window (and a drift baseline).

    A convenience over :func:`fit_decay` for logs: ``window="auto"`` (override
    with ``(start_s, stop_s)``), ``baseline="drift"`` because real logs drift,
    every angle channel jointly (shared poles), every real term the record
    carries kept (``real_terms="all_valid"``: the capsize and fast real roots are
    nuisance terms whose omission biases the modes), the AR noise model chosen
    automatically, the order searched on the record block-averaged
    to 200 Hz (``search_rate_hz``; None searches on the record itself).
    """
    if not isinstance(log, TrackLog):
        raise TypeError(f"fit_log takes a TrackLog, got {type(log).__name__}; use fit_decay for arrays")
    return fit_decay(log, channels=channels, n_modes=n_modes, n_real=n_real, baseline=baseline, window=window,
                     search_rate_hz=search_rate_hz, real_terms=real_terms, **kwargs)
