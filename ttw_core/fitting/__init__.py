"""The Eq. 9 fit: decaying exponentials fitted to a free decay (Amati et al. 2011, Sect. 5, Figs. 14-15).

Modules: :mod:`.basis` (the model as a separable basis), :mod:`.pencil`
(matrix-pencil starting values), :mod:`.varpro` (variable-projection least
squares), :mod:`.whiteness` (Ljung-Box), :mod:`.result` (frozen results),
:mod:`.eq9` (:func:`fit_decay`, :func:`fit_log`).
"""

from .eq9 import RESOLUTION_RULES, fit_decay, fit_log
from .result import FitResult, ModeEstimate, OrderCandidate, OrderSelection, RealTermEstimate, WhitenessTest

__all__ = [
    "fit_decay", "fit_log", "FitResult", "ModeEstimate", "RealTermEstimate", "OrderSelection", "OrderCandidate",
    "WhitenessTest", "RESOLUTION_RULES",
]
