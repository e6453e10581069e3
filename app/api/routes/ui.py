"""The browser dashboard: ``/`` (one page), ``/static/...`` (its JS and CSS) and the plotly.js bundle.

The dashboard is one more client of the REST API: it only calls ``/api/v1``. Nothing here is in
the OpenAPI schema. plotly.js is served from the installed ``plotly`` Python package
(``plotly/package_data/plotly.min.js``), never from a CDN: the machines have no internet.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, HTTPException, Path as PathParam
from fastapi.responses import FileResponse, HTMLResponse

from ...services.reports import plotly_bundle
from ...services.tasks import package_version
from ..router import API_PREFIX

STATIC_DIR = Path(__file__).resolve().parents[2] / "static"
TEMPLATE_DIR = Path(__file__).resolve().parents[2] / "templates"
#: The dashboard's own files are revalidated on every load (ETag), so an upgrade never runs with stale JS;
#: the 4.8 MB plotly bundle changes only with the plotly package and is cached for a day.
STATIC_CACHE = "no-cache"
VENDOR_CACHE = "public, max-age=86400"
MEDIA_TYPES = {".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8",
               ".svg": "image/svg+xml", ".png": "image/png", ".ico": "image/x-icon"}

router = APIRouter(include_in_schema=False)


@lru_cache(maxsize=1)
def _environment():
    from jinja2 import Environment, FileSystemLoader, select_autoescape

    return Environment(loader=FileSystemLoader(TEMPLATE_DIR), autoescape=select_autoescape(["html"]),
                       trim_blocks=True, lstrip_blocks=True)


@router.api_route("/", methods=["GET", "HEAD"], response_class=HTMLResponse)
def dashboard() -> HTMLResponse:
    html = _environment().get_template("index.html").render(
        api_prefix=API_PREFIX, version=package_version(), plotly_available=plotly_bundle() is not None)
    return HTMLResponse(html, headers={"Cache-Control": "no-cache"})


@router.api_route("/static/vendor/plotly.min.js", methods=["GET", "HEAD"])
def plotly_js() -> FileResponse:
    path = plotly_bundle()
    if path is None:
        raise HTTPException(404, "plotly is not installed (pip install 'ttw[app]')")
    return FileResponse(path, media_type=MEDIA_TYPES[".js"], headers={"Cache-Control": VENDOR_CACHE})


@router.api_route("/static/{file_path:path}", methods=["GET", "HEAD"])
def static_file(file_path: Annotated[str, PathParam(max_length=200)]) -> FileResponse:
    """A file under ``app/static`` (no directory listing, nothing outside it; a NUL byte or any
    other path the OS refuses is a 404 too)."""
    missing = HTTPException(404, f"no static file {file_path!r}")
    if "\x00" in file_path:
        raise missing
    try:
        path = (STATIC_DIR / file_path).resolve()
        ok = path.is_relative_to(STATIC_DIR) and path.is_file() and path.suffix in MEDIA_TYPES
    except (OSError, ValueError):
        raise missing from None
    if not ok:
        raise missing
    return FileResponse(path, media_type=MEDIA_TYPES[path.suffix], headers={"Cache-Control": STATIC_CACHE})
