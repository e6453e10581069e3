"""The study report of a vehicle: one self-contained HTML file (``GET /vehicles/{id}/report``).

It tells the validation story from the database: the versions (what changed), every comparison (error per
log and channel, the poles of the Eq. 9 fits against the model's), every diagnosis (the ranking of the
candidates), the accepted changes and the error history, with plots drawn by plotly.js **inlined** from the
installed ``plotly`` package (no CDN: the file opens offline) and the software versions. The numbers the
plots show are also embedded as JSON (``<script type="application/json" id="report-data">``) so that
the file stays machine-readable.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import platform
from functools import lru_cache
from importlib.util import find_spec
from pathlib import Path
from typing import Any

import numpy
import scipy
from jinja2 import Environment, select_autoescape
from sqlalchemy import select
from sqlalchemy.orm import Session

from ttw_core import __version__ as ttw_version

from ..db.models import Comparison, Diagnosis, TrackLog, Vehicle
from ..schemas.reports import (Report, ReportCandidate, ReportComparison, ReportDiagnosis, ReportHistoryPoint,
                               ReportLogError, ReportPole, ReportSoftware, ReportVersion)
from ..cli.output import pm_text
from .errors import NotFound
from .validation import rejection

#: Candidates of each diagnosis listed in the report (the full ranking is in the API).
REPORT_CANDIDATES = 10


@lru_cache(maxsize=1)
def plotly_bundle() -> Path | None:
    """Path of ``plotly.min.js`` inside the installed plotly package (None without plotly)."""
    spec = find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(next(iter(spec.submodule_search_locations))) / "package_data" / "plotly.min.js"
    return path if path.is_file() else None


@lru_cache(maxsize=1)
def _plotly_js() -> tuple[str | None, str | None]:
    """(source, version) of the plotly.js bundle, or (None, None) without plotly."""
    path = plotly_bundle()
    if path is None:
        return None, None
    # Inside an inline <script>, "</script" would end the element: written "<\/script" it is the same JS string.
    text = path.read_text(encoding="utf-8").replace("</script", "<\\/script")
    head = text[:400]
    version = None
    marker = "plotly.js v"
    if marker in head:
        version = head[head.index(marker) + len(marker):].split()[0].rstrip("*/ ")
    return text, version


def _finite(x: Any) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _changed(before: dict[str, Any], after: dict[str, Any], prefix: str = "") -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    for key in sorted(set(before) | set(after)):
        a, b = before.get(key), after.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out.update(_changed(a, b, f"{prefix}{key}."))
        elif a != b:
            out[f"{prefix}{key}"] = [a, b]
    return out


def _comparison(row: Comparison) -> ReportComparison:
    result = row.result or {}
    logs, poles = [], []
    for lg in result.get("logs", []):
        channels = {c.get("channel"): _finite(c.get("nrmse")) for c in lg.get("channels", [])}
        floors = {c.get("channel"): _finite(c.get("noise_floor_nrmse")) for c in lg.get("channels", [])}
        logs.append(ReportLogError(log=lg.get("name", "?"), speed_kmh=float(lg.get("speed_kmh", 0.0)),
                                   nrmse=_finite(lg.get("nrmse")), channels=channels, noise_floor=floors))
        for m in lg.get("modes", []):
            poles.append(ReportPole(
                log=lg.get("name", "?"), speed_kmh=float(lg.get("speed_kmh", 0.0)), mode=m.get("label", "?"),
                measured_frequency_hz=_finite(m.get("measured_frequency_hz")),
                measured_frequency_hz_se=_finite(m.get("measured_frequency_hz_se")),
                model_frequency_hz=_finite(m.get("model_frequency_hz")),
                measured_real_part_per_s=_finite(m.get("measured_real_part_per_s")),
                measured_real_part_per_s_se=_finite(m.get("measured_real_part_per_s_se")),
                model_real_part_per_s=_finite(m.get("model_real_part_per_s")), significant=bool(m.get("significant"))))
    return ReportComparison(id=row.id, version=row.version, created_at=row.created_at, log_ids=list(row.log_ids or []),
                            calibrate=list(row.calibrate or []), total_error=float(row.total_error),
                            noise_floor=_finite(result.get("noise_floor")), logs=logs, poles=poles,
                            failures=[str(f) for f in result.get("failures", [])])


def _diagnosis(row: Diagnosis) -> ReportDiagnosis:
    r = row.result or {}
    cands = [ReportCandidate(rank=i + 1, kind=str(c.get("kind", "?")), name=str(c.get("name", "?")),
                             values={k: _finite(v) for k, v in (c.get("values") or {}).items()},
                             standard_errors={k: _finite(v) for k, v in (c.get("standard_errors") or {}).items()},
                             error_after=_finite(c.get("error_after")),
                             criterion_difference=_finite(c.get("criterion_difference", c.get("delta_bic"))),
                             rejection_reason=rejection(c))
             for i, c in enumerate((r.get("candidates") or [])[:REPORT_CANDIDATES])]
    return ReportDiagnosis(id=row.id, version=row.version, created_at=row.created_at, verdict=str(r.get("verdict", "?")),
                           explanation=str(r.get("explanation", "")), baseline_error=_finite(r.get("baseline_error")),
                           noise_floor=_finite(r.get("noise_floor")), candidates=cands,
                           accepted_candidate=row.accepted_candidate, accepted_version=row.accepted_version)


def build_report(session: Session, vehicle_id: int, *, now: dt.datetime | None = None) -> Report:
    """The report's content from the database (404 for an unknown vehicle)."""
    vehicle = session.get(Vehicle, vehicle_id)
    if vehicle is None:
        raise NotFound("vehicle", vehicle_id)
    versions = []
    previous: dict[str, Any] = {}
    for v in vehicle.versions:
        versions.append(ReportVersion(version=v.number, model=v.model, effects=list(v.effects or []), note=v.note or "",
                                      created_at=v.created_at,
                                      changed_parameters=_changed(previous, v.parameters or {}) if previous else {}))
        previous = v.parameters or {}
    comps = list(session.execute(select(Comparison).where(Comparison.vehicle_id == vehicle_id)
                                 .order_by(Comparison.id)).scalars())
    diags = list(session.execute(select(Diagnosis).where(Diagnosis.vehicle_id == vehicle_id)
                                 .order_by(Diagnosis.created_at, Diagnosis.id)).scalars())
    logs = list(session.execute(select(TrackLog.id, TrackLog.name, TrackLog.speed_kmh, TrackLog.sha256)
                                .where(TrackLog.vehicle_id == vehicle_id).order_by(TrackLog.id)))
    # The history as GET /vehicles/{id}/history reads it: per version its latest uncalibrated comparison on the
    # latest log set.
    plain = [c for c in comps if not c.calibrate]
    log_set = sorted(plain[-1].log_ids) if plain else []
    history = []
    for v in vehicle.versions:
        mine = [c for c in plain if c.version == v.number and sorted(c.log_ids) == log_set]
        c = mine[-1] if mine else None
        per_log = {} if c is None else {lg["name"]: float(lg["nrmse"]) for lg in (c.result or {}).get("logs", [])
                                        if _finite(lg.get("nrmse")) is not None}
        history.append(ReportHistoryPoint(version=v.number, comparison_id=None if c is None else c.id,
                                          total_error=None if c is None else float(c.total_error), per_log_errors=per_log))
    _, plotly_version = _plotly_js()
    return Report(
        vehicle_id=vehicle.id, name=vehicle.name, model=vehicle.model, preset=vehicle.preset,
        current_version=vehicle.version, generated_at=now or dt.datetime.now(dt.timezone.utc),
        software=ReportSoftware(ttw=ttw_version, python=platform.python_version(), numpy=numpy.__version__,
                                scipy=scipy.__version__, plotly_js=plotly_version),
        logs=[{"id": r.id, "name": r.name, "speed_kmh": r.speed_kmh, "sha256": r.sha256} for r in logs],
        versions=versions, comparisons=[_comparison(c) for c in comps], diagnoses=[_diagnosis(d) for d in diags],
        accepted=[{"diagnosis_id": d.id, "candidate": d.accepted_candidate, "version": d.accepted_version}
                  for d in diags if d.accepted_candidate],
        history=history)


