"""/docs works with the network blocked: Swagger UI's assets are served by the service itself."""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(90)]

LOCAL = {"127.0.0.1", "localhost", "::1", "[::1]"}


def test_docs_render_the_operations_offline(dash, context):
    blocked: list[str] = []

    def guard(route):
        parts = urlsplit(route.request.url)
        if parts.scheme in ("data", "blob") or (parts.scheme in ("http", "https") and parts.hostname in LOCAL):
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort("internetdisconnected")

    context.route("**/*", guard)
    page = dash.page
    dash.open("root-locus", preset=None)
    assert page.get_attribute("header a.docs", "href") == "/docs"   # the dashboard's "API" link stays on the server
    page.goto(dash.server.url + "docs")
    page.wait_for_selector(".swagger-ui .opblock, .swagger-ui .errors-wrapper, .swagger-ui .version-pragma", timeout=30_000)
    problem = page.locator(".swagger-ui .version-pragma, .swagger-ui .errors-wrapper")
    assert problem.count() == 0, f"Swagger UI cannot render the schema: {problem.first.inner_text()[:300]}"
    paths = page.locator(".swagger-ui .opblock-summary-path").evaluate_all("ps => ps.map(p => p.textContent.trim())")
    assert "/api/v1/vehicles/{vehicle_id}/report" in [p.replace("\u200b", "") for p in paths]
    assert blocked == [], f"external requests: {blocked}"
