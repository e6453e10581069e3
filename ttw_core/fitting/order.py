"""The order of the Eq. 9 model: which fits may compete, and the choice of K modes and R real terms by BIC.

Every (K, R) is fitted in turn (:func:`fit_candidate`: several starts, the best
valid solution kept); a fit competes only if it converged and is physically a
fit of K modes and R real terms (:func:`invalid_reason`); the choice is the
first BIC minimum over K among valid fits, rescored with the residual's
effective sample size, with modes the data do not show pruned
(:func:`prune_unresolved`). :func:`select_order` repeats the search on the
prewhitened record under an AR noise model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import varpro
from .basis import ModelSpec, design_matrix
from .linalg import se_of
from .noise import ARNoise, effective_fraction, fit_ar, whiten
from .result import OrderCandidate
from .rules import RESOLUTION_RULES, mode_amplitudes, shows_mode
from .starts import best_real_start, nested_start

__all__ = ["Candidate", "OrderSearch", "REAL_TERM_RULES", "EXACT_FIT_RTOL", "bic", "bic_eff", "cost_floor",
           "invalid_reason", "fit_candidate",
           "representatives", "with_real_terms", "search", "unresolved_modes", "prune_unresolved", "order_candidates", "select_order"]

#: How the number R of real terms is chosen when the caller leaves it free (:func:`representatives`).
REAL_TERM_RULES = ("bic", "all_valid")
#: A residual whose RMS is below this fraction of the record's RMS is rounding: the BIC scores every cost under
#: ``EXACT_FIT_RTOL**2 * sum(y**2)`` as that floor (:func:`cost_floor`), so that on an exact (noise-free) record
#: the simplest exact order wins instead of the one that happens to fit float64 rounding best. A 24-bit ADC
#: reads to 6e-8 of its range, so the floor never binds on measured data.
EXACT_FIT_RTOL = 1e-12


def cost_floor(Yw, mask) -> float:
    """The cost below which a fit of the record ``Yw`` (rows weighted by ``mask``) is exact (:data:`EXACT_FIT_RTOL`)."""
    return float(EXACT_FIT_RTOL ** 2 * np.sum(mask[:, None] * Yw ** 2))


def bic(cost: float, n_total: int, n_params: int, floor: float = 0.0) -> float:
    """``N ln(RSS/N) + P ln N`` (Schwarz); RSS noise-weighted, N finite samples over all channels, RSS floored
    at ``floor`` (:func:`cost_floor`)."""
    return float(n_total * math.log(max(cost, floor, 1e-300) / n_total) + n_params * math.log(n_total))


def invalid_reason(sol, spec: ModelSpec, dt: float, T: float, n_total: int, n_channels: int,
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
class Candidate:
    """One fitted order: its model, the solution, why it may not compete ("" when it may), its BIC."""

    spec: ModelSpec
    sol: Any
    reason: str
    bic: float


def fit_candidate(K, R, baseline, Yw, mask, dt, starts, done, seeds, n_total, automatic=True,
                  floor: float = 0.0) -> Candidate:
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
        trials.append(nested_start(p.sol, p.spec, Yw, dt, K))
    p = done.get((K, R - 1))
    if R >= 1 and p is not None and p.sol is not None:
        th = p.sol.theta
        Phi = design_matrix(th, p.spec, n, dt)
        lam = best_real_start(p.sol.residual, Phi, mask, dt)
        trials.append(np.concatenate([th, [lam]]))
    if K >= 1:
        trials.append(starts.fft_theta(K, R))
    best = None
    for i, th0 in enumerate(trials):
        # A valid fit no worse than its parents is kept; otherwise the next start is tried.
        if i >= 1 and best is not None and not best.reason and best.sol.cost <= parent_cost * (1 + 1e-9):
            break
        sol = varpro.solve(Yw, dt, spec, th0, mask=mask)
        reason = invalid_reason(sol, spec, dt, T, n_total, C, automatic)
        cand = Candidate(spec, sol, reason, bic(sol.cost, n_total, spec.n_parameters(C), floor) if sol else math.inf)
        if best is None or (best.reason and not reason) or \
                (bool(best.reason) == bool(reason) and sol is not None and
                 (best.sol is None or sol.cost < best.sol.cost)):
            best = cand
    return best


def representatives(done) -> dict[int, tuple[int, int]]:
    """K -> the valid (K, R) with the lowest BIC: the fit that stands for K in the choice over K."""
    reps: dict[int, tuple[int, int]] = {}
    for key, c in done.items():
        if not c.reason and (key[0] not in reps or c.bic < done[reps[key[0]]].bic):
            reps[key[0]] = key
    return reps


def with_real_terms(done, key, real_terms: str, Yw=None, mask=None, dt=None):
    """The fit reported for the chosen ``key`` under the ``real_terms`` rule.

    ``"bic"``: ``key`` itself. ``"all_valid"``: the valid fit of the same K with the
    most real terms (at least ``key``'s) that, when the record the candidates were
    fitted on is given, leaves no more modes unshown than ``key``; ``key`` when none
    does: real terms as nuisance terms. On a track log the vehicle's real roots (the
    capsize root and a fast one) are in the response whether or not the BIC would pay
    for them; leaving out one that is there biases the modes that overlap it in time,
    while keeping one that is barely there only widens the standard errors, which
    include it. Measured on the realistic generator (``ttw_ct29`` at 70 km/h, AR(1)
    noise, 40 logs): the BIC chose R = 0 on 39 of 40 logs although the truth has roots
    at -31.1 and +0.10 1/s; the mean z-scores of the wobble decay rate and the weave
    frequency were -1.43 and -0.70, with every valid real term kept -0.70 and -0.01.
    A term's own amplitude/SE does not decide: on the prewhitened records of
    ``ttw_ct29`` at 70 km/h the fast root (fitted at 33.5 1/s, truth 31.1) had
    0.17-0.48, no more than the terms that stood for nothing, and a rule keeping
    only terms above 1 SE brought the bias back (mean z of the wobble decay rate
    -1.26 over 40 logs).
    """
    if real_terms == "bic" or key is None:
        return key
    if real_terms not in REAL_TERM_RULES:
        raise ValueError(f"real_terms must be one of {REAL_TERM_RULES}, got {real_terms!r}")
    more = sorted((k for k, c in done.items() if k[0] == key[0] and k[1] > key[1] and not c.reason),
                  key=lambda k: -k[1])
    for alt in more:
        if Yw is None:
            return alt
        if unresolved_modes(done[alt], Yw, mask, dt) > unresolved_modes(done[key], Yw, mask, dt):
            continue
        return alt
    return key


def search(Yw, mask, dt, baseline, Ks, Rs, starts, seeds=None, automatic=True, prune=True, real_terms="bic"):
    """Fit every (K, R) in turn (K ascending; for each K every R) and choose by BIC among valid fits.

    The search over K stops at the first K whose best valid BIC is above that of K - 1
    (first local minimum). With ``prune`` (and ``automatic``) modes the data do not
    show are pruned (:func:`prune_unresolved`). K is chosen by BIC whatever
    ``real_terms``; with ``"all_valid"`` the chosen K then keeps every valid real
    term (:func:`with_real_terms`). Returns (chosen (K, R) or None, {(K, R): Candidate}).
    """
    seeds = seeds or {}
    n_total = int(mask.sum()) * Yw.shape[1]
    floor = cost_floor(Yw, mask)
    done: dict[tuple[int, int], Candidate] = {}
    best_prev = None
    for K in Ks:
        best_k = None
        for R in Rs:
            cand = fit_candidate(K, R, baseline, Yw, mask, dt, starts, done, seeds, n_total, automatic, floor)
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
                c.bic = bic_eff(c.sol.cost, n_total, c.spec.n_parameters(C), frac, floor)
        chosen = min((c.bic, key) for key, c in done.items() if not c.reason)[1]
    if automatic and prune:
        chosen = prune_unresolved(chosen, done, Yw, mask, dt)
    return with_real_terms(done, chosen, real_terms, Yw, mask, dt), done


def unresolved_modes(cand: Candidate, Yw, mask, dt) -> int:
    """How many modes of a candidate the data do not show (rule tests (c) or (e), :mod:`.rules`)."""
    sol, spec = cand.sol, cand.spec
    C = Yw.shape[1]
    m, p = spec.n_nonlinear, spec.n_linear
    n_total = int(mask.sum()) * C
    s2 = sol.cost / max(n_total - spec.n_parameters(C), 1)
    cov = varpro.full_covariance(sol.theta, sol.L, Yw, dt, spec, s2, mask=mask)
    bad = 0
    for k in range(spec.n_modes):
        _, snr = mode_amplitudes(sol.L, cov, k, lambda i, c: m + c * p + i)
        bad += not shows_mode(float(sol.theta[2 * k + 1]), se_of(cov[2 * k + 1, 2 * k + 1]), snr)
    return bad


def prune_unresolved(chosen, done, Yw, mask, dt):
    """Structure the noise model does not capture (quantisation of a slow, small signal) can make BIC
    add modes that the data do not show. When the chosen fit has u modes with an undetermined frequency
    or an insignificant amplitude, the representative (:func:`representatives`) with u fewer modes is taken
    instead (at most twice)."""
    for _ in range(2):
        u = unresolved_modes(done[chosen], Yw, mask, dt)
        alt = representatives(done).get(chosen[0] - u)
        if u == 0 or alt is None:
            break
        chosen = alt
    return chosen


def bic_eff(cost: float, n_total: int, n_params: int, frac: float, floor: float = 0.0) -> float:
    """``N_eff ln(RSS/N) + P ln N_eff`` with ``N_eff = frac N`` (the effective sample size of a residual), RSS
    floored at ``floor`` (:func:`cost_floor`)."""
    n_eff = max(frac * n_total, n_params + 1.0)
    return float(n_eff * math.log(max(cost, floor, 1e-300) / n_total) + n_params * math.log(n_eff))


def order_candidates(done) -> list[OrderCandidate]:
    """The OrderCandidate list of the result (every order tried, the rejected ones with the reason)."""
    out = []
    for (K, R), c in done.items():
        out.append(OrderCandidate(K, c.bic, math.inf if c.sol is None else c.sol.cost,
                                  c.spec.n_parameters(1), bool(c.sol is not None and c.sol.converged),
                                  n_real=R, rejected=c.reason))
    return out


@dataclass
class OrderSearch:
    """The outcome of :func:`select_order` on one (possibly block-averaged) record.

    Attributes
    ----------
    chosen : (K, R) chosen, or None when no order gave a valid fit.
    done : (K, R) -> Candidate of the search that made the choice (the prewhitened one when used).
    ar_models : the channels' AR noise models of that search (white models when none).
    whitened : the choice was made on the prewhitened record.
    notes : sentences for the result's notes.
    real_terms : the rule that chose R (:func:`representatives`).
    record : (Yw, mask, dt) of the record the candidates of ``done`` were fitted on.
    """

    chosen: tuple[int, int] | None
    done: dict
    ar_models: list
    whitened: bool
    notes: list
    real_terms: str = "bic"
    record: tuple | None = None


def select_order(Yw, valid, dt, baseline, Ks, Rs, starts, noise_model: str, automatic: bool,
                 real_terms: str = "bic") -> OrderSearch:
    """Choose (K, R) by BIC: :func:`search` on the weighted record; with the AR noise model, an AR(p) model of
    each channel's residual (:func:`~ttw_core.fitting.noise.fit_ar`) and the search again on the prewhitened
    record, where BIC's white-noise assumption holds, over the orders from one below the first choice with
    unshown modes pruned to one above it without (from their first fits).

    The final choice is not pruned: that is done on the record itself after the refit
    (:func:`~ttw_core.fitting.eq9.fit_decay`), where the standard errors are the reported ones.
    """
    C = Yw.shape[1]
    mask = valid.astype(float)
    white = [ARNoise((), 1.0, 1.0)] * C
    chosen, done = search(Yw, mask, dt, baseline, Ks, Rs, starts, automatic=automatic, prune=False,
                          real_terms=real_terms)
    if noise_model != "ar" or chosen is None:
        return OrderSearch(chosen, done, white, False, [], real_terms, (Yw, mask, dt))
    pruned = prune_unresolved(chosen, done, Yw, mask, dt) if automatic else chosen
    res = done[pruned].sol.residual
    ar_models = [fit_ar(res[:, c], valid) for c in range(C)]
    if not any(m.order for m in ar_models):
        return OrderSearch(chosen, done, white, False, [], real_terms, (Yw, mask, dt))
    Zw, vz = whiten(Yw, ar_models, valid)
    seeds = {key: c.sol.theta for key, c in done.items() if c.sol is not None}
    Kw = [k for k in Ks if min(pruned[0], chosen[0]) - 1 <= k <= max(pruned[0], chosen[0]) + 1]
    chosen_w, done_w = search(Zw, vz.astype(float), dt, baseline, Kw, Rs, starts, seeds=seeds, automatic=automatic,
                              prune=False, real_terms=real_terms)
    if chosen_w is None:
        return OrderSearch(chosen, done, white, False,
                           ["the order search on the prewhitened record found no valid order; the order was chosen "
                            "on the record itself"], real_terms, (Yw, mask, dt))
    return OrderSearch(chosen_w, done_w, ar_models, True, [], real_terms, (Zw, vz.astype(float), dt))
