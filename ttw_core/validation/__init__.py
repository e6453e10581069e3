"""The validation loop: compare a model with track-test logs, diagnose what it
is missing, and (with the service) accept a candidate as a new vehicle version.

>>> from ttw_core.validation import compare, diagnose
>>> diagnose.__module__, compare.__module__
('ttw_core.validation.diagnose', 'ttw_core.validation.compare')
"""

from .compare import ChannelError, Comparison, LogComparison, ModeComparison, WindowError, compare
from .diagnose import Candidate, Diagnosis, diagnose
from .jointfit import JointFitResult, PulseEstimate, fit_logs
from .parameters import FreeParameter, apply_values, resolve

__all__ = ["compare", "Comparison", "LogComparison", "ChannelError", "ModeComparison", "WindowError",
           "diagnose", "Diagnosis", "Candidate", "fit_logs", "JointFitResult", "PulseEstimate",
           "FreeParameter", "resolve", "apply_values"]
