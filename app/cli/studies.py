"""The study commands: root locus, decay rate, mode shapes, the steering-impulse simulation, the Eq. 9 fit,
and the model and preset catalogues. Each calls :mod:`ttw_core` directly and formats its result.

Units: speeds in km/h and angles in degrees on the command line and in tables and CSV (column names carry the
unit: ``steer_angle_deg``, ``steer_torque_Nm``); JSON output keeps the core's SI units and says so in ``units``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from ttw_core.fitting import fit_log
from ttw_core.io import LogFormatError, read_log
from ttw_core.models import MODELS
from ttw_core.models.base import SpeedError
from ttw_core.params.presets import PRESETS
from ttw_core.simulation import HalfSinePulse, RectangularPulse, simulate
from ttw_core.stability import EigenSweep, eigen_sweep, mode_shapes
from ttw_core.units import kmh_to_mps, mps_to_kmh

from .args import CliError, Vehicle, expand_speeds_kmh, parse_overrides, parse_speeds, resolve_vehicle
from .output import complex_text, csv_text, emit, emit_json, pm_text, table

#: Rows of ``simulate``'s table between its extrema and pulse rows (``--every N`` sets a fixed step instead).
SIMULATE_EVEN_ROWS = 30
#: Local extrema listed per channel in ``simulate``'s table (the largest first; those above 10 % of its peak).
SIMULATE_EXTREMA_PER_CHANNEL = 4


def vehicle_of(args) -> Vehicle:
    return resolve_vehicle(args.preset, args.model, parse_overrides(args.set, args.params_file))


# -- eigenvalue sweeps -------------------------------------------------------------------

def _sweep(args) -> tuple[Vehicle, list[float], EigenSweep]:
    vehicle = vehicle_of(args)
    speeds = expand_speeds_kmh(parse_speeds(args.speeds))
    # Unlike the API (422), the command line drops speeds below the model's range and says so.
    vmin_kmh = float(mps_to_kmh(vehicle.model.min_speed_mps()))
    kept = [v for v in speeds if v > vmin_kmh] if vmin_kmh > 0 else [v for v in speeds if v >= 0]
    if len(kept) < len(speeds):
        print(f"note: {len(speeds) - len(kept)} speed(s) at or below {vmin_kmh:.4g} km/h, the lowest speed of "
              f"{vehicle.model_name} with these parameters, left out", file=sys.stderr)
        if not kept:
            raise CliError("--speeds: no speed inside the model's range")
    try:
        sweep = eigen_sweep(vehicle.model, kmh_to_mps(np.asarray(kept, dtype=float)))
    except SpeedError as exc:
        raise CliError(f"--speeds: {exc}") from None
    return vehicle, kept, sweep


def _modes(sweep: EigenSweep, all_modes: bool):
    return [m for m in sweep.modes if all_modes or not m.label.startswith("neutral_")]


def _critical_lines(sweep: EigenSweep) -> str:
    crit = [c for c in sweep.critical_speeds if math.isfinite(c.speed_mps)]
    if not crit:
        return "critical speeds: none in this range\n"
    return "critical speeds:\n" + "".join(
        f"  {c.label:<12} {float(mps_to_kmh(c.speed_mps)):8.2f} km/h  {c.frequency_hz:7.3f} Hz  {c.direction}\n"
        for c in crit)


def _sweep_json(vehicle: Vehicle, speeds: list[float], sweep: EigenSweep) -> dict[str, Any]:
    return {"vehicle": vehicle.label, "model": vehicle.model_name, "speeds_kmh": speeds,
            "units": {"real_part_per_s": "1/s", "imag_rad_per_s": "rad/s", "frequency_hz": "Hz"},
            "modes": [{"label": m.label, "real_part_per_s": m.real_part_per_s.tolist(),
                       "imag_rad_per_s": m.eigenvalues.imag.tolist(), "frequency_hz": m.frequency_hz.tolist(),
                       "damping_ratio": [None if not math.isfinite(z) else z for z in m.damping_ratio.tolist()]}
                      for m in sweep.modes],
            "critical_speeds": [{"label": c.label, "speed_kmh": float(mps_to_kmh(c.speed_mps)),
                                 "frequency_hz": float(c.frequency_hz), "direction": c.direction}
                                for c in sweep.critical_speeds if math.isfinite(c.speed_mps)]}


def cmd_root_locus(args) -> None:
    vehicle, speeds, sweep = _sweep(args)
    if args.format == "json":
        return emit_json(_sweep_json(vehicle, speeds, sweep), args.output)
    modes = _modes(sweep, args.all_modes)
    if args.format == "csv":
        rows = [[v, m.label, float(m.real_part_per_s[k]), float(m.eigenvalues[k].imag), float(m.frequency_hz[k]),
                 float(m.damping_ratio[k])] for k, v in enumerate(speeds) for m in modes]
        return emit(csv_text(["speed_kmh", "mode", "real_part_per_s", "imag_rad_per_s", "frequency_hz",
                              "damping_ratio"], rows), args.output)
    header = ["speed_kmh"] + [f"{m.label} {q}" for m in modes for q in ("Re_1/s", "f_Hz", "zeta")]
    rows = [[v] + [float(x) for m in modes for x in (m.real_part_per_s[k], m.frequency_hz[k], m.damping_ratio[k])]
            for k, v in enumerate(speeds)]
    emit(f"{vehicle.label} ({vehicle.model_name}): per mode Re(lambda) [1/s] (> 0 unstable), damped frequency [Hz] "
         f"and damping ratio\n" + table(header, rows) + _critical_lines(sweep), args.output)


def cmd_decay_rate(args) -> None:
    vehicle, speeds, sweep = _sweep(args)
    if args.format == "json":
        return emit_json(_sweep_json(vehicle, speeds, sweep), args.output)
    modes = _modes(sweep, args.all_modes)
    if args.format == "csv":
        rows = [[v, m.label, float(m.real_part_per_s[k])] for k, v in enumerate(speeds) for m in modes]
        return emit(csv_text(["speed_kmh", "mode", "real_part_per_s"], rows), args.output)
    header = ["speed_kmh"] + [f"{m.label} Re_1/s" for m in modes]
    rows = [[v] + [float(m.real_part_per_s[k]) for m in modes] for k, v in enumerate(speeds)]
    emit(f"{vehicle.label} ({vehicle.model_name}): real part of each mode [1/s] (> 0 unstable)\n"
         + table(header, rows) + _critical_lines(sweep), args.output)


# -- mode shapes -----------------------------------------------------------------------------

def cmd_mode_shapes(args) -> None:
    vehicle = vehicle_of(args)
    try:
        shapes = mode_shapes(vehicle.model, float(kmh_to_mps(args.speed)))
    except SpeedError as exc:
        raise CliError(f"--speed: {exc}") from None
    units = dict(zip(vehicle.model.state_names, vehicle.model.state_units))
    if args.format == "json":
        return emit_json({"vehicle": vehicle.label, "model": vehicle.model_name, "speed_kmh": args.speed,
                          "normalisation": "steer component = 1 where it is not negligible",
                          "modes": [{"label": s.label, "eigenvalue": {"re": s.eigenvalue.real, "im": s.eigenvalue.imag},
                                     "frequency_hz": s.frequency_hz,
                                     "damping_ratio": s.damping_ratio if math.isfinite(s.damping_ratio) else None,
                                     "shape": [{"state": n, "unit": units.get(n, ""), "re": z.real, "im": z.imag,
                                                "magnitude": abs(z), "phase_deg": math.degrees(math.atan2(z.imag, z.real))}
                                               for n, z in s.shape.items()]}
                                    for s in shapes]}, args.output)
    shown = [s for s in shapes if args.all_modes or not s.label.startswith("neutral_")]
    coordinates = set(vehicle.model.all_dof_names)
    rows = [[s.label, n, f"{units.get(n, '')}/rad", abs(z),
             math.degrees(math.atan2(z.imag, z.real)) if abs(z) > 0 else 0.0]
            for s in shown for n, z in s.shape.items()
            if args.format == "csv" or args.states or n in coordinates]
    header = ["mode", "state", "magnitude_unit", "magnitude", "phase_deg"]
    if args.format == "csv":
        return emit(csv_text(header, rows), args.output)
    text = (f"{vehicle.label} ({vehicle.model_name}) at {args.speed:g} km/h; each shape relative to the steer "
            f"angle: magnitude per rad of steer, phase against it [deg]"
            f"{'' if args.states else ' (coordinates only; --states for the rates and lag states)'}\n")
    for s in shown:
        zeta = "-" if not math.isfinite(s.damping_ratio) else f"{s.damping_ratio:.4g}"
        text += (f"{s.label}: lambda = {complex_text(complex(s.eigenvalue))} 1/s (Re {s.eigenvalue.real:.4g} 1/s), "
                 f"{s.frequency_hz:.4g} Hz, zeta {zeta}\n")
    emit(text + table(header, rows, left=3), args.output)


# -- time histories ---------------------------------------------------------------------------

def column_name(name: str, unit: str) -> tuple[str, float]:
    """The CSV/table column of a core series and the factor that converts it (angles to degrees).

    >>> column_name("steer_angle", "rad")
    ('steer_angle_deg', 57.29577951308232)
    >>> column_name("steer_torque_Nm", "N m")
    ('steer_torque_Nm', 1.0)
    """
    if name == "time_s":
        return name, 1.0
    if name == "steer_torque_Nm":
        return "steer_torque_Nm", 1.0
    suffix = {"rad": ("deg", math.degrees(1.0)), "rad/s": ("deg_per_s", math.degrees(1.0)), "m": ("m", 1.0),
              "m/s": ("mps", 1.0), "N m": ("Nm", 1.0)}.get(unit, (unit.replace(" ", "").replace("/", "_per_"), 1.0))
    return f"{name}_{suffix[0]}", suffix[1]


def shown_rows(time_s: np.ndarray, torque: np.ndarray, channels: dict[str, np.ndarray], *,
               even_rows: int = SIMULATE_EVEN_ROWS, every: int | None = None,
               extrema_per_channel: int = SIMULATE_EXTREMA_PER_CHANNEL) -> tuple[list[int], dict[int, str]]:
    """The samples a short table shows, and a note for the special ones.

    ``every`` given: every ``every``-th sample. Otherwise ``even_rows`` evenly spaced samples, plus the
    pulse's start, peak and end and, per channel, its largest local extrema (at most
    ``extrema_per_channel``, those above 10 % of the channel's peak), so that neither the torque pulse
    nor the first peak of the response falls between rows.
    """
    n = len(time_s)
    if every is not None:
        return list(range(0, n, every)), {}
    keep = set(np.unique(np.linspace(0, n - 1, max(2, even_rows)).round().astype(int)).tolist())
    notes: dict[int, str] = {}

    def mark(i: int, text: str) -> None:
        keep.add(i)
        notes[i] = f"{notes[i]}; {text}" if i in notes else text

    active = np.flatnonzero(np.abs(torque) > 1e-12 * max(1.0, float(np.max(np.abs(torque), initial=0.0))))
    if active.size:
        mark(int(active[0]), "pulse start")
        mark(int(active[np.argmax(np.abs(torque[active]))]), "pulse peak")
        mark(int(active[-1]), "pulse end")
    for name, x in channels.items():
        if n < 3 or not np.any(x):
            continue
        d = np.diff(x)
        ext = np.flatnonzero(d[:-1] * d[1:] < 0) + 1
        peak = float(np.max(np.abs(x)))
        ext = [int(i) for i in ext if abs(x[i]) >= 0.1 * peak]
        for i in sorted(sorted(ext, key=lambda i: -abs(x[i]))[:extrema_per_channel]):
            mark(i, f"{name} {'max' if x[i] > 0 else 'min'}")
    return sorted(keep), notes


def _torque(args):
    if args.pulse == "half_sine":
        return HalfSinePulse(args.peak_Nm, args.pulse_s, args.start_s)
    return RectangularPulse(args.peak_Nm, args.pulse_s, args.start_s)


def cmd_simulate(args) -> None:
    vehicle = vehicle_of(args)
    if args.every is not None and args.every < 1:
        raise CliError("--every: must be a positive whole number of samples")
    n = int(math.floor(args.duration * args.rate * (1 + 1e-12) + 1e-9) + round(args.pre_trigger * args.rate) + 1)
    if n > args.max_samples:
        raise CliError(f"--duration/--rate: {n} samples, more than {args.max_samples} (--max-samples)")
    try:
        res = simulate(vehicle.model, float(kmh_to_mps(args.speed)), _torque(args), duration_s=args.duration,
                       sample_rate_hz=args.rate, pre_trigger_s=args.pre_trigger, method=args.method)
    except SpeedError as exc:
        raise CliError(f"--speed: {exc}") from None
    except ValueError as exc:
        raise CliError(str(exc)) from None
    series = {"time_s": res.time_s, "steer_torque_Nm": res.steer_torque_Nm, **res.outputs,
              **(res.states if args.states else {})}
    if args.format == "json":
        return emit_json({"vehicle": vehicle.label, "model": vehicle.model_name, "speed_kmh": args.speed,
                          "method": res.method, "sample_rate_hz": res.sample_rate_hz, "n_samples": res.n_samples,
                          "terminated": bool(res.terminated), "termination_reason": res.termination_reason,
                          "units": {k: res.units.get(k, "") for k in series},
                          "series": {k: np.asarray(v, float).tolist() for k, v in series.items()}}, args.output, None)
    columns = [column_name(k, res.units.get(k, "")) for k in series]
    data = [np.asarray(v, dtype=float) * f for v, (_, f) in zip(series.values(), columns)]
    header = [c for c, _ in columns]
    if args.format == "csv":
        rows = np.column_stack(data).tolist()
        return emit(csv_text(header, rows), args.output)
    shown_channels = {c: d for c, d in zip(header, data) if c.endswith("_deg")}
    idx, notes = shown_rows(data[0], data[1], shown_channels, every=args.every)
    rows = [[float(d[i]) for d in data] + [notes.get(i, "")] for i in idx]
    how = (f"every {args.every}th sample" if args.every else
           f"{len(idx)} of them: evenly spaced, the pulse and each angle's largest extrema (--every N for a fixed step)")
    text = (f"{vehicle.label} ({vehicle.model_name}) at {args.speed:g} km/h, {res.method}: {res.n_samples} samples "
            f"at {res.sample_rate_hz:g} Hz, {how}; --format csv for all\n")
    for c, d in shown_channels.items():
        k = int(np.argmax(np.abs(d)))
        text += f"peak |{c}| {abs(d[k]):.4g} at t = {data[0][k]:.4g} s\n"
    if res.terminated:
        text += f"terminated: {res.termination_reason}\n"
    emit(text + table(header + ["note"], rows), args.output)


# -- the Eq. 9 fit -------------------------------------------------------------------------------

def cmd_fit(args) -> None:
    path = Path(args.file)
    if not path.is_file():
        raise CliError(f"{path}: no such file")
    try:
        log = read_log(path, speed_kmh=args.speed, castor_trail_mm=args.castor_trail_mm)
    except LogFormatError as exc:
        raise CliError(f"{path.name}: {exc}") from None
    if args.window is None:
        window: Any = "auto"
    else:
        try:
            start_s, stop_s = (float(x) for x in args.window.split(":"))
        except ValueError:
            raise CliError(f"--window: expected start_s:stop_s, got {args.window!r}") from None
        window = (start_s, stop_s)
    if args.n_modes is not None and args.n_modes < 1:
        raise CliError("--n-modes: must be at least 1")
    try:
        fit = fit_log(log, n_modes=args.n_modes, n_real=args.n_real, real_terms=args.real_terms,
                      baseline=args.baseline, window=window)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.format == "json":
        return emit_json(fit.to_dict(), args.output)
    header = ["frequency_hz", "frequency_hz_se", "decay_rate_per_s", "decay_rate_per_s_se", "damping_ratio",
              "damping_ratio_se", "resolved"]
    if args.format == "csv":
        rows = [[m.frequency_hz, m.frequency_hz_se, m.decay_rate_per_s, m.decay_rate_per_s_se, m.damping_ratio,
                 m.damping_ratio_se, "yes" if m.resolved else "no"] for m in fit.modes]
        return emit(csv_text(header, rows), args.output)
    rows = [[pm_text(m.frequency_hz, m.frequency_hz_se), pm_text(m.decay_rate_per_s, m.decay_rate_per_s_se),
             pm_text(m.damping_ratio, m.damping_ratio_se), "yes" if m.resolved else f"no: {m.note}"]
            for m in fit.modes]
    r2 = "-" if fit.r_squared is None or not math.isfinite(fit.r_squared) else f"{fit.r_squared:.4g}"
    text = (f"{path.name}: {log.n_samples} samples at {log.sample_rate_hz:.6g} Hz, {log.speed_kmh:g} km/h; "
            f"window {fit.window[0]:.3f}-{fit.window[1]:.3f} s ({fit.window_method}), R^2 {r2}; "
            f"± one standard error\n")
    text += table(["f [Hz]", "sigma [1/s]", "zeta", "resolved"], rows)
    for r in fit.real_terms:
        text += f"real term: Re(lambda) {pm_text(r.real_part_per_s, r.real_part_per_s_se)} 1/s\n"
    text += "".join(f"note: {n}\n" for n in fit.notes)
    emit(text, args.output)


# -- catalogues -------------------------------------------------------------------------------------

def cmd_models(args) -> None:
    rows = []
    for name in sorted(MODELS):
        cls = MODELS[name]
        model = cls()
        rows.append({"name": name, "description": cls.description, "states": list(model.state_names),
                     "state_units": list(model.state_units), "min_speed_kmh": float(mps_to_kmh(model.min_speed_mps()))})
    if args.format == "json":
        return emit_json(rows, args.output)
    emit("".join(f"{r['name']:<22} {len(r['states']):2d} states, from {r['min_speed_kmh']:.3g} km/h  {r['description']}\n"
                 for r in rows), args.output)


def cmd_presets(args) -> None:
    if args.name:
        if args.name not in PRESETS:
            raise CliError(f"preset {args.name!r} not found; known presets: {', '.join(sorted(PRESETS))}")
        p = PRESETS[args.name]
        return emit_json({"name": p.name, "model": p.model, "description": p.description, "source": p.source,
                          "parameters": p.params.model_dump(mode="json")}, args.output)
    if args.format == "json":
        return emit_json([{"name": p.name, "model": p.model, "description": p.description, "source": p.source}
                          for _, p in sorted(PRESETS.items())], args.output)
    emit("".join(f"{p.name:<24} {p.model:<20} {p.description}\n" for _, p in sorted(PRESETS.items())), args.output)


__all__ = ["cmd_decay_rate", "cmd_fit", "cmd_mode_shapes", "cmd_models", "cmd_presets", "cmd_root_locus",
           "cmd_simulate", "column_name", "pm_text", "shown_rows"]
