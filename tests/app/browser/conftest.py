"""End-to-end fixtures of the dashboard: a real uvicorn server and headless Chromium (playwright).

* ``server``: ``uvicorn app.main:app`` on 127.0.0.1, a free port, a temporary SQLite database
  (``TTW_DATABASE_URL``/``TTW_DATA_DIR``), one per session; its log is printed when it fails to start.
  ``TTW_BROWSER_TEST_URL=http://127.0.0.1:8123`` runs the tests against a server you started instead.
* ``browser``: Debian's ``/usr/bin/chromium`` (``TTW_CHROMIUM`` overrides) driven by playwright; the
  tests skip, saying why, when it or playwright is missing (CI installs both).
* ``page``: a fresh 1280x800 context per test; uncaught page errors fail the test.
* ``shot(page, name)``: a screenshot, taken only when asked: the README's pictures in
  ``docs/screenshots/<name>.png`` with ``TTW_WRITE_SCREENSHOTS=1`` (``python scripts/screenshots.py``), or in
  ``TTW_SCREENSHOT_DIR``; otherwise none, so a test run neither modifies tracked files nor leaves pictures in
  the temporary folder.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any, Iterator

import pytest

ROOT = Path(__file__).resolve().parents[3]
CHROMIUM = Path(os.environ.get("TTW_CHROMIUM", "/usr/bin/chromium"))
if os.environ.get("TTW_SCREENSHOT_DIR"):
    SCREENSHOTS = Path(os.environ["TTW_SCREENSHOT_DIR"])
elif os.environ.get("TTW_WRITE_SCREENSHOTS") == "1":
    SCREENSHOTS = ROOT / "docs" / "screenshots"
else:
    SCREENSHOTS = None
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1280, "height": 800}
#: Every wait is bounded; the slowest step (a diagnosis of five logs) takes ~10 s on 2 cores.
TIMEOUT_MS = 30_000
EXAMPLE_LOG = ROOT / "ttw_core" / "io" / "examples" / "ct29_77kmh_synthetic.csv"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """The running service: ``url`` (ending in /) and a tiny JSON client for test set-up."""

    def __init__(self, url: str, token: str | None = None):
        self.url = url
        self.token = token

    def api(self, method: str, path: str, body: Any = None) -> Any:
        data = None if body is None else json.dumps(body).encode()
        headers = {"Content-Type": "application/json"}
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        req = urllib.request.Request(f"{self.url}api/v1{path}", data=data, method=method, headers=headers)
        with urllib.request.urlopen(req, timeout=60) as r:
            text = r.read()
            return json.loads(text) if text else None

    def upload_log(self, path: Path, speed_kmh: float, **fields: Any) -> dict[str, Any]:
        boundary = "ttw-test-boundary"
        parts = [f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{path.name}"\r\n'
                 f"Content-Type: text/csv\r\n\r\n".encode() + path.read_bytes() + b"\r\n"]
        for k, v in {"speed_kmh": speed_kmh, **fields}.items():
            parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode())
        body = b"".join(parts) + f"--{boundary}--\r\n".encode()
        req = urllib.request.Request(f"{self.url}api/v1/logs", data=body, method="POST",
                                     headers={"Content-Type": f"multipart/form-data; boundary={boundary}"})
        with urllib.request.urlopen(req, timeout=60) as r:
            return json.loads(r.read())

    def has(self, method: str, path: str) -> bool:
        """Whether the server documents ``method /api/v1<path>`` (path parameters as in the schema)."""
        with urllib.request.urlopen(f"{self.url}openapi.json", timeout=30) as r:
            paths = json.loads(r.read())["paths"]
        return method.lower() in paths.get(f"/api/v1{path}", {})


@contextlib.contextmanager
def start_server(data: Path, **extra_env: str) -> Iterator[Server]:
    """``uvicorn app.main:app`` on a free port with its own SQLite database in ``data`` (and ``extra_env``,
    e.g. ``TTW_API_TOKEN``); its log is printed when it fails to start; stopped on exit."""
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("TTW_")}
    env.update(TTW_DATA_DIR=str(data), TTW_DATABASE_URL=f"sqlite:///{data / 'ttw.sqlite3'}",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")])), **extra_env)
    log_path = data / "server.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen([sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1",
                                 "--port", str(port), "--log-level", "warning"],
                                cwd=data, env=env, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}/"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"{url}api/v1/health", timeout=5) as r:
                    if r.status == 200:
                        break
            except (OSError, urllib.error.URLError):
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the server did not start:\n{log_path.read_text(errors='replace')}")
            time.sleep(0.1)
        yield Server(url)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    if os.environ.get("TTW_BROWSER_TEST_URL"):  # a server you run yourself (its database gets the test data)
        yield Server(os.environ["TTW_BROWSER_TEST_URL"].rstrip("/") + "/")
        return
    with start_server(tmp_path_factory.mktemp("dashboard")) as srv:
        yield srv


@pytest.fixture(scope="session")
def browser():
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} not found: the browser tests need Debian's chromium (apt-get install -y chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:  # pragma: no cover - the test extra has it
        pytest.skip("the playwright Python package is not installed (pip install -e '.[test]')")
    pw = sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
    except Exception:
        pw.stop()
        raise
    yield b
    b.close()
    pw.stop()


@pytest.fixture
def context(browser):
    ctx = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    ctx.set_default_timeout(TIMEOUT_MS)
    yield ctx
    ctx.close()


@pytest.fixture
def page(context):
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    # 4xx answers are part of the tests (422 next to the field); only script errors count
    page.on("console", lambda m: m.type == "error" and "Failed to load resource" not in m.text and errors.append(m.text))
    yield page
    assert not errors, f"errors in the page: {errors}"


class Dashboard:
    """The page and the server, with the few moves every test makes."""

    def __init__(self, page, server: Server):
        self.page = page
        self.server = server

    def open(self, view: str | None = None, preset: str | None = "ttw_ct29") -> None:
        """Load ``/``, wait until the app is ready, pick ``preset`` and go to ``view``."""
        self.page.goto(self.server.url + (f"#{view}" if view else ""))
        self.page.wait_for_selector("body[data-ready='1']", state="attached")
        if preset:
            self.choose(f"preset:{preset}")

    def choose(self, value: str) -> None:
        """Pick a vehicle in the header (``preset:<name>`` or ``vehicle:<id>``)."""
        page = self.page
        page.wait_for_function("v => Array.from(document.querySelectorAll('#vehicle-select option')).some(o => o.value === v)",
                               arg=value)
        if page.eval_on_selector("#vehicle-select", "s => s.value") != value:
            page.select_option("#vehicle-select", value)
        # The label shows the selection once its vehicle is loaded (data-selection), not the previous one's name.
        page.wait_for_function("v => document.querySelector('#vehicle-select').value === v && "
                               "document.querySelector('#vehicle-label').dataset.selection === v", arg=value)

    def go(self, view: str) -> None:
        self.page.click(f"#tabs a[data-view='{view}']")
        self.page.wait_for_selector(f"#view-{view}", state="visible")

    def wait_plot(self, selector: str, min_traces: int = 1, predicate: str = "true") -> list[dict[str, Any]]:
        """Wait until the plotly div has ``min_traces`` traces and ``predicate`` (JS over ``d``) holds; its traces."""
        self.page.wait_for_function(
            "([sel, n, pred]) => { const d = document.querySelector(sel); "
            "return !!(d && d.data && d.data.length >= n && new Function('d', 'return ' + pred)(d)); }",
            arg=[selector, min_traces, predicate])
        return self.page.eval_on_selector(
            selector, "d => d.data.map(t => ({name: t.name, type: t.type, meta: t.meta || null, n: (t.x || []).length, "
                      "symbol: t.marker ? t.marker.symbol : null, x: t.x, y: t.y, "
                      "colour: t.marker && typeof t.marker.color === 'string' ? t.marker.color : (t.line ? t.line.color : null)}))")

    def layout(self, selector: str) -> dict[str, Any]:
        return self.page.eval_on_selector(selector, "d => JSON.parse(JSON.stringify(d.layout))")

    def text(self, selector: str) -> str:
        return self.page.inner_text(selector)

    def shot(self, name: str) -> Path | None:
        """A screenshot of the viewport as ``<name>.png`` in :data:`SCREENSHOTS` (None when none was asked for)."""
        if SCREENSHOTS is None:
            return None
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        path = SCREENSHOTS / f"{name}.png"
        self.page.wait_for_timeout(400)  # let plotly finish drawing
        self.page.screenshot(path=str(path))
        return path


@pytest.fixture
def dash(page, server) -> Dashboard:
    return Dashboard(page, server)


@pytest.fixture(scope="session")
def example_log() -> Path:
    """The shipped synthetic log: CT29, 77 km/h, modes 2.1 Hz / 1.4 1/s and 7.6 Hz / 5.5 1/s (its header)."""
    return EXAMPLE_LOG


def pytest_collection_modifyitems(config, items):
    """With pytest-xdist (``-n 2 --dist loadgroup``, the default run) every browser test runs on one worker,
    one after the other, while the other worker takes the rest: one Chromium at a time on 2 cores."""
    here = Path(__file__).resolve().parent
    for item in items:
        if here in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.xdist_group("browser"))
