"""From a fitted Eq. 9 solution to the :class:`~ttw_core.fitting.result.FitResult`: covariance, whiteness, modes.

Used by :func:`ttw_core.fitting.eq9.fit_decay`. The standard errors are
``s^2 (J^T J)^-1`` of the (prewhitened) weighted fit, propagated by the delta
method, widened by ``N / N_eff`` when the (prewhitened) residual is still not white, and for the modes
widened to the union interval of :mod:`.weakid` when a real term is weakly identified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import varpro
from .basis import ModelSpec, design_matrix
from .linalg import dot, quad_form, se_of
from .noise import effective_fraction
from .result import FitResult, ModeEstimate, OrderSelection, RealTermEstimate, WhitenessTest
from .rules import RESOLUTION_RULES, mode_amplitudes, mode_failures
from .weakid import identification_statistic, kappa, mode_interval_factors, weak_terms
from .whiteness import ljung_box

__all__ = ["Solved", "assemble_result"]


@dataclass
class Solved:
    """A fitted solution with what the result needs to know about it.

    Attributes
    ----------
    spec, sol : the model and its varpro solution on ``Zw``.
    valid : the solution may be reported as converged.
    Zw, zmask : the weighted (prewhitened when ``ar_models``) record that was fitted, and its row mask.
    sig : (C,) channel weights [channel unit]: ``Zw`` is the record divided by them (then filtered).
    ar_models : the channels' AR noise models when the fit is on the prewhitened record, else None.
    """

    spec: ModelSpec
    sol: Any
    valid: bool
    Zw: np.ndarray
    zmask: np.ndarray
    sig: np.ndarray
    ar_models: list | None


def _sorted_by_frequency(sol, spec: ModelSpec) -> tuple[np.ndarray, np.ndarray]:
    """(theta, L) with the modes in ascending damped frequency."""
    K, m, p = spec.n_modes, spec.n_nonlinear, spec.n_linear
    order = np.argsort(sol.theta[1:2 * K:2]) if K else np.array([], dtype=int)
    pairs = np.ravel([[2 * k, 2 * k + 1] for k in order]).astype(int)
    theta = sol.theta[np.concatenate([pairs, np.arange(2 * K, m)]).astype(int)]
    L = sol.L[np.concatenate([pairs, np.arange(2 * K, p)]).astype(int)]
    return theta, L


def _unfilter(cov_w, Lw, Phi, Y, valid, sig, ar_models, m, p):
    """The record's linear coefficients and covariance from those of the prewhitened fit.

    With an AR noise model the fitted coefficients belong to the filtered basis
    ``Phi_f = Phi D_c`` of each channel; the record's are ``D_c^-1`` times them
    (``D_c`` from the filtered basis, exact for exponentials), and so is their
    covariance (the dependence of ``D_c`` on the poles is second order and neglected).
    """
    C = Lw.shape[1]
    Lw = Lw.copy()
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
    if cov_w.size:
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
    return Lw, cov_w


def _covariance(fit: Solved, theta, Lw, Y, valid, dt):
    """(L in channel units, full covariance in channel units) of the sorted solution."""
    spec, n = fit.spec, Y.shape[0]
    C = Y.shape[1]
    m, p = spec.n_nonlinear, spec.n_linear
    n_total = int(fit.zmask.sum()) * C
    n_params = spec.n_parameters(C)
    s2 = fit.sol.cost / (n_total - n_params) if n_total > n_params else math.inf
    cov_w = varpro.full_covariance(theta, Lw, fit.Zw, dt, spec, s2, mask=fit.zmask) if n_params \
        else np.zeros((0, 0))
    if fit.ar_models is not None and p:
        Lw, cov_w = _unfilter(cov_w, Lw, design_matrix(theta, spec, n, dt), Y, valid, fit.sig, fit.ar_models, m, p)
    scale = np.concatenate([np.ones(m)] + [np.full(p, fit.sig[c]) for c in range(C)])
    cov = cov_w * np.outer(scale, scale) if n_params else cov_w
    return Lw * fit.sig[None, :], cov


def _whiteness(fit: Solved, names, lags: int, alpha: float, notes: list) -> tuple[WhitenessTest, float]:
    """Ljung-Box on what the noise model leaves (the prewhitened residual when an AR model was used), and the
    covariance factor ``N / N_eff`` (1 when white)."""
    wres = fit.sol.residual
    keep = fit.zmask > 0
    C = len(names)
    h = int(min(lags, max(1, int(keep.sum()) // 5)))
    per = {name: ljung_box(wres[keep, c], h) for c, name in enumerate(names)}
    q_max = max(q for q, _ in per.values())
    p_min = min(pv for _, pv in per.values())
    white = all(pv >= alpha / C for _, pv in per.values())
    test = WhitenessTest(statistic=q_max, p_value=min(1.0, p_min * C), lags=h, alpha=alpha, white=white,
                         per_channel=per)
    if fit.ar_models is not None:
        notes.append("noise model: " + "; ".join(f"{c} {ar.describe()}" for c, ar in zip(names, fit.ar_models))
                     + ": the poles and their standard errors come from the prewhitened record (GLS)")
    if white:
        return test, 1.0
    frac = effective_fraction(wres, keep)
    what = "prewhitened " if fit.ar_models is not None else ""
    notes.append(f"the {what}residuals are not white (Ljung-Box Q = {q_max:.4g}, p = {min(1.0, p_min * C):.2g}"
                 f" < {alpha:g}, {h} lags): the Eq. 9 model does not explain all of the data, or the noise "
                 f"is coloured beyond the noise model; the standard errors are inflated by "
                 f"sqrt(N / N_eff) = {1 / math.sqrt(frac):.2f} (N_eff from the residual's autocorrelation)")
    return test, 1.0 / frac


def _modes(theta, L, cov, spec, names, T, dt, valid_fit, notes, cov_wald=None) -> list[ModeEstimate]:
    """The modes with standard errors from ``cov``; the "not resolved" rule reads ``cov_wald`` (the Wald covariance
    at the estimate, before any widening for a weakly identified real term: whether the data show the mode is a
    question of their information about it), ``cov`` when None."""
    m, p = spec.n_nonlinear, spec.n_linear
    cov_wald = cov if cov_wald is None else cov_wald
    out = []
    for k in range(spec.n_modes):
        s_, w_ = float(theta[2 * k]), float(theta[2 * k + 1])
        c2 = cov[2 * k:2 * k + 2, 2 * k:2 * k + 2]
        wn = math.hypot(s_, w_)
        g_wn = np.array([s_ / wn, w_ / wn])
        g_z = np.array([w_ ** 2 / wn ** 3, -s_ * w_ / wn ** 3])
        per, snr = mode_amplitudes(L, cov, k, lambda i, c: m + c * p + i)
        fails = mode_failures(s_, w_, cov_wald[2 * k:2 * k + 2, 2 * k:2 * k + 2], snr, T, dt, valid_fit)
        note = "" if not fails else "not resolved: " + "; ".join(fails)
        se_w, se_s = se_of(c2[1, 1]), se_of(c2[0, 0])
        out.append(ModeEstimate(
            damped_frequency_rad_s=w_, damped_frequency_rad_s_se=se_w,
            frequency_hz=w_ / (2 * math.pi), frequency_hz_se=se_w / (2 * math.pi),
            decay_rate_per_s=s_, decay_rate_per_s_se=se_s, real_part_per_s=-s_, real_part_per_s_se=se_s,
            damping_ratio=s_ / wn, damping_ratio_se=se_of(quad_form(g_z, c2)),
            natural_frequency_rad_s=wn, natural_frequency_rad_s_se=se_of(quad_form(g_wn, c2)),
            amplitude={nm: v[0] for nm, v in zip(names, per)}, amplitude_se={nm: v[1] for nm, v in zip(names, per)},
            phase_rad={nm: v[2] for nm, v in zip(names, per)}, phase_rad_se={nm: v[3] for nm, v in zip(names, per)},
            resolved=not fails, note=note))
        if fails:
            notes.append(f"mode {k + 1} ({w_ / (2 * math.pi):.3g} Hz) {note}")
    return out


def _real_terms(theta, L, cov, spec, names, T, valid_fit) -> list[RealTermEstimate]:
    """Real terms: rule tests (a), (e) and ``se(lambda) <= 10 % of max(|lambda|, 1/T)``."""
    K, m, p = spec.n_modes, spec.n_nonlinear, spec.n_linear
    out = []
    for r in range(spec.n_real):
        i_th = 2 * K + r
        lam = float(theta[i_th])
        se_l = se_of(cov[i_th, i_th])
        amp = {nm: float(L[i_th, c]) for c, nm in enumerate(names)}
        amp_se = {nm: se_of(cov[m + c * p + i_th, m + c * p + i_th]) for c, nm in enumerate(names)}
        snr = max((abs(amp[nm]) / amp_se[nm] for nm in names if amp_se[nm] > 0), default=0.0)
        fails = []
        if not valid_fit:
            fails.append("no valid fit (see notes)")
        if not np.isfinite(cov[i_th, i_th]):
            fails.append("the Fisher information is singular")
        if not se_l <= 0.1 * max(abs(lam), 1.0 / T):
            fails.append(f"SE of the rate {se_l:.3g} 1/s (> 10 % of max(|lambda|, 1/T))")
        if not snr >= RESOLUTION_RULES["min_amplitude_snr"]:
            fails.append(f"amplitude/SE {snr:.2g} (< {RESOLUTION_RULES['min_amplitude_snr']:g})")
        out.append(RealTermEstimate(lam, se_l, -lam, se_l, amp, amp_se, not fails,
                                    "" if not fails else "not resolved: " + "; ".join(fails)))
    return out


def _baseline(L, cov, spec, names, which: int) -> tuple[dict, dict]:
    """Offset (``which`` 0) or drift (1) per channel and its standard error."""
    if spec.n_baseline <= which:
        return {}, {}
    m, p = spec.n_nonlinear, spec.n_linear
    i = 2 * spec.n_modes + spec.n_real + which
    return ({nm: float(L[i, c]) for c, nm in enumerate(names)},
            {nm: se_of(cov[m + c * p + i, m + c * p + i]) for c, nm in enumerate(names)})


def _weak_identification(fit: Solved, theta, L, cov, spec, names, dt, inflation: float, notes: list) -> np.ndarray:
    """``cov`` with the modes' rows and columns scaled to the union intervals of :mod:`.weakid` when a real term
    is weakly identified (identification statistic below ``kappa_n``); unchanged otherwise."""
    K, m, p, C = spec.n_modes, spec.n_nonlinear, spec.n_linear, len(names)
    n_valid = int(fit.zmask.sum())
    kap = kappa(n_valid)
    stats = []
    for r in range(spec.n_real):
        i = 2 * K + r
        idx = [m + c * p + i for c in range(C)]
        stats.append(identification_statistic(L[i, :], cov[np.ix_(idx, idx)]))
    weak = weak_terms(theta[2 * K:], stats, kap, fit.Zw.shape[0] * dt)
    if not K or not weak:
        return cov
    n_params = spec.n_parameters(C)
    s2 = fit.sol.cost / (n_valid * C - n_params) * inflation
    factors, rates = mode_interval_factors(theta, fit.Zw, fit.zmask, dt, spec, s2, weak)
    if np.all(factors <= 1.0):
        return cov
    scale = np.ones(cov.shape[0])
    scale[0:2 * K:2], scale[1:2 * K:2] = factors[:, 0], factors[:, 1]
    terms = ", ".join(f"lambda = {theta[2 * K + r]:.4g} 1/s (A = {stats[r]:.2f})" for r in weak)
    widened = "; ".join(f"mode {k + 1} decay rate x{factors[k, 0]:.2f}, frequency x{factors[k, 1]:.2f}"
                        for k in range(K))
    span = f" ({min(rates):.3g} to {max(rates):.3g} 1/s)" if rates else ""
    notes.append(f"weakly identified real term(s) {terms}, below kappa_n = sqrt(ln n) = {kap:.2f}: the modes' "
                 f"intervals are the union over the {len(rates)} held rates the data do not reject{span} "
                 f"(Andrews & Cheng 2012; ttw_core.fitting.weakid); standard errors widened: {widened}")
    return cov * np.outer(scale, scale)


def _order_selection(spec, candidates, method, singular_values, search_note) -> OrderSelection:
    sv = singular_values
    sv_norm = tuple(float(v) for v in (sv / sv[0] if sv.size and sv[0] > 0 else sv)[:12])
    if method == "bic":
        tried = ", ".join(f"K={c.n_modes} R={c.n_real}: " + (f"{c.bic:.6g}" if not c.rejected else "rejected")
                          for c in candidates)
        note = (f"K = {spec.n_modes} modes and R = {spec.n_real} real terms chosen by BIC among the valid "
                f"fits{search_note} ({tried})")
    else:
        note = f"K = {spec.n_modes}, R = {spec.n_real} given by the caller"
    return OrderSelection(method, spec.n_modes, tuple(candidates), sv_norm, note, n_real=spec.n_real)


def assemble_result(fit: Solved, Y, valid, t, dt, names, units, candidates, method, singular_values,
                    win_method, lags, alpha, meta, notes, search_note: str = "",
                    robust_intervals: bool = True) -> FitResult:
    """The FitResult of ``fit`` on the record ``Y`` (n, C) [channel units] at times ``t`` [s]; with
    ``robust_intervals`` the modes' standard errors hold when a real term is weakly identified (:mod:`.weakid`)."""
    spec, sol = fit.spec, fit.sol
    n = Y.shape[0]
    T = n * dt
    notes = list(notes)
    theta, Lw = _sorted_by_frequency(sol, spec)
    L, cov = _covariance(fit, theta, Lw, Y, valid, dt)
    whiteness, inflation = _whiteness(fit, names, lags, alpha, notes)
    cov = cov * inflation
    cov_wald = cov
    if robust_intervals and fit.valid and spec.n_modes and spec.n_real:
        cov = _weak_identification(fit, theta, L, cov, spec, names, dt, inflation, notes)
    m = spec.n_nonlinear
    fitted = dot(design_matrix(theta, spec, n, dt), L)
    resid = np.where(valid[:, None], Y - fitted, np.nan)
    rv, Yv = resid[valid], Y[valid]
    rss_c = np.sum(rv ** 2, axis=0)
    tss_c = np.sum((Yv - Yv.mean(axis=0)) ** 2, axis=0)
    r2_c = np.where(tss_c > 0, 1.0 - rss_c / np.where(tss_c > 0, tss_c, 1.0), np.where(rss_c == 0, 1.0, np.nan))
    rms_c = np.sqrt(rss_c / max(len(rv), 1))
    modes = _modes(theta, L, cov, spec, names, T, dt, fit.valid, notes, cov_wald)
    reals = _real_terms(theta, L, cov, spec, names, T, fit.valid)
    offset, offset_se = _baseline(L, cov, spec, names, 0)
    drift, drift_se = _baseline(L, cov, spec, names, 1)
    if spec.n_modes == 0:
        notes.append("no oscillatory mode found")
    if not fit.valid:
        why = next((c.rejected for c in candidates if c.n_modes == spec.n_modes and c.n_real == spec.n_real), "")
        notes.append(f"the fit is not valid: {why}")
    return FitResult(
        modes=tuple(modes), real_terms=tuple(reals), channels=names, units=dict(units), baseline=spec.baseline,
        offset=offset, offset_se=offset_se, drift_per_s=drift, drift_per_s_se=drift_se,
        window=(float(t[0]), float(t[-1])), window_method=win_method, n_samples=n, sample_rate_hz=1.0 / dt,
        time_s=t.copy(), observed=Y, fitted_signal=fitted, residual=resid,
        residual_rms={c: float(rms_c[i]) for i, c in enumerate(names)},
        r_squared=float(np.nanmean(r2_c)), r_squared_per_channel={c: float(r2_c[i]) for i, c in enumerate(names)},
        whiteness=whiteness, order=_order_selection(spec, candidates, method, singular_values, search_note),
        theta_names=spec.theta_names(), theta=theta, theta_covariance=cov[:m, :m].copy(), converged=bool(fit.valid),
        n_iterations=int(sol.n_iter), notes=tuple(notes), source=meta["source"], speed_mps=meta["speed_mps"],
        castor_trail_m=meta["castor_trail_m"], _linear=L)
