"""The argument parser of ``ttw`` (one sub-command per study or service action)."""

from __future__ import annotations

import argparse

from ttw_core import __version__

from .args import DEFAULT_PRESET
from .studies import (cmd_decay_rate, cmd_fit, cmd_mode_shapes, cmd_models, cmd_presets, cmd_root_locus,
                      cmd_simulate)

#: Largest simulation ``ttw simulate`` runs without ``--max-samples`` (as the service's default cap).
DEFAULT_MAX_SAMPLES = 200_000


def cmd_serve(args) -> None:
    """``ttw serve``. The web stack (FastAPI, SQLAlchemy, uvicorn) is imported only by the two service
    commands, so the study commands start without it (``tests/app/test_cli.py`` checks ``sys.modules``)."""
    from .service import cmd_serve as run

    run(args)


def cmd_db(args) -> None:
    """``ttw db``: see :func:`cmd_serve` for why the import is here."""
    from .service import cmd_db as run

    run(args)


class _Renamed(argparse.Action):
    """An option that was renamed, refused with its new name (``--peak-nm`` read as nanometres)."""

    def __init__(self, option_strings, dest, *, new: str, **kwargs):
        super().__init__(option_strings, dest, help=argparse.SUPPRESS, **kwargs)
        self.new = new

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(f"{option_string} was renamed to {self.new}")


def _vehicle_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", help=f"preset name (ttw presets); default {DEFAULT_PRESET} (Amati 2011 Table 4) "
                                    "when neither --preset nor --model is given")
    p.add_argument("--model", help="model name (ttw models); optional with --preset")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="parameter override, SI (repeatable; nested: tyre_shape.side_force_shape=1.2)")
    p.add_argument("--params-file", help="JSON object of parameter overrides")


def _output_args(p: argparse.ArgumentParser, formats=("table", "json", "csv")) -> None:
    p.add_argument("--format", choices=formats, default=formats[0])
    p.add_argument("-o", "--output", help="write to this file instead of stdout")


def build_parser() -> argparse.ArgumentParser:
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

    for name, func, text in (("root-locus", cmd_root_locus, "Re(lambda), frequency and damping ratio over speed"),
                             ("decay-rate", cmd_decay_rate, "real part of each mode over speed")):
        p = sub.add_parser(name, help=text)
        _vehicle_args(p)
        p.add_argument("--speeds", default="15:120:5", help="km/h: start:stop:step (stop included) or a,b,c "
                                                           "(default 15:120:5)")
        p.add_argument("--all-modes", action="store_true", help="also show the neutral (zero) modes in table/csv")
        _output_args(p)
        p.set_defaults(func=func)

    p = sub.add_parser("mode-shapes", help="mode shapes at one speed (relative to the steer angle)")
    _vehicle_args(p)
    p.add_argument("--speed", type=float, required=True, help="km/h")
    p.add_argument("--all-modes", action="store_true", help="also show the neutral (zero) modes")
    p.add_argument("--states", action="store_true", help="table: every state, not only the coordinates")
    _output_args(p)
    p.set_defaults(func=cmd_mode_shapes)

    p = sub.add_parser("simulate", help="steering-impulse time history (Sect. 4)")
    _vehicle_args(p)
    p.add_argument("--speed", type=float, required=True, help="km/h")
    p.add_argument("--pulse", choices=["half_sine", "rectangular"], default="half_sine")
    p.add_argument("--peak-Nm", type=float, default=20.0, help="pulse peak [N m] (default 20)")
    p.add_argument("--peak-nm", action=_Renamed, new="--peak-Nm", dest="renamed_peak")
    p.add_argument("--pulse-s", type=float, default=0.05, help="pulse length [s] (default 0.05)")
    p.add_argument("--start-s", type=float, default=0.0, help="pulse start after the trigger [s]")
    p.add_argument("--duration", type=float, default=3.0, help="s after the trigger (default 3)")
    p.add_argument("--pre-trigger", type=float, default=0.0, help="s before the trigger")
    p.add_argument("--rate", type=float, default=1000.0, help="Hz (default 1000)")
    p.add_argument("--method", choices=["linear", "nonlinear"], default="linear")
    p.add_argument("--states", action="store_true", help="include every state")
    p.add_argument("--every", type=int, help="table: every N-th sample (default: evenly spaced rows plus the pulse "
                                             "and each angle's extrema)")
    p.add_argument("--max-samples", type=int, default=DEFAULT_MAX_SAMPLES, help=argparse.SUPPRESS)
    _output_args(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("fit", help="Eq. 9 fit of a track log file (CSV or .mat)")
    p.add_argument("file")
    p.add_argument("--speed", type=float, help="km/h (unless the file has it)")
    p.add_argument("--castor-trail-mm", type=float)
    p.add_argument("--n-modes", type=int, help="damped modes (default: chosen by BIC)")
    p.add_argument("--n-real", type=int, default=None, help="real exponential terms (default: chosen, 0-2)")
    p.add_argument("--real-terms", choices=("all_valid", "bic"), default="all_valid",
                   help="how R is chosen when --n-real is not given: every real term with a valid fit (default) or "
                        "the BIC's choice")
    p.add_argument("--baseline", choices=["offset", "drift", "none"], default="drift")
    p.add_argument("--window", help="start_s:stop_s (default: automatic)")
    _output_args(p)
    p.set_defaults(func=cmd_fit)
    return parser