# -- rendering ------------------------------------------------------------------------------------------------

def fmt(x: Any, digits: int = 4) -> str:
    """A number with ``digits`` significant digits ('-' for None/NaN), as the dashboard shows it.

    >>> fmt(0.2351234), fmt(None), fmt(-12082.2, 6)
    ('0.2351', '-', '-12082.2')
    """
    x = _finite(x)
    if x is None:
        return "-"
    return f"{x:.{digits}g}"


def _figures(report: Report) -> dict[str, dict[str, Any]]:
    """plotly figures (data + layout) of the report, by element id."""
    figs: dict[str, dict[str, Any]] = {}
    pts = [h for h in report.history if h.total_error is not None]
    if pts:
        names = sorted({n for h in pts for n in h.per_log_errors})
        data = [{"type": "scatter", "mode": "lines", "name": n, "x": [h.version for h in pts if n in h.per_log_errors],
                 "y": [h.per_log_errors[n] for h in pts if n in h.per_log_errors], "line": {"width": 1, "color": "#9bb3c9"}}
                for n in names]
        data.append({"type": "scatter", "mode": "lines+markers", "name": "total error (mean NRMSE)",
                     "x": [h.version for h in pts], "y": [h.total_error for h in pts],
                     "line": {"width": 2.5, "color": "#1f6fb4"}, "marker": {"size": 9}})
        floors = [c.noise_floor for c in report.comparisons if c.noise_floor is not None]
        shapes = [{"type": "line", "xref": "paper", "x0": 0, "x1": 1, "y0": floors[-1], "y1": floors[-1],
                   "line": {"dash": "dash", "color": "#888"}}] if floors else []
        figs["plot-history"] = {"data": data, "layout": {
            "title": {"text": "Error history (thin: per log; dashed: noise floor)"}, "shapes": shapes, "showlegend": False,
            "xaxis": {"title": {"text": "Version"}, "dtick": 1}, "yaxis": {"title": {"text": "NRMSE [1]"}, "rangemode": "tozero"}}}
    for c in report.comparisons:
        data = []
        channels = sorted({ch for lg in c.logs for ch in lg.channels})
        for ch in channels:
            data.append({"type": "bar", "name": f"{ch} NRMSE", "x": [lg.log for lg in c.logs], "y": [lg.channels.get(ch) for lg in c.logs]})
            data.append({"type": "scatter", "mode": "markers", "name": f"{ch} noise floor", "x": [lg.log for lg in c.logs],
                         "y": [lg.noise_floor.get(ch) for lg in c.logs], "marker": {"symbol": "line-ew-open", "size": 22}})
        figs[f"plot-comparison-{c.id}"] = {"data": data, "layout": {
            "title": {"text": f"Comparison #{c.id}, version {c.version}: error per log and channel"}, "barmode": "group",
            "yaxis": {"title": {"text": "NRMSE [1]"}}, "xaxis": {"automargin": True}}}
        if c.poles:
            colours = {"weave": "#1f6fb4", "wobble": "#d62728", "capsize": "#2c9f2c", "castor": "#9467bd"}
            pdata = []
            for mode in sorted({p.mode for p in c.poles}):
                ps = [p for p in c.poles if p.mode == mode]
                col = colours.get(mode, "#555")
                pdata.append({"type": "scatter", "mode": "markers", "name": f"{mode} measured (± s.e.)",
                              "x": [p.measured_real_part_per_s for p in ps], "y": [p.measured_frequency_hz for p in ps],
                              "error_x": {"type": "data", "array": [p.measured_real_part_per_s_se or 0 for p in ps]},
                              "error_y": {"type": "data", "array": [p.measured_frequency_hz_se or 0 for p in ps]},
                              "text": [f"{p.log} ({p.speed_kmh:.0f} km/h)" for p in ps],
                              "marker": {"symbol": "star", "size": 11, "color": col}})
                pdata.append({"type": "scatter", "mode": "markers", "name": f"{mode} model",
                              "x": [p.model_real_part_per_s for p in ps], "y": [p.model_frequency_hz for p in ps],
                              "text": [f"{p.log} ({p.speed_kmh:.0f} km/h)" for p in ps],
                              "marker": {"symbol": "circle-open", "size": 12, "color": col, "line": {"width": 2}}})
            figs[f"plot-poles-{c.id}"] = {"data": pdata, "layout": {
                "title": {"text": f"Comparison #{c.id}: Eq. 9 poles of the logs against the model's (Figs 13-14 axes)"},
                "xaxis": {"title": {"text": "Real part Re(λ) [1/s]"}}, "yaxis": {"title": {"text": "Frequency [Hz]"}}}}
    for d in report.diagnoses:
        if not d.candidates:
            continue
        cs = list(reversed(d.candidates))
        figs[f"plot-diagnosis-{d.id}"] = {"data": [{
            "type": "bar", "orientation": "h", "y": [f"{c.name} ({c.kind})" for c in cs], "x": [c.criterion_difference for c in cs],
            "marker": {"color": ["#b0b0b0" if c.rejection_reason else "#2c9f2c" for c in cs]}}],
            "layout": {"title": {"text": f"Diagnosis of version {d.version}: Δ criterion per candidate (negative = better; grey: rejected)"},
                       "xaxis": {"title": {"text": "Δ criterion"}}, "yaxis": {"automargin": True}, "margin": {"l": 10}}}
    return figs


