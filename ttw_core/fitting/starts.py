"""Starting values of the Eq. 9 fit: matrix-pencil poles, periodogram peaks, and nested starts.

A K-mode fit starts from the pencil's K most energetic complex poles, from the
(K-1)-mode fit plus the damped sinusoid that best explains what it leaves, and
from periodogram peaks; a fit with R real terms also from the (R-1) fit plus the
best real exponential (:func:`best_real_start`).
"""

from __future__ import annotations

import math

import numpy as np

from . import varpro
from .basis import ModelSpec
from .pencil import best_damped_sinusoid, pencil_poles, pole_energies

__all__ = ["StartValues", "nested_start", "best_real_start"]


class StartValues:
    """Candidate poles from one matrix pencil of the (weighted) record, ranked by energy; periodogram peaks
    when the pencil has too few."""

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


def nested_start(prev: varpro.VarproSolution, prev_spec: ModelSpec, Yw, dt, n_modes: int) -> np.ndarray:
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


def best_real_start(resid: np.ndarray, Phi: np.ndarray, mask: np.ndarray, dt: float) -> float:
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
