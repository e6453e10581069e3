"""A server that wants a bearer token for reads too (TTW_API_TOKEN_READS): the dashboard asks for it once, and the
Report button still opens the study report (fetched with the token, then opened as a file)."""

from __future__ import annotations

import pytest

from .conftest import Dashboard, start_server

pytestmark = [pytest.mark.browser, pytest.mark.timeout(120)]

TOKEN = "browser-test-token-0123456789"


@pytest.fixture(scope="module")
def token_server(tmp_path_factory):
    with start_server(tmp_path_factory.mktemp("token"), TTW_API_TOKEN=TOKEN, TTW_API_TOKEN_READS="true") as srv:
        srv.token = TOKEN
        yield srv


def test_report_button_with_a_read_token(page, context, token_server):
    vehicle = token_server.api("POST", "/vehicles", {"name": "token vehicle", "preset": "ttw_ct29"})
    page.goto(token_server.url + "#validation")
    page.wait_for_selector("#token-dialog[open]")
    page.fill("#token-input", TOKEN)
    page.click("#token-dialog button[value='ok']")
    page.wait_for_selector("body[data-ready='1']", state="attached")
    dash = Dashboard(page, token_server)
    dash.choose(f"vehicle:{vehicle['id']}")
    with context.expect_page() as popup:
        page.click("#val-report")
    report = popup.value
    report.wait_for_function("document.body && document.body.textContent.includes('Study report: token vehicle')")
    assert report.url.startswith("blob:")
    assert "No comparison yet." in report.inner_text("body")
    report.close()
