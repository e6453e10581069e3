"""The dashboard works with no network but the server: every external request is blocked and none is made.

The machines have no internet, so plotly.js comes from the plotly Python package
(``/static/vendor/plotly.min.js``), never from a CDN, and the page uses system fonts only.
"""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(90)]

LOCAL = {"127.0.0.1", "localhost", "::1", "[::1]"}


def test_page_loads_and_plots_with_the_network_blocked(dash, context):
    blocked: list[str] = []
    served: list[str] = []

    def guard(route):
        url = route.request.url
        parts = urlsplit(url)
        if parts.scheme in ("data", "blob") or (parts.scheme in ("http", "https") and parts.hostname in LOCAL):
            served.append(url)
            route.continue_()
        else:
            blocked.append(url)
            route.abort("internetdisconnected")

    context.route("**/*", guard)
    page = dash.page
    dash.open("root-locus", preset="ttw_ct29")
    traces = dash.wait_plot("#rl-plot", predicate="d.data.some(t => t.meta && t.meta.mode === 'weave')")
    assert {"weave", "wobble"} <= {t["meta"]["mode"] for t in traces}
    for view in ("decay-rate", "time-histories", "logs", "validation", "vehicle"):
        dash.go(view)
    dash.wait_plot("#dr-plot")
    dash.wait_plot("#th-plot")
    page.wait_for_timeout(500)

    assert blocked == [], f"external requests: {blocked}"
    assert any(u.endswith("/static/vendor/plotly.min.js") for u in served)
    assert page.evaluate("typeof Plotly.version") == "string"
    # nothing in the page itself points outside (scripts, styles, links to fonts, images)
    external = page.evaluate("""() => Array.from(document.querySelectorAll('script[src], link[href], img[src]'))
        .map(e => e.src || e.href).filter(u => u && !u.startsWith(location.origin) && !u.startsWith('data:'))""")
    assert external == []


def test_plotly_bundle_is_the_installed_package_file(dash):
    """GET /static/vendor/plotly.min.js is byte for byte the plotly package's own build."""
    import plotly

    from pathlib import Path

    bundle = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    response = dash.page.request.get(dash.server.url + "static/vendor/plotly.min.js")
    assert response.ok and response.headers["content-type"].startswith("text/javascript")
    assert response.body() == bundle.read_bytes()
    assert dash.page.request.get(dash.server.url + "static/../app/main.py").status == 404
    assert dash.page.request.get(dash.server.url + "static/js/nope.js").status == 404
