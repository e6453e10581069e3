"""Writing results: aligned text tables, CSV, JSON, to stdout or a file (``-o``)."""

from __future__ import annotations

import csv
import io
import json
import math
import sys
from pathlib import Path
from typing import Any


def emit(text: str, output: str | None) -> None:
    """Write ``text`` to the file ``output`` (saying so on stderr), or to stdout."""
    if output:
        Path(output).write_text(text)
        print(f"wrote {output}", file=sys.stderr)
    else:
        sys.stdout.write(text)


def emit_json(obj: Any, output: str | None, indent: int | None = 1) -> None:
    emit(json.dumps(obj, indent=indent, allow_nan=False, default=_jsonable) + "\n", output)


def _jsonable(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"cannot write {type(x).__name__} as JSON")


def fmt(x: Any, width: int = 10, digits: int = 4) -> str:
    """A right-aligned cell: numbers with ``digits`` significant digits, '-' for None/NaN.

    >>> fmt(0.123456, 8)
    '  0.1235'
    >>> fmt(None, 3)
    '  -'
    >>> fmt(-0.0, 3)
    '  0'
    """
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-".rjust(width)
    if isinstance(x, str):
        return x.rjust(width)
    return f"{x + 0.0:{width}.{digits}g}"  # + 0.0: no "-0"


def table(header: list[str], rows: list[list[Any]], *, left: int = 0, digits: int = 4) -> str:
    """Aligned columns: numbers right-aligned, text columns (the first ``left``, and every column holding
    only text) left-aligned.

    >>> print(table(["mode", "f_Hz"], [["weave", 1.50512], ["wobble", 6.048]]), end="")
    mode     f_Hz
    weave   1.505
    wobble  6.048
    """
    cells = [[c if isinstance(c, str) else fmt(c, 0, digits).strip() for c in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(header)]
    text = [i < left or (rows and all(isinstance(r[i], str) for r in rows)) for i in range(len(header))]

    def line(items: list[str]) -> str:
        return "  ".join(s.ljust(w) if text[i] else s.rjust(w) for i, (s, w) in enumerate(zip(items, widths))).rstrip()

    return "\n".join([line(header)] + [line(r) for r in cells]) + "\n"


def csv_text(header: list[str], rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([["" if c is None or (isinstance(c, float) and not math.isfinite(c)) else c for c in r] for r in rows])
    return buf.getvalue()


def complex_text(z: complex, digits: int = 4) -> str:
    """``-1.234 + 5.678j``"""
    return f"{z.real:.{digits}g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.{digits}g}j"


def pm_text(x: float | None, se: float | None) -> str:
    """``x ± se`` with the standard error to one significant digit (two when it starts with 1 or 2) and
    ``x`` to the same decimal place.

    >>> pm_text(2.1, 5e-4)
    '2.1000 ± 0.0005'
    >>> pm_text(11.0, 0.021)
    '11.000 ± 0.021'
    >>> pm_text(21690.0, 62.0)
    '21690 ± 60'
    """
    if x is None or not math.isfinite(x):
        return "-"
    if se is None or not math.isfinite(se) or se <= 0:
        return f"{x:.4g}"
    exponent = math.floor(math.log10(se))
    lead = int(se / 10 ** exponent + 1e-9)
    decimals = -(exponent - (1 if lead <= 2 else 0))
    if decimals > 0:
        return f"{x:.{decimals}f} ± {se:.{decimals}f}"
    step = 10 ** (-decimals)
    return f"{round(x / step) * step:.0f} ± {round(se / step) * step:.0f}"
