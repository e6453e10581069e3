"""The Eq. 9 fit: decaying exponentials fitted to a free decay (Amati et al. 2011, Sect. 5, Figs. 14-15).

Modules: :mod:`.window` (the hit, the free-decay window, window checks),
:mod:`.inputs` (the fit's record and options, block averaging for the order
search), :mod:`.basis` (the model as a separable basis), :mod:`.pencil`
(matrix-pencil poles), :mod:`.starts` (starting values), :mod:`.varpro`
(variable-projection least squares), :mod:`.order` (valid fits, the choice of K
and R), :mod:`.noise` (AR noise model, prewhitening, effective sample size),
:mod:`.whiteness` (Ljung-Box), :mod:`.rules` (the "not resolved" rule),
:mod:`.weakid` (mode intervals robust to a weakly identified real term),
:mod:`.assemble` (covariance and result), :mod:`.result` (frozen results),
:mod:`.eq9` (:func:`fit_decay`, :func:`fit_log`).
"""

from .eq9 import RESOLUTION_RULES, fit_decay, fit_log
from .noise import ARNoise
from .result import FitResult, ModeEstimate, OrderCandidate, OrderSelection, RealTermEstimate, WhitenessTest
from .window import DecayWindow, ImpulseInfo, decay_window, detect_impulse, free_decay_window

__all__ = [
    "fit_decay", "fit_log", "FitResult", "ModeEstimate", "RealTermEstimate", "OrderSelection", "OrderCandidate",
    "WhitenessTest", "RESOLUTION_RULES", "ARNoise", "DecayWindow", "ImpulseInfo", "decay_window",
    "detect_impulse", "free_decay_window",
]
