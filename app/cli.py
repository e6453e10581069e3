"""``ttw``: serve the API, or run a study without a browser.

Examples::

    ttw serve --host 0.0.0.0 --port 8000
    ttw presets
    ttw root-locus --preset ttw_ct29 --speeds 5:120:5
    ttw root-locus --preset ttw_ct29 --set castor_trail_m=0.046 --speeds 10,20,40 --format csv -o ct46.csv
    ttw decay-rate --preset meijaard2007_benchmark --speeds 1:40:1 --format json
    ttw mode-shapes --preset ttw_ct29 --speed 60
    ttw simulate --preset ttw_ct29 --speed 65 --peak-nm 20 --pulse-s 0.05 --duration 3 --format csv
    ttw fit run3.csv --speed 77 --n-modes 2
    ttw db upgrade

Speeds are km/h: ``start:stop:step`` (stop included), a comma list, or one value. Exit
status: 0 ok, 2 invalid input (the message names the field), 1 anything else.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from pydantic import ValidationError


class CliError(Exception):
    pass


# -- argument helpers -------------------------------------------------------------------

def parse_speeds(text: str) -> Any:
    """``'5:120:5'`` -> {start, stop, step}; ``'10,20'`` -> [10, 20]; ``'60'`` -> [60]."""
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


def _spec(args) -> dict[str, Any]:
    if not args.preset and not args.model:
        raise CliError("give --preset or --model")
    return {"model": args.model, "preset": args.preset, "parameters": parse_overrides(args.set, args.params_file)}


def _emit(text: str, output: str | None) -> None:
    if output:
        Path(output).write_text(text)
        print(f"wrote {output}", file=sys.stderr)
    else:
        sys.stdout.write(text)


def _fmt(x: Any, width: int = 10) -> str:
    if x is None:
        return "-".rjust(width)
    return f"{x:{width}.4g}"


def _table(header: list[str], rows: list[list[Any]]) -> str:
    widths = [max(len(h), 10) for h in header]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths))]
    for row in rows:
        lines.append("  ".join(c.rjust(w) if isinstance(c, str) else _fmt(c, w) for c, w in zip(row, widths)))
    return "\n".join(lines) + "\n"


def _csv(header: list[str], rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([["" if c is None else c for c in r] for r in rows])
    return buf.getvalue()


def _critical_lines(result: dict[str, Any]) -> str:
    crit = result.get("critical_speeds") or []
    if not crit:
        return "critical speeds: none in this range\n"
    return "critical speeds:\n" + "".join(
        f"  {c['label']:<12} {c['speed_kmh']:8.2f} km/h  {c['frequency_hz']:7.3f} Hz  {c['direction']}\n" for c in crit)


# -- studies ------------------------------------------------------------------------------

def _sweep(kind: str, args) -> dict[str, Any]:
    from .core.config import Settings
    from .schemas.analyses import SweepRequest
    from .services.analyses import expand_speeds, sweep_task
    from .services.parameters import resolve_parameters
    from .services.results import run_task

    from ttw_core.models import build_model
    from ttw_core.units import mps_to_kmh

    request = SweepRequest(**_spec(args), speeds_kmh=parse_speeds(args.speeds))
    resolved = resolve_parameters(request.model, request.preset, request.parameters)
    speeds = expand_speeds(request.speeds_kmh, Settings().max_speeds_per_sweep)
    # Unlike the API (422), the command line drops speeds below the model's range and says so.
    vmin_kmh = float(mps_to_kmh(build_model(resolved.model, resolved.params).min_speed_mps()))
    kept = [v for v in speeds if v > vmin_kmh]
    if len(kept) < len(speeds):
        print(f"note: {len(speeds) - len(kept)} speed(s) at or below {vmin_kmh:.4g} km/h, the lowest speed of "
              f"{resolved.model} with these parameters, left out", file=sys.stderr)
        if not kept:
            raise CliError("--speeds: no speed inside the model's range")
        speeds = kept
    return run_task(sweep_task(kind, resolved, speeds)).model_dump(mode="json", exclude={"cached"})


def _shown(result: dict[str, Any], args) -> list[dict[str, Any]]:
    """Modes for tables and CSV: without the neutral ones unless --all-modes."""
    return [m for m in result["modes"] if args.all_modes or not m["label"].startswith("neutral_")]


def cmd_root_locus(args) -> None:
    result = _sweep("root-locus", args)
    if args.format == "json":
        return _emit(json.dumps(result, indent=1) + "\n", args.output)
    modes = _shown(result, args)
    if args.format == "csv":
        rows = [[v, m["label"], z["re"], z["im"], m["frequency_hz"][k], m["damping_ratio"][k]]
                for k, v in enumerate(result["speeds_kmh"]) for m in modes for z in [m["eigenvalues"][k]]]
        return _emit(_csv(["speed_kmh", "mode", "re_per_s", "im_rad_per_s", "frequency_hz", "damping_ratio"], rows),
                     args.output)
    header = ["speed_kmh"] + [f"{m['label']} {q}" for m in modes for q in ("f_Hz", "zeta")]
    rows = [[v] + [x for m in modes for x in (m["frequency_hz"][k], m["damping_ratio"][k])]
            for k, v in enumerate(result["speeds_kmh"])]
    _emit(f"{result['model']}: frequency [Hz] and damping ratio per mode\n" + _table(header, rows)
          + _critical_lines(result), args.output)


def cmd_decay_rate(args) -> None:
    result = _sweep("decay-rate", args)
    if args.format == "json":
        return _emit(json.dumps(result, indent=1) + "\n", args.output)
    modes = _shown(result, args)
    if args.format == "csv":
        rows = [[v, m["label"], m["real_part_per_s"][k]] for k, v in enumerate(result["speeds_kmh"]) for m in modes]
        return _emit(_csv(["speed_kmh", "mode", "real_part_per_s"], rows), args.output)
    header = ["speed_kmh"] + [f"{m['label']} Re" for m in modes]
    rows = [[v] + [m["real_part_per_s"][k] for m in modes] for k, v in enumerate(result["speeds_kmh"])]
    _emit(f"{result['model']}: real part [1/s] per mode (> 0 unstable)\n" + _table(header, rows)
          + _critical_lines(result), args.output)


def cmd_mode_shapes(args) -> None:
    from .schemas.analyses import ModeShapesRequest
    from .services.parameters import resolve_parameters
    from .services.results import Task, run_task

    request = ModeShapesRequest(**_spec(args), speed_kmh=args.speed)
    resolved = resolve_parameters(request.model, request.preset, request.parameters)
    result = run_task(Task("mode-shapes", resolved.model, resolved.model_parameters_json,
                           {"speed_kmh": float(request.speed_kmh)})).model_dump(mode="json", exclude={"cached"})
    if args.format == "json":
        return _emit(json.dumps(result, indent=1) + "\n", args.output)
    rows = [[m["label"], c["state"], c["re"], c["im"], c["magnitude"], c["phase_deg"]]
            for m in result["modes"] for c in m["shape"]]
    header = ["mode", "state", "re", "im", "magnitude", "phase_deg"]
    if args.format == "csv":
        return _emit(_csv(header, rows), args.output)
    text = f"{result['model']} at {result['speed_kmh']:g} km/h\n"
    for m in result["modes"]:
        z = m["eigenvalue"]
        text += (f"{m['label']}: lambda = {z['re']:.4g} {'+' if z['im'] >= 0 else '-'} {abs(z['im']):.4g}j 1/s, "
                 f"{m['frequency_hz']:.4g} Hz, zeta {_fmt(m['damping_ratio'], 0).strip()}\n")
    _emit(text + _table(header, rows), args.output)


def cmd_simulate(args) -> None:
    from .core.config import Settings
    from .schemas.simulations import SteerImpulseRequest
    from .services.parameters import resolve_parameters
    from .services.results import Task, run_task
    from .services.simulations import n_samples

    torque = {"type": args.pulse, "peak_nm": args.peak_nm, "duration_s": args.pulse_s, "start_s": args.start_s}
    request = SteerImpulseRequest(**_spec(args), speed_kmh=args.speed, torque=torque, duration_s=args.duration,
                                  sample_rate_hz=args.rate, pre_trigger_s=args.pre_trigger, method=args.method,
                                  include_states=args.states)
    n = n_samples(request.duration_s, request.sample_rate_hz, request.pre_trigger_s)
    if n > Settings().max_simulation_samples:
        raise CliError(f"--duration/--rate: {n} samples, more than TTW_MAX_SIMULATION_SAMPLES")
    resolved = resolve_parameters(request.model, request.preset, request.parameters)
    inputs = {"speed_kmh": request.speed_kmh, "torque": request.torque.model_dump(mode="json"),
              "duration_s": request.duration_s, "sample_rate_hz": request.sample_rate_hz,
              "pre_trigger_s": request.pre_trigger_s, "initial_state": None, "method": request.method,
              "hold": request.hold, "roll_limit_rad": request.roll_limit_rad, "include_states": request.include_states}
    result = run_task(Task("steer-impulse", resolved.model, resolved.model_parameters_json, inputs)).model_dump(
        mode="json", exclude={"cached"})
    if args.format == "json":
        return _emit(json.dumps(result) + "\n", args.output)
    series = {"time_s": result["time_s"], "steer_torque_nm": result["steer_torque_nm"], **result["outputs"],
              **(result["states"] or {})}
    names = list(series)
    rows = [[series[n][k] for n in names] for k in range(result["n_samples"])]
    if args.format == "csv":
        return _emit(_csv(names, rows), args.output)
    step = max(1, len(rows) // 40)
    text = (f"{result['model']} at {result['speed_kmh']:g} km/h, {result['method']}: {result['n_samples']} samples "
            f"(every {step}th shown; --format csv for all)\n")
    if result["terminated"]:
        text += f"terminated: {result['termination_reason']}\n"
    _emit(text + _table(names, rows[::step]), args.output)


def cmd_fit(args) -> None:
    from .schemas.logs import FitRequest
    from .services.logs import _format_of, parse_log
    from ttw_core.fitting import fit_log

    path = Path(args.file)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CliError(f"{path}: {exc.strerror}") from None
    log = parse_log(data, fmt=_format_of(path.name, data), speed_kmh=args.speed, castor_trail_mm=args.castor_trail_mm,
                    name=path.name, max_bytes=max(len(data), 1))
    options = FitRequest(n_modes=args.n_modes, n_real=args.n_real, baseline=args.baseline)
    window = "auto" if args.window is None else tuple(float(x) for x in args.window.split(":"))
    try:
        fit = fit_log(log, n_modes=options.n_modes, n_real=options.n_real, baseline=options.baseline, window=window)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    result = fit.to_dict()
    if args.format == "json":
        return _emit(json.dumps(result, indent=1) + "\n", args.output)
    rows = [[m.get("frequency_hz"), m.get("damping_ratio"), m.get("decay_rate_per_s"), "yes" if m.get("resolved") else "no"]
            for m in result["modes"]]
    header = ["f_Hz", "zeta", "sigma_1/s", "resolved"]
    if args.format == "csv":
        return _emit(_csv(header, rows), args.output)
    text = (f"{path.name}: {log.n_samples} samples at {log.sample_rate_hz:.6g} Hz, {log.speed_kmh:g} km/h; "
            f"window {result['window'][0]:.3f}-{result['window'][1]:.3f} s ({result['window_method']}), "
            f"R^2 {_fmt(result['r_squared'], 0).strip()}\n")
    text += _table(header, rows) + "".join(f"note: {n}\n" for n in result["notes"])
    _emit(text, args.output)


def cmd_models(args) -> None:
    from .services import catalog

    models = catalog.list_models()
    if args.format == "json":
        return _emit(json.dumps([m.model_dump(mode="json") for m in models], indent=1) + "\n", args.output)
    _emit("".join(f"{m.name:<22} {len(m.states):2d} states, from {m.min_speed_kmh:.3g} km/h  {m.description}\n"
                  for m in models), args.output)


def cmd_presets(args) -> None:
    from .services import catalog

    if args.name:
        return _emit(json.dumps(catalog.get_preset_detail(args.name).model_dump(mode="json"), indent=1) + "\n", args.output)
    _emit("".join(f"{p.name:<24} {p.model:<20} {p.description}\n" for p in catalog.list_presets()), args.output)


# -- service ------------------------------------------------------------------------------

def prepare_database(settings) -> str:
    """Create the data directory, upgrade the schema, mark interrupted jobs failed (before any worker starts)."""
    from .db import migrate
    from .db.session import create_database
    from .services.jobs import JobManager
    from .services.results import ResultStore

    settings.resolved_data_dir.mkdir(parents=True, exist_ok=True)
    db = create_database(settings.resolved_database_url)
    try:
        migrate.upgrade(db.engine)
        jobs = JobManager(db, ResultStore(db, memory_entries=0), workers=1, exclusive=True)
        jobs.recover()
        jobs._executor.shutdown(wait=False)
        return db.url
    finally:
        db.dispose()


def seed_demo(settings) -> int:
    """One vehicle per preset (named after it) unless a vehicle of that name exists."""
    from sqlalchemy import select

    from .db.models import Vehicle
    from .db.session import create_database
    from .services.parameters import resolve_parameters
    from ttw_core.params.presets import PRESETS

    db = create_database(settings.resolved_database_url)
    n = 0
    try:
        with db.session() as session:
            for name in sorted(PRESETS):
                if session.execute(select(Vehicle.id).where(Vehicle.name == name)).first() is None:
                    r = resolve_parameters(None, name, None)
                    session.add(Vehicle(name=name, model=r.model, preset=name, overrides={}, parameters=r.parameters_json))
                    n += 1
            session.commit()
    finally:
        db.dispose()
    return n


def cmd_serve(args) -> None:
    import uvicorn

    from .core.config import get_settings

    if args.workers is not None:
        os.environ["TTW_WORKERS"] = str(args.workers)
    # Requests and jobs run in parallel already; multi-threaded BLAS on 8x8 matrices only contends.
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    get_settings.cache_clear()
    settings = get_settings()
    host = args.host or settings.host
    port = args.port if args.port is not None else settings.port
    url = prepare_database(settings)
    if args.seed_demo:
        n = seed_demo(settings)
        print(f"seeded {n} demo vehicle(s)", file=sys.stderr)
    print(f"ttw: database {url}; API on http://{host}:{port}/api/v1 (docs at /docs)", file=sys.stderr)
    uvicorn.run("app.main:app", host=host, port=port, workers=settings.workers, log_level=settings.log_level,
                proxy_headers=args.proxy_headers, timeout_keep_alive=int(math.ceil(settings.keep_alive_s)))


def cmd_db(args) -> None:
    from .core.config import get_settings
    from .db import migrate
    from .db.session import create_database

    settings = get_settings()
    settings.resolved_data_dir.mkdir(parents=True, exist_ok=True)
    db = create_database(settings.resolved_database_url)
    try:
        if args.action == "upgrade":
            migrate.upgrade(db.engine, args.revision or "head")
        elif args.action == "downgrade":
            migrate.downgrade(db.engine, args.revision or "base")
        print(f"{db.url}: revision {migrate.current_revision(db.engine)} (head {migrate.head_revision()})")
    finally:
        db.dispose()


# -- parser -------------------------------------------------------------------------------

def _vehicle_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", help="preset name (ttw presets)")
    p.add_argument("--model", help="model name (ttw models); optional with --preset")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="parameter override, SI (repeatable; nested: tyre_shape.side_force_shape=1.2)")
    p.add_argument("--params-file", help="JSON object of parameter overrides")


def _output_args(p: argparse.ArgumentParser, formats=("table", "json", "csv")) -> None:
    p.add_argument("--format", choices=formats, default=formats[0])
    p.add_argument("-o", "--output", help="write to this file instead of stdout")


def build_parser() -> argparse.ArgumentParser:
    from ttw_core import __version__

    parser = argparse.ArgumentParser(prog="ttw", description="Tilting-vehicle stability studies (Amati et al. 2011).")
    parser.add_argument("--version", action="version", version=f"ttw {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("serve", help="run the HTTP API (uvicorn)")
    p.add_argument("--host", help="bind address (default TTW_HOST or 127.0.0.1)")
    p.add_argument("--port", type=int, help="port (default TTW_PORT or 8000)")
    p.add_argument("--workers", type=int, help="worker processes (default TTW_WORKERS or 1)")
    p.add_argument("--seed-demo", action="store_true", help="create one vehicle per preset if missing")
    p.add_argument("--proxy-headers", action="store_true", help="trust X-Forwarded-* headers")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("db", help="database schema (Alembic)")
    p.add_argument("action", choices=["upgrade", "downgrade", "current"])
    p.add_argument("--revision")
    p.set_defaults(func=cmd_db)

    p = sub.add_parser("models", help="list the models")
    _output_args(p, ("table", "json"))
    p.set_defaults(func=cmd_models)

    p = sub.add_parser("presets", help="list the presets, or print one as JSON")
    p.add_argument("name", nargs="?")
    _output_args(p, ("table", "json"))
    p.set_defaults(func=cmd_presets)

    for name, func, text in (("root-locus", cmd_root_locus, "eigenvalues, frequency and damping over speed"),
                             ("decay-rate", cmd_decay_rate, "real part of each mode over speed")):
        p = sub.add_parser(name, help=text)
        _vehicle_args(p)
        p.add_argument("--speeds", required=True, help="km/h: start:stop:step (stop included) or a,b,c")
        p.add_argument("--all-modes", action="store_true", help="also show the neutral (zero) modes in table/csv")
        _output_args(p)
        p.set_defaults(func=func)

    p = sub.add_parser("mode-shapes", help="mode shapes at one speed")
    _vehicle_args(p)
    p.add_argument("--speed", type=float, required=True, help="km/h")
    _output_args(p)
    p.set_defaults(func=cmd_mode_shapes)

    p = sub.add_parser("simulate", help="steering-impulse time history")
    _vehicle_args(p)
    p.add_argument("--speed", type=float, required=True, help="km/h")
    p.add_argument("--pulse", choices=["half_sine", "rectangular"], default="half_sine")
    p.add_argument("--peak-nm", type=float, default=20.0)
    p.add_argument("--pulse-s", type=float, default=0.05)
    p.add_argument("--start-s", type=float, default=0.0)
    p.add_argument("--duration", type=float, default=3.0, help="s after the trigger")
    p.add_argument("--pre-trigger", type=float, default=0.0, help="s before the trigger")
    p.add_argument("--rate", type=float, default=1000.0, help="Hz")
    p.add_argument("--method", choices=["linear", "nonlinear"], default="linear")
    p.add_argument("--states", action="store_true", help="include every state")
    _output_args(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("fit", help="Eq. 9 fit of a track log file")
    p.add_argument("file")
    p.add_argument("--speed", type=float, help="km/h (unless the file has it)")
    p.add_argument("--castor-trail-mm", type=float)
    p.add_argument("--n-modes", type=int)
    p.add_argument("--n-real", type=int, default=None, help="real exponential terms (default: chosen, 0-2)")
    p.add_argument("--baseline", choices=["offset", "drift", "none"], default="drift")
    p.add_argument("--window", help="start_s:stop_s (default: automatic)")
    _output_args(p)
    p.set_defaults(func=cmd_fit)
    return parser


def _describe(errors: list[dict[str, Any]]) -> str:
    lines = []
    for e in errors:
        loc = [str(p) for p in e.get("loc", ()) if p != "body"]
        lines.append(f"error: {'.'.join(loc) or 'request'}: {e.get('msg')}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    from .services.errors import InvalidRequest, NotFound, pydantic_errors

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except CliError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except InvalidRequest as exc:
        print(_describe(exc.errors), file=sys.stderr)
        return 2
    except ValidationError as exc:
        print(_describe(pydantic_errors(exc, [])), file=sys.stderr)
        return 2
    except NotFound as exc:
        print(f"error: {exc.detail}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # pragma: no cover - e.g. `ttw ... | head`
        return 0
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
