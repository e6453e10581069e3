"""ttw_core: the physics of ttw, importable without the web stack.

Stability and validation studies of tilting vehicles after Amati, Festini,
Pelizza & Tonoli (2011), *Dynamic modelling and experimental validation of
three wheeled tilting vehicles*, Vehicle System Dynamics 49(6), 889-914.

SI units inside: metres, kilograms, seconds, radians, newtons.
"""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("ttw")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
