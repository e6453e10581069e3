"""``ttw``: serve the API, or run a study without a browser.

Examples::

    ttw serve --host 0.0.0.0 --port 8000
    ttw presets
    ttw root-locus --preset ttw_ct29 --speeds 15:120:5
    ttw root-locus --preset ttw_ct29 --set castor_trail_m=0.046 --speeds 20,40,60 --format csv -o ct46.csv
    ttw decay-rate --preset meijaard2007_benchmark --speeds 1:40:1 --format json
    ttw mode-shapes --speed 60                      # the default vehicle, ttw_ct29
    ttw simulate --speed 65 --peak-Nm 20 --pulse-s 0.05 --duration 3 --format csv
    ttw fit run3.csv --speed 77 --n-modes 2
    ttw db upgrade

Speeds are km/h: ``start:stop:step`` (stop included), a comma list, or one value. Without ``--preset`` and
``--model`` the study commands use :data:`~app.cli.args.DEFAULT_PRESET` (ttw_ct29, Amati 2011 Table 4).
Exit status: 0 ok, 2 invalid input (the message names the option or field), 1 anything else.

Modules: :mod:`.args` (options -> core objects), :mod:`.studies` (the study commands, on :mod:`ttw_core`),
:mod:`.service` (serve, db), :mod:`.output` (tables, CSV, JSON), :mod:`.parser`.
"""

from __future__ import annotations

import sys
from typing import Sequence

from .args import DEFAULT_PRESET, CliError, parse_overrides, parse_speeds
from .parser import build_parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the exit status (0 ok, 2 invalid input)."""
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except CliError as exc:
        print(f"error: {exc}".replace("\n", "\nerror: "), file=sys.stderr)
        return 2
    except BrokenPipeError:  # pragma: no cover - e.g. `ttw ... | head`
        return 0
    return 0


__all__ = ["DEFAULT_PRESET", "CliError", "build_parser", "main", "parse_overrides", "parse_speeds"]