TEMPLATE = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>ttw study report – {{ r.name }}</title>
<style>
body { font: 13px/1.4 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: #1b1f24; margin: 18px auto; max-width: 1100px; padding: 0 14px; }
h1 { font-size: 20px; } h2 { font-size: 16px; margin-top: 28px; border-bottom: 1px solid #d5dae0; } h3 { font-size: 14px; }
table { border-collapse: collapse; font-variant-numeric: tabular-nums; margin: 6px 0; }
th, td { border-bottom: 1px solid #e6e9ed; padding: 2px 8px; text-align: left; vertical-align: top; }
td.num { text-align: right; white-space: nowrap; } th { background: #f0f2f5; }
.plot { width: 100%; height: 360px; } .muted { color: #5c6670; } code { font-size: 12px; }
tr.rejected td { color: #8a9099; } tr.accepted td { background: #eef8f0; font-weight: 600; }
</style>
{% if plotly_js %}<script>{{ plotly_js | safe }}</script>{% endif %}
</head>
<body>
<h1>Study report: {{ r.name }} <span class="muted">(vehicle #{{ r.vehicle_id }})</span></h1>
<p>Model <code>{{ r.model }}</code>{% if r.preset %}, based on the preset <code>{{ r.preset }}</code>{% endif %}; current version
{{ r.current_version }}. Generated {{ r.generated_at.strftime("%Y-%m-%d %H:%M:%S UTC") }} by ttw {{ r.software.ttw }}
(Python {{ r.software.python }}, numpy {{ r.software.numpy }}, scipy {{ r.software.scipy }}{% if r.software.plotly_js %},
plotly.js {{ r.software.plotly_js }} inlined{% endif %}). Method: Amati et al. 2011, Vehicle System Dynamics 49(6): the
steering-impulse test of Sect. 4 and the Eq. 9 fit of its free decay.</p>
{% if not plotly_js %}<p><b>plotly is not installed on the server: the plots are missing; the numbers are below.</b></p>{% endif %}

<h2>Error history</h2>
{% if figures.get("plot-history") %}<div class="plot" id="plot-history"></div>{% endif %}
<table id="table-history"><tr><th>version</th><th>effects</th><th>note</th><th>total error (mean NRMSE)</th></tr>
{% for h in r.history %}{% set v = versions[h.version] %}<tr><td class="num">{{ h.version }}</td>
<td>{{ v.effects | map(attribute="name") | join(", ") or "–" }}</td><td>{{ v.note }}</td><td class="num">{{ fmt(h.total_error) }}</td></tr>
{% endfor %}</table>

<h2>Versions</h2>
<table id="table-versions"><tr><th>version</th><th>created</th><th>model</th><th>effects</th><th>changed parameters (before → after, SI)</th><th>note</th></tr>
{% for v in r.versions %}<tr><td class="num">{{ v.version }}</td><td>{{ v.created_at.strftime("%Y-%m-%d %H:%M") }}</td><td>{{ v.model }}</td>
<td>{% for e in v.effects %}{{ e.name }}{% if e.parameters %} ({% for k, x in e.parameters.items() %}{{ k }} = {{ fmt(x) }}{% if not loop.last %}, {% endif %}{% endfor %}){% endif %}{% if not loop.last %}; {% endif %}{% else %}–{% endfor %}</td>
<td>{% for k, ba in v.changed_parameters.items() %}<code>{{ k }}</code> {{ fmt(ba[0]) }} → {{ fmt(ba[1]) }}{% if not loop.last %}<br>{% endif %}{% else %}–{% endfor %}</td><td>{{ v.note }}</td></tr>
{% endfor %}</table>

<h2>Accepted changes</h2>
{% if r.accepted %}<ul id="list-accepted">{% for a in r.accepted %}<li><code>{{ a.candidate }}</code> from diagnosis {{ a.diagnosis_id[:12] }}…, stored as version {{ a.version }}</li>{% endfor %}</ul>
{% else %}<p class="muted">None.</p>{% endif %}

<h2>Diagnoses</h2>
{% for d in r.diagnoses %}<h3>Version {{ d.version }}: verdict <code>{{ d.verdict }}</code> <span class="muted">({{ d.created_at.strftime("%Y-%m-%d %H:%M") }}; baseline error {{ fmt(d.baseline_error) }}, noise floor {{ fmt(d.noise_floor) }})</span></h3>
<p>{{ d.explanation }}</p>
{% if figures.get("plot-diagnosis-" ~ d.id) %}<div class="plot" id="plot-diagnosis-{{ d.id }}"></div>{% endif %}
<table class="table-diagnosis"><tr><th>#</th><th>candidate</th><th>kind</th><th>fitted values ± s.e.</th><th>error after</th><th>Δ criterion</th></tr>
{% for c in d.candidates %}<tr class="{{ 'accepted' if c.name == d.accepted_candidate else ('rejected' if c.rejection_reason else '') }}">
<td class="num">{{ c.rank }}</td><td><code>{{ c.name }}</code>{% if c.rejection_reason %}<br><small>rejected: {{ c.rejection_reason }}</small>{% endif %}</td><td>{{ c.kind }}</td>
<td>{% for k, x in c.values.items() %}{{ k }} = {{ pm(x, c.standard_errors.get(k)) }}{% if not loop.last %}; {% endif %}{% endfor %}</td>
<td class="num">{{ fmt(c.error_after) }}</td><td class="num">{{ fmt(c.criterion_difference, 6) }}</td></tr>
{% endfor %}</table>
{% else %}<p class="muted">No diagnosis yet.</p>{% endfor %}

<h2>Comparisons</h2>
{% for c in r.comparisons %}<h3 id="comparison-{{ c.id }}">Comparison #{{ c.id }}, version {{ c.version }}: total error {{ fmt(c.total_error) }}, noise floor {{ fmt(c.noise_floor) }}{% if c.calibrate %} (calibrating {{ c.calibrate | join(", ") }}){% endif %}</h3>
<div class="plot" id="plot-comparison-{{ c.id }}"></div>
{% if figures.get("plot-poles-" ~ c.id) %}<div class="plot" id="plot-poles-{{ c.id }}"></div>{% endif %}
<table><tr><th>log</th><th>km/h</th><th>NRMSE</th><th>per channel (noise floor)</th></tr>
{% for lg in c.logs %}<tr><td>{{ lg.log }}</td><td class="num">{{ fmt(lg.speed_kmh) }}</td><td class="num">{{ fmt(lg.nrmse) }}</td>
<td>{% for ch, x in lg.channels.items() %}{{ ch }} {{ fmt(x, 3) }} ({{ fmt(lg.noise_floor.get(ch), 2) }}){% if not loop.last %}; {% endif %}{% endfor %}</td></tr>
{% endfor %}</table>
{% if c.poles %}<table><tr><th>log</th><th>mode</th><th>measured f [Hz]</th><th>model f</th><th>measured Re [1/s]</th><th>model Re</th><th>significant</th></tr>
{% for p in c.poles %}<tr><td>{{ p.log }}</td><td>{{ p.mode }}</td><td class="num">{{ pm(p.measured_frequency_hz, p.measured_frequency_hz_se) }}</td>
<td class="num">{{ fmt(p.model_frequency_hz) }}</td><td class="num">{{ pm(p.measured_real_part_per_s, p.measured_real_part_per_s_se) }}</td>
<td class="num">{{ fmt(p.model_real_part_per_s) }}</td><td>{{ "yes" if p.significant else "no" }}</td></tr>
{% endfor %}</table>{% endif %}
{% if c.failures %}<details><summary>Where it fails ({{ c.failures | length }})</summary><ul>{% for f in c.failures %}<li>{{ f }}</li>{% endfor %}</ul></details>{% endif %}
{% else %}<p class="muted">No comparison yet.</p>{% endfor %}

<h2>Logs</h2>
<table id="table-logs"><tr><th>id</th><th>name</th><th>km/h</th><th>sha256</th></tr>
{% for lg in r.logs %}<tr><td class="num">{{ lg.id }}</td><td>{{ lg.name }}</td><td class="num">{{ fmt(lg.speed_kmh) }}</td><td><code>{{ lg.sha256[:16] }}…</code></td></tr>{% endfor %}
</table>

<script type="application/json" id="report-data">{{ data_json | safe }}</script>
<script type="application/json" id="report-figures">{{ figures_json | safe }}</script>
<script>
(function () {
  if (!window.Plotly) return;
  var figs = JSON.parse(document.getElementById("report-figures").textContent);
  var base = { margin: { l: 60, r: 20, t: 40, b: 60 }, font: { family: "system-ui, sans-serif", size: 12 }, paper_bgcolor: "#fff", plot_bgcolor: "#fff" };
  var done = 0;
  Object.keys(figs).forEach(function (id) {
    var node = document.getElementById(id);
    if (!node) return;
    Plotly.newPlot(node, figs[id].data, Object.assign({}, base, figs[id].layout), { displaylogo: false, responsive: true })
      .then(function () { done += 1; document.body.dataset.plots = String(done); });
  });
})();
</script>
</body>
</html>
"""


@lru_cache(maxsize=1)
def _template():
    env = Environment(autoescape=select_autoescape(default=True, default_for_string=True))
    env.globals.update(fmt=fmt, pm=lambda x, se: pm_text(_finite(x), _finite(se)))
    return env.from_string(TEMPLATE)


def _script_json(obj: Any) -> str:
    """JSON safe inside a <script> element (no "</script>", no "<!--")."""
    return json.dumps(obj, allow_nan=False).replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def render_report(report: Report) -> str:
    """The self-contained HTML file of a report."""
    plotly_js, _ = _plotly_js()
    figures = _figures(report)
    return _template().render(r=report, versions={v.version: v for v in report.versions}, figures=figures,
                              plotly_js=plotly_js, data_json=_script_json(report.model_dump(mode="json")),
                              figures_json=_script_json(figures))


def vehicle_report_html(session: Session, vehicle_id: int) -> tuple[str, str]:
    """(HTML, file name) of the report of a vehicle."""
    report = build_report(session, vehicle_id)
    # ASCII only: the name goes into a Content-Disposition header
    safe = "".join(ch if (ch.isascii() and ch.isalnum()) or ch in "-_" else "_" for ch in report.name)[:60] or "vehicle"
    return render_report(report), f"ttw-report-{safe}-v{report.current_version}.html"
