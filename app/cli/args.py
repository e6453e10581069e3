"""Reading the command line's arguments into core objects: speeds, parameter overrides, the vehicle.

Everything here calls :mod:`ttw_core` directly (no web layer). Errors are :class:`CliError`
naming the option (``--speeds``, ``--set``, ``--preset``) or the parameter
(``parameters.castor_trail_m``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from pydantic import ValidationError

from ttw_core.models import MODELS, build_model, get_model_class
from ttw_core.models.base import Model
from ttw_core.params.presets import PRESETS

#: The vehicle of every study command given neither ``--preset`` nor ``--model``: the TTW of
#: Amati 2011 Table 4 (castor trail 29 mm, the equivalent motorcycle model).
DEFAULT_PRESET = "ttw_ct29"
#: Most speeds one sweep may hold (a typo such as ``15:120:0.00001`` fails at once, naming ``--speeds``).
MAX_SPEEDS = 100_000


class CliError(Exception):
    """Invalid input; the message names the option or parameter. Exit status 2."""


def parse_speeds(text: str) -> Any:
    """``'5:120:5'`` -> {start, stop, step}; ``'10,20'`` -> [10, 20]; ``'60'`` -> [60] (km/h)."""
    text = text.strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            return {"start": parts[0], "stop": parts[1], "step": parts[2]}
        return [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise CliError(f"--speeds: expected start:stop:step or a comma-separated list of km/h, got {text!r}") from None


def expand_speeds_kmh(spec: Any) -> list[float]:
    """The speeds of :func:`parse_speeds`' result as a list of km/h (stop included, float noise rounded off).

    >>> expand_speeds_kmh({"start": 15, "stop": 30, "step": 5})
    [15.0, 20.0, 25.0, 30.0]
    >>> expand_speeds_kmh({"start": 0.1, "stop": 0.3, "step": 0.1})
    [0.1, 0.2, 0.3]
    """
    if isinstance(spec, dict):
        start, stop, step = spec["start"], spec["stop"], spec["step"]
        if not all(math.isfinite(x) for x in (start, stop, step)):
            raise CliError("--speeds: start, stop and step must be finite")
        if step <= 0:
            raise CliError(f"--speeds: step must be > 0 km/h, got {step:g}")
        if stop < start:
            raise CliError(f"--speeds: stop ({stop:g}) is below start ({start:g})")
        n = int(math.floor((stop - start) / step * (1 + 1e-12) + 1e-9)) + 1
        if n > MAX_SPEEDS:
            raise CliError(f"--speeds: {n} speeds, more than {MAX_SPEEDS}")
        return [float(x) for x in np.round(start + step * np.arange(n), 9)]
    if not spec:
        raise CliError("--speeds: no speed given")
    if not all(math.isfinite(x) for x in spec):
        raise CliError("--speeds: speeds must be finite")
    if len(spec) > MAX_SPEEDS:
        raise CliError(f"--speeds: {len(spec)} speeds, more than {MAX_SPEEDS}")
    return [float(x) for x in spec]


def parse_overrides(pairs: Sequence[str], params_file: str | None) -> dict[str, Any] | None:
    """``--set a=1 --set tyre_shape.side_force_shape=1.2`` (values read as JSON when they parse)."""
    out: dict[str, Any] = {}
    if params_file:
        try:
            out = json.loads(Path(params_file).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise CliError(f"--params-file: {exc}") from None
        if not isinstance(out, dict):
            raise CliError("--params-file: expected a JSON object of parameter overrides")
    for pair in pairs:
        if "=" not in pair:
            raise CliError(f"--set: expected name=value, got {pair!r}")
        key, raw = pair.split("=", 1)
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        node = out
        *parents, leaf = key.strip().split(".")
        for p in parents:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise CliError(f"--set {key}: {p} is not a nested parameter set")
        node[leaf] = value
    return out or None


def validation_message(exc: ValidationError, prefix: str = "parameters") -> str:
    """pydantic's errors as ``parameters.castor_trail_m: Input should be ...`` lines."""
    lines = []
    for e in exc.errors():
        loc = ".".join(str(p) for p in (prefix, *e.get("loc", ())) if p != "")
        lines.append(f"{loc}: {e.get('msg')}")
    return "\n".join(lines)


@dataclass(frozen=True)
class Vehicle:
    """The vehicle a study command runs on: its label, model name and the built core model."""

    label: str
    model_name: str
    model: Model


def resolve_vehicle(preset: str | None, model: str | None, overrides: dict[str, Any] | None) -> Vehicle:
    """A built core model from ``--preset`` / ``--model`` / overrides; :data:`DEFAULT_PRESET` without either."""
    if preset is None and model is None:
        preset = DEFAULT_PRESET
    if preset is not None:
        if preset not in PRESETS:
            raise CliError(f"--preset: unknown preset {preset!r}; known presets: {', '.join(sorted(PRESETS))}")
        p = PRESETS[preset]
        if model is not None and model != p.model:
            raise CliError(f"--model: preset {preset!r} is for model {p.model!r}, not {model!r}")
        model = p.model
    if model not in MODELS:
        raise CliError(f"--model: unknown model {model!r}; known models: {', '.join(sorted(MODELS))}")
    try:
        params = (PRESETS[preset].params.with_overrides(overrides or {}) if preset is not None
                  else get_model_class(model).parameter_class.model_validate(overrides or {}))
        built = build_model(model, params)
    except ValidationError as exc:
        raise CliError(validation_message(exc)) from None
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise CliError(f"parameters: {exc}") from None
    label = preset if preset is not None else model
    if overrides:
        label += " (with --set overrides)"
    return Vehicle(label, model, built)
