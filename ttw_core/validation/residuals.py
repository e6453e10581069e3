"""Residual diagnostics: effective sample size, spectrum peaks, whiteness.

Residuals of a 1 kHz record are coloured (model error is smooth; sensors are
often filtered), so counting every sample as independent evidence would let an
information criterion "discover" effects in noise. The effective number of
independent samples is estimated from the residual autocorrelation with Geyer's
initial-positive-sequence rule: ``N_eff = N / tau``, ``tau = 1 + 2 sum_k rho_k``
summed over lag pairs while ``rho_2m + rho_2m+1 > 0`` (Geyer 1992, Stat. Sci. 7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal
import scipy.stats


@dataclass(frozen=True)
class SpectrumPeak:
    """A dominant peak of a residual's power spectrum."""

    frequency_hz: float
    power_fraction: float   # share of the residual power within +-1 bin of the peak


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Sample autocorrelation rho_0..rho_max_lag (FFT, biased estimator)."""
    x = np.asarray(x, float) - np.mean(x)
    n = x.size
    max_lag = int(min(max_lag, n - 1))
    f = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[: max_lag + 1]
    return ac / ac[0] if ac[0] > 0 else np.zeros(max_lag + 1)


def integrated_time(x: np.ndarray, max_lag: int | None = None) -> float:
    """Integrated autocorrelation time tau >= 1 (in samples), Geyer's initial positive sequence."""
    n = np.asarray(x).size
    if n < 8:
        return 1.0
    rho = autocorrelation(x, max_lag or min(n // 3, 2000))
    tau = 1.0
    for m in range(0, (rho.size - 1) // 2):
        pair = rho[2 * m + 1] + (rho[2 * m + 2] if 2 * m + 2 < rho.size else 0.0)
        if pair <= 0:
            break
        tau += 2.0 * pair
    return float(max(tau, 1.0))


def effective_samples(series: list[np.ndarray]) -> float:
    """Sum over series of N_i / tau_i."""
    return float(sum(s.size / integrated_time(s) for s in series if s.size))


def spectrum_peaks(x: np.ndarray, rate_hz: float, *, n_peaks: int = 3, fmax_hz: float = 50.0) -> tuple[SpectrumPeak, ...]:
    """Dominant peaks of the Welch power spectrum of a residual (below ``fmax_hz``)."""
    x = np.asarray(x, float)
    if x.size < 64:
        return ()
    nper = int(min(x.size, max(256, 2 ** int(np.log2(x.size / 2)))))
    f, p = scipy.signal.welch(x - x.mean(), fs=rate_hz, nperseg=nper)
    keep = f <= fmax_hz
    f, p = f[keep], p[keep]
    total = float(p.sum())
    if total <= 0:
        return ()
    idx, _ = scipy.signal.find_peaks(p)
    idx = idx[np.argsort(-p[idx])][:n_peaks]
    out = []
    for i in idx:
        share = float(p[max(i - 1, 0): i + 2].sum() / total)
        out.append(SpectrumPeak(float(f[i]), share))
    return tuple(out)


def ljung_box(x: np.ndarray, lags: int = 20) -> tuple[float, float]:
    """Ljung-Box Q statistic and p-value of a residual (H0: white)."""
    x = np.asarray(x, float)
    n = x.size
    lags = int(min(lags, max(1, n // 5)))
    rho = autocorrelation(x, lags)[1:]
    q = n * (n + 2) * float(np.sum(rho ** 2 / (n - np.arange(1, lags + 1))))
    return q, float(scipy.stats.chi2.sf(q, lags))
