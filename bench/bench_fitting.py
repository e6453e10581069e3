"""Benchmark: the Eq. 9 fit (``ttw_core.fitting.fit_decay``) against ``scipy.optimize.curve_fit``.

Run standalone::

    python bench/bench_fitting.py            # 100 noise seeds per case
    python bench/bench_fitting.py --seeds 30 # quicker
    python bench/bench_fitting.py --realistic 54 --seeds 0   # only the realistic-log case

The realistic-log case (``--realistic N``, default 54) uses the generator of the
tests (``tests/core/fitting/realistic_logs.py``: the sharp71 truth by DOP853, an
unknown hit, offset, drift, 12-bit quantisation, 1.5 % white or AR(1) noise, the
capsize creep, no torque channel; 30-100 km/h over the three trails). Ours is the
fully automatic ``fit_log`` (window, order, real terms, noise model, delta and phi_l
jointly); the peer is ``curve_fit`` of two damped modes plus a drift from an FFT
guess on each channel, told K = 2, on *our* automatic window (a help the peer would
not have alone); its modes counted from the channel where each matches the truth
best (which only the truth can tell) and, fairly, from the steer channel alone.
Success: weave and wobble both resolved (ours) within 5 % (frequency) and 20 %
(decay rate) of the truth's eigenvalues. The line also counts the logs that carry
both modes by their Cramer-Rao bounds (``tests/core/fitting/realistic_crlb.py``).

The peer is ``scipy.optimize.curve_fit`` (MINPACK Levenberg-Marquardt, numerical
Jacobian) of the same model - K damped cosines ``A e^{-sigma t} cos(2 pi f t + phi)``
plus the same baseline - started from an FFT-peak guess (the K highest peaks of
the zero-padded periodogram; sigma from the half-power width; amplitude and
phase from the peak). Both methods see the same samples in the same window; the
peer is given the true number of modes except in the unknown-order case, where
it runs K = 1..3 and picks the lowest BIC (the same rule as ours).

For each case the table prints the median wall time per fit, the success rate
over seeds (criterion printed under the table), and std / CRLB: the standard
deviation of each estimated frequency and decay rate over the successful seeds
divided by its Cramer-Rao lower bound (computed here from the Fisher
information of the true model, complex-step derivatives), worst parameter shown.

BLAS is limited to one thread unless OPENBLAS_NUM_THREADS / OMP_NUM_THREADS are
set: both methods run small problems for which thread start-up only adds noise.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import OptimizeWarning, curve_fit  # noqa: E402
from scipy.signal import find_peaks, peak_widths  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ttw_core.fitting import fit_decay  # noqa: E402

FS_HZ = 1000.0
DT = 1.0 / FS_HZ


@dataclass(frozen=True)
class Mode:
    f_hz: float
    sigma: float          # decay rate [1/s], positive = decaying
    amp: float            # [rad]
    phase: float          # [rad]

    @property
    def omega(self) -> float:
        return 2 * math.pi * self.f_hz


WEAVE = Mode(2.0, 1.5, 0.020, 0.3)        # weave-like: ~2 Hz, real part -1.5 1/s
WOBBLE = Mode(8.0, 6.0, 0.015, -1.0)      # wobble-like: ~8 Hz, real part -6 1/s
THIRD = Mode(4.5, 3.0, 0.010, 2.0)        # a third mode for the unknown-order case
CLOSE = Mode(2.2, 1.2, 0.020, -1.0)       # 10 % above the weave


def modal_signal(modes, t, offset=0.0, drift=0.0):
    y = np.full(t.shape, offset, dtype=float) + drift * t
    for m in modes:
        y = y + m.amp * np.exp(-m.sigma * t) * np.cos(m.omega * t + m.phase)
    return y


# ---------------------------------------------------------------------------------------------
# Cramer-Rao bound from the Fisher information of the true model
# ---------------------------------------------------------------------------------------------

def _param_model(p, t, K, nb):
    out = np.zeros(t.shape, dtype=p.dtype)
    for k in range(K):
        s, w, a, b = p[4 * k:4 * k + 4]
        out = out + np.exp(-s * t) * (a * np.cos(w * t) + b * np.sin(w * t))
    if nb >= 1:
        out = out + p[4 * K]
    if nb == 2:
        out = out + p[4 * K + 1] * t
    return out


def crlb_sd(modes, tau, noise_sd, nb, offset=0.0, drift=0.0):
    """CRLB standard deviations [(sd_f_hz, sd_sigma) per mode] for white noise of sd ``noise_sd``.

    ``tau`` is the time since the window start; amplitudes/phases/offset are the
    true values at the window start.
    """
    p = []
    for m in modes:
        p += [m.sigma, m.omega, m.amp * math.cos(m.phase), -m.amp * math.sin(m.phase)]
    p += [offset, drift][:nb]
    p = np.array(p, dtype=float)
    J = np.empty((tau.size, p.size))
    h = 1e-30
    for i in range(p.size):
        pc = p.astype(complex)
        pc[i] += 1j * h
        J[:, i] = _param_model(pc, tau.astype(complex), len(modes), nb).imag / h
    cov = np.linalg.inv(J.T @ J) * noise_sd ** 2
    sd = np.sqrt(np.diag(cov))
    return [(sd[4 * k + 1] / (2 * math.pi), sd[4 * k]) for k in range(len(modes))]


def shift_modes(modes, t0):
    """The same modes seen from a window starting at t0 (amplitude and phase at t0)."""
    return [Mode(m.f_hz, m.sigma, m.amp * math.exp(-m.sigma * t0), m.phase + m.omega * t0) for m in modes]


# ---------------------------------------------------------------------------------------------
# The peer: curve_fit from an FFT-peak guess
# ---------------------------------------------------------------------------------------------

def _peer_model(K, nb):
    def f(t, *p):
        out = np.zeros_like(t)
        for k in range(K):
            A, s, fr, ph = p[4 * k:4 * k + 4]
            out += A * np.exp(-s * t) * np.cos(2 * np.pi * fr * t + ph)
        if nb >= 1:
            out += p[4 * K]
        if nb == 2:
            out += p[4 * K + 1] * t
        return out
    return f


def peer_fit(tau, y, K, nb):
    """curve_fit from an FFT-peak guess; returns [(f_hz, sigma)], rss, n_params (None on failure)."""
    n = y.size
    T = n * DT
    nfft = 4 * n
    X = np.fft.rfft(y - y.mean(), nfft)
    fr = np.fft.rfftfreq(nfft, DT)
    P = np.abs(X)
    pk, _ = find_peaks(P)
    pk = pk[np.argsort(-P[pk])][:K]
    if pk.size < K:
        return None
    widths = peak_widths(P, pk, rel_height=1 - 1 / math.sqrt(2))[0] * (fr[1] - fr[0])
    p0 = []
    for i, w in zip(pk, widths):
        s0 = max(math.pi * w, 1.0 / T)
        p0 += [2 * s0 * P[i] * DT, s0, fr[i], float(np.angle(X[i]))]
    p0 += [float(y.mean()), 0.0][:nb]
    f = _peer_model(K, nb)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            p, _ = curve_fit(f, tau, y, p0=p0, maxfev=20000)
    except (RuntimeError, ValueError):
        return None
    rss = float(np.sum((y - f(tau, *p)) ** 2))
    modes = sorted((abs(p[4 * k + 2]), p[4 * k + 1]) for k in range(K))
    return modes, rss, len(p)


def peer_auto(tau, y, nb, k_max=3):
    best = None
    n = y.size
    for K in range(1, k_max + 1):
        r = peer_fit(tau, y, K, nb)
        if r is None:
            continue
        bic = n * math.log(r[1] / n) + r[2] * math.log(n)
        if best is None or bic < best[0]:
            best = (bic, r[0])
    return None if best is None else best[1]


# ---------------------------------------------------------------------------------------------
# Cases
# ---------------------------------------------------------------------------------------------

@dataclass
class Record:
    t: np.ndarray
    y: np.ndarray
    truth: list            # modes as seen from the true window start
    window: tuple | None   # window for our fit (None = whole record, "auto" = detect)


@dataclass
class Case:
    name: str
    criterion: str
    make: object                       # seed -> Record
    nb: int                            # baseline parameters (1 offset, 2 drift)
    n_modes: int | None                # given to our fit (None = auto)
    crlb: object                       # () -> [(sd_f, sd_sigma)] for the truth of seed 0
    short: bool = False
    results: dict = field(default_factory=dict)


def _noise(rng, n, sd):
    return sd * rng.standard_normal(n)


def make_easy(seed, T=5.0, modes=(WEAVE, WOBBLE), snr_db=None, offset=0.0, drift=0.0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(T * FS_HZ))) * DT
    clean = modal_signal(modes, t, offset, drift)
    sd = noise_sd(modes, t, snr_db)
    return Record(t, clean + _noise(rng, t.size, sd), list(modes), None)


def noise_sd(modes, t, snr_db=None):
    clean = modal_signal(modes, t)
    if snr_db is None:
        return 0.02 * float(np.max(np.abs(clean)))
    return math.sqrt(float(np.mean(clean ** 2)) / 10 ** (snr_db / 10))


PRE_S, PULSE_S, DECAY_S = 1.0, 0.04, 5.0


def impulse_record(seed, with_noise=True):
    """Quiet pre-trigger, a 40 ms half-sine hit, free decay, offset + drift, noise (no torque channel)."""
    rng = np.random.default_rng(seed)
    n = int(round((PRE_S + DECAY_S) * FS_HZ))
    t = np.arange(n) * DT
    torque = np.where((t >= PRE_S) & (t < PRE_S + PULSE_S), np.sin(np.pi * (t - PRE_S) / PULSE_S), 0.0)
    y = np.zeros(n)
    for m, gain in ((WEAVE, 0.8), (WOBBLE, 1.2)):
        h = gain * np.exp(-m.sigma * t) * np.sin(m.omega * t)        # modal impulse responses
        y += np.convolve(torque, h)[:n] * DT
    clean = y
    peak = float(np.max(np.abs(clean)))
    y = clean + 0.002 + 0.0008 * t
    if with_noise:
        y = y + _noise(rng, n, 0.02 * peak)
    return t, y, clean, peak


def impulse_truth(start_s):
    """Modes, amplitudes and phases of the noiseless free decay seen from start_s (LS on the exact decay)."""
    t, _, clean, _ = impulse_record(0, with_noise=False)
    sel = t >= start_s
    tau = t[sel] - t[sel][0]
    cols = []
    for m in (WEAVE, WOBBLE):
        cols += [np.exp(-m.sigma * tau) * np.cos(m.omega * tau), np.exp(-m.sigma * tau) * np.sin(m.omega * tau)]
    coef = np.linalg.lstsq(np.column_stack(cols), clean[sel], rcond=None)[0]
    out = []
    for k, m in enumerate((WEAVE, WOBBLE)):
        a, b = coef[2 * k], coef[2 * k + 1]
        out.append(Mode(m.f_hz, m.sigma, math.hypot(a, b), math.atan2(-b, a)))
    return out


def _impulse_window():
    from ttw_core.fitting.window import free_decay_window
    t, y, _, _ = impulse_record(0)
    return free_decay_window(t, {"steer_angle": y})


def build_cases():
    t5 = np.arange(5000) * DT
    easy_noise = noise_sd((WEAVE, WOBBLE), t5)
    close_noise = noise_sd((WEAVE, CLOSE), t5)
    snr_noise = noise_sd((WEAVE, WOBBLE), t5, 10.0)
    t_short = np.arange(250) * DT
    w_imp = _impulse_window()
    t_imp, _, _, imp_peak = impulse_record(0)
    tau_imp = t_imp[(t_imp >= w_imp[0] - 1e-9) & (t_imp <= w_imp[1] + 1e-9)]
    tau_imp = tau_imp - tau_imp[0]
    crit = "every true mode matched by a resolved estimate within 5 CRLB sd in f and sigma"
    cases = [
        Case("easy 2-mode (2 Hz + 8 Hz, 2 % noise, 5 s)", crit, lambda s: make_easy(s), 1, 2,
             lambda: crlb_sd([WEAVE, WOBBLE], t5, easy_noise, 1)),
        Case("two modes 10 % apart (2.0 / 2.2 Hz)", crit, lambda s: make_easy(s, modes=(WEAVE, CLOSE)), 1, 2,
             lambda: crlb_sd([WEAVE, CLOSE], t5, close_noise, 1)),
        Case("offset + linear drift", crit,
             lambda s: make_easy(s, offset=0.005, drift=0.002), 2, 2,
             lambda: crlb_sd([WEAVE, WOBBLE], t5, easy_noise, 2, 0.005, 0.002)),
        Case("SNR 10 dB", crit, lambda s: make_easy(s, snr_db=10.0), 1, 2,
             lambda: crlb_sd([WEAVE, WOBBLE], t5, snr_noise, 1)),
        Case("impulse inside the record (auto window)", crit + " (CRLB for the auto window of seed 0)",
             None, 2, 2,
             lambda: crlb_sd(impulse_truth(w_imp[0]), tau_imp, 0.02 * imp_peak, 2)),
        Case("unknown order (1, 2 or 3 modes; seed % 3)", "the true K chosen and every mode matched as above",
             None, 1, None, None),
        Case("record too short for the slow mode (0.25 s)",
             "8 Hz mode resolved within 5 CRLB sd; the 2 Hz mode reported 'not resolved' (peer: within 5 % in f "
             "and 25 % in sigma, since it cannot say 'not resolved')", lambda s: make_easy(s, T=0.25), 1, 2,
             lambda: crlb_sd([WEAVE, WOBBLE], t_short, easy_noise, 1), short=True),
    ]
    return cases


ORDER_SETS = [(WEAVE,), (WEAVE, WOBBLE), (WEAVE, THIRD, WOBBLE)]


def record_for(case, seed):
    if case.name.startswith("impulse"):
        t, y, _, _ = impulse_record(seed)
        return Record(t, y, None, "auto")
    if case.name.startswith("unknown"):
        modes = ORDER_SETS[seed % 3]
        return make_easy(seed, modes=modes)
    return case.make(seed)


# ---------------------------------------------------------------------------------------------
# Scoring
# ---------------------------------------------------------------------------------------------

def match(truth, est, sd, tol=5.0):
    """Greedy one-to-one match by frequency; True when every true mode is within tol sd in f and sigma."""
    est = list(est)
    if len(est) < len(truth):
        return False, None
    pairs = []
    for m, (sf, ss) in zip(truth, sd):
        j = int(np.argmin([abs(e[0] - m.f_hz) for e in est]))
        e = est.pop(j)
        if abs(e[0] - m.f_hz) > tol * sf or abs(e[1] - m.sigma) > tol * ss:
            return False, None
        pairs.append(e)
    return True, pairs


def run_ours(case, rec):
    res = fit_decay(rec.y, time_s=rec.t, n_modes=case.n_modes, baseline=["none", "offset", "drift"][case.nb],
                    window=rec.window)
    return res


def timed(fn, repeat):
    """(result, best wall time of `repeat` calls) [s]."""
    best = math.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def realistic(n_logs: int, noise: str = "white") -> None:
    """Success rate and time per log on the realistic generator, ours against the peer, and the data's limit.

    Besides the issue's success rate, each log's Cramer-Rao bound of the weave and the wobble
    (``tests/core/fitting/realistic_crlb.py``: window from the pulse's end, rates of the real roots free,
    quantisation left out, so a lower bound) says whether the log carries them: "carried" when the
    5 % / 20 % tolerances are at least two bounds of frequency and decay rate.
    """
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core" / "fitting"))
    from realistic_crlb import mode_crlb
    from realistic_logs import log_set, mode_error
    from ttw_core.fitting import fit_log

    def ok(pairs, truth):
        good = []
        for pole in (truth.weave, truth.wobble):
            f = pole.imag / (2 * math.pi)
            near = [p for p in pairs if abs(p[0] - f) < 0.3 * f]
            if not near:
                return False
            ef, es = mode_error(*min(near, key=lambda p: abs(p[0] - f)), pole)
            good.append(ef <= 0.05 and es <= 0.20)
        return all(good)

    logs = log_set(n_logs, seed=0, noise=noise)
    ours_ok = peer_ok = peer_steer_ok = carried = ours_carried_ok = peer_carried_ok = 0
    ours_t, peer_t = [], []
    for log, truth in logs:
        bounds = mode_crlb(truth, float(log.time_s[-1]))
        carries = all(b[0] <= 0.025 and b[1] <= 0.10 for b in bounds.values())
        t0 = time.perf_counter()
        fit = fit_log(log)
        ours_t.append(time.perf_counter() - t0)
        good = fit.converged and ok([(m.frequency_hz, m.decay_rate_per_s) for m in fit.resolved_modes], truth)
        sel = (log.time_s >= fit.window[0] - 1e-9) & (log.time_s <= fit.window[1] + 1e-9)
        tau = log.time_s[sel] - log.time_s[sel][0]
        t0 = time.perf_counter()
        per_channel = {}
        for name in ("steer_angle", "tilt_lever_angle"):
            r = peer_fit(tau, log.channels[name][sel], 2, 2)
            per_channel[name] = [] if r is None else list(r[0])
        peer_t.append(time.perf_counter() - t0)
        # "best channel": each mode from whichever channel's fit lies nearer the truth (a choice only the truth
        # can make); "steer channel": both modes from the steer angle's fit.
        peer_good = ok(per_channel["steer_angle"] + per_channel["tilt_lever_angle"], truth)
        ours_ok += good
        peer_ok += peer_good
        peer_steer_ok += ok(per_channel["steer_angle"], truth)
        carried += carries
        ours_carried_ok += carries and good
        peer_carried_ok += carries and peer_good
    print(f"realistic logs ({n_logs}, {noise} noise, 30-100 km/h, ttw_ct15/29/46): "
          f"ours {ours_ok}/{n_logs} = {ours_ok / n_logs:.0%} in {np.median(ours_t) * 1e3:.0f} ms/log (median); "
          f"curve_fit from an FFT guess, best channel {peer_ok}/{n_logs} = {peer_ok / n_logs:.0%}, steer channel "
          f"{peer_steer_ok}/{n_logs} = {peer_steer_ok / n_logs:.0%}, in {np.median(peer_t) * 1e3:.0f} ms/log "
          f"(both channels); logs that carry both modes (Cramer-Rao): {carried}/{n_logs}, of which ours "
          f"{ours_carried_ok}, curve_fit best channel {peer_carried_ok}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=100, help="noise seeds per case (default 100)")
    ap.add_argument("--repeat", type=int, default=3, help="timing: best of this many runs per fit (default 3)")
    ap.add_argument("--realistic", type=int, default=54, help="realistic logs (default 54; 0 skips)")
    args = ap.parse_args(argv)
    n_seeds = args.seeds
    repeat = args.repeat
    if args.realistic:
        realistic(args.realistic, "white")
        realistic(args.realistic, "ar1")
    if n_seeds <= 0:
        return
    cases = build_cases()
    imp_truth = impulse_truth(_impulse_window()[0])
    t5 = np.arange(5000) * DT
    rows = []
    for case in cases:
        sd_ref = case.crlb() if case.crlb is not None else None
        ours_t, peer_t = [], []
        ours_ok, peer_ok = 0, 0
        ours_est, peer_est = [], []
        for seed in range(n_seeds):
            rec = record_for(case, seed)
            if case.name.startswith("impulse"):
                truth = imp_truth
            elif case.name.startswith("unknown"):
                truth = list(ORDER_SETS[seed % 3])
                sd_ref = crlb_sd(truth, t5, noise_sd(truth, t5), 1)
            else:
                truth = rec.truth
            # -- ours (timed as the best of `repeat` runs: the machine's other load only adds)
            res, dt_ours = timed(lambda: run_ours(case, rec), repeat)
            ours_t.append(dt_ours)
            est = [(m.frequency_hz, m.decay_rate_per_s) for m in res.modes if m.resolved]
            if case.short:
                fast_ok, pairs = match([WOBBLE], est, [sd_ref[1]])
                slow_reported = [m for m in res.modes if m.resolved and abs(m.frequency_hz - WEAVE.f_hz) < 1.0]
                ok = fast_ok and not slow_reported
                if ok:
                    ours_est.append([pairs[0][0], pairs[0][1]])
            elif case.name.startswith("unknown"):
                ok = res.n_modes == len(truth) and match(truth, est, sd_ref)[0]
            else:
                ok, pairs = match(truth, est, sd_ref)
                if ok:
                    ours_est.append([v for p in pairs for v in p])
            ours_ok += ok
            # -- peer, on the same samples and window
            if rec.window == "auto":
                sel = (rec.t >= res.window[0] - 1e-9) & (rec.t <= res.window[1] + 1e-9)
            else:
                sel = np.ones(rec.t.size, bool)
            tau, y = rec.t[sel] - rec.t[sel][0], rec.y[sel]
            if case.name.startswith("unknown"):
                pe, dt_peer = timed(lambda: peer_auto(tau, y, case.nb), repeat)
            else:
                r, dt_peer = timed(lambda: peer_fit(tau, y, len(truth), case.nb), repeat)
                pe = None if r is None else r[0]
            peer_t.append(dt_peer)
            if pe is None:
                continue
            if case.short:
                fast_ok, pairs = match([WOBBLE], pe, [sd_ref[1]])
                slow = min(pe, key=lambda e: abs(e[0] - WEAVE.f_hz))
                slow_ok = abs(slow[0] - WEAVE.f_hz) <= 0.05 * WEAVE.f_hz and \
                    abs(slow[1] - WEAVE.sigma) <= 0.25 * WEAVE.sigma
                pok = fast_ok and slow_ok and len(pe) == 2
                if fast_ok:
                    peer_est.append([pairs[0][0], pairs[0][1]])
            elif case.name.startswith("unknown"):
                pok = len(pe) == len(truth) and match(truth, pe, sd_ref)[0]
            else:
                pok, pairs = match(truth, pe, sd_ref)
                if pok:
                    peer_est.append([v for p in pairs for v in p])
            peer_ok += pok

        def ratio(ests):
            if case.crlb is None or len(ests) < 5:
                return "-"
            a = np.array(ests, dtype=float)
            ref = np.ravel(case.crlb()[1:] if case.short else case.crlb())   # short record: the 8 Hz mode
            r = np.nanstd(a, axis=0, ddof=1) / ref
            r = r[np.isfinite(r)]
            return f"{np.max(r):.2f}" if r.size else "-"

        rows.append((case.name, np.median(ours_t) * 1e3, ours_ok / n_seeds, ratio(ours_est),
                     np.median(peer_t) * 1e3, peer_ok / n_seeds, ratio(peer_est)))
        print(f"  done: {case.name}", file=sys.stderr)

    head = (f"{'case':46s} | {'ours ms':>8s} {'success':>8s} {'std/CRLB':>8s} | "
            f"{'peer ms':>8s} {'success':>8s} {'std/CRLB':>8s}")
    print(f"Eq. 9 fit vs scipy curve_fit, {n_seeds} seeds per case, fs = {FS_HZ:g} Hz, "
          f"BLAS threads = {os.environ.get('OPENBLAS_NUM_THREADS')}, time = median over seeds of the best of "
          f"{repeat} runs")
    print(head)
    print("-" * len(head))
    for name, ot, os_, orr, pt, ps, pr in rows:
        print(f"{name:46s} | {ot:8.2f} {os_:8.0%} {orr:>8s} | {pt:8.2f} {ps:8.0%} {pr:>8s}")
    print()
    print("std/CRLB: worst of (f, sigma) over the modes, over the successful seeds (short record: the 8 Hz mode, "
          "over the seeds where it was matched).")
    print("The peer is given the true number of modes, except in the unknown-order case (K = 1..3 by BIC).")
    for case in cases:
        print(f"success, {case.name}: {case.criterion}")
    # Our fit with K chosen automatically on the easy record (the peer is always given K).
    ts = []
    for seed in range(min(n_seeds, 30)):
        rec = make_easy(seed)
        ts.append(timed(lambda: fit_decay(rec.y, time_s=rec.t), repeat)[1])
    print(f"easy record with the number of modes chosen automatically (ours): median {np.median(ts) * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
