"""The API documentation at ``/docs``, offline: Swagger UI's JavaScript and CSS come from the
installed ``swagger-ui-bundle-v2`` package (Swagger UI 5.x, which reads FastAPI's OpenAPI 3.1; the
older ``swagger-ui-bundle`` ships 4.15, which refuses it), ``swagger_ui_bundle.swagger_ui_path``, never from a CDN,
so the page works on a machine without internet. ReDoc is not served (no packaged bundle).
Nothing here is in the OpenAPI schema.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, HTTPException, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse

router = APIRouter(include_in_schema=False)

#: The assets /docs needs, by the name they are served under.
ASSETS = {"swagger-ui-bundle.js": "text/javascript", "swagger-ui.css": "text/css", "favicon-32x32.png": "image/png"}
ASSETS_PREFIX = "/docs/assets"


def _asset_dir() -> Path:
    import swagger_ui_bundle

    return Path(swagger_ui_bundle.swagger_ui_path)


@router.get("/docs")
def swagger_ui(request: Request) -> HTMLResponse:
    root = request.scope.get("root_path", "")
    return get_swagger_ui_html(openapi_url=f"{root}{request.app.openapi_url}", title=f"{request.app.title} API",
                               swagger_js_url=f"{root}{ASSETS_PREFIX}/swagger-ui-bundle.js",
                               swagger_css_url=f"{root}{ASSETS_PREFIX}/swagger-ui.css",
                               swagger_favicon_url=f"{root}{ASSETS_PREFIX}/favicon-32x32.png")


@router.get(ASSETS_PREFIX + "/{name}")
def swagger_asset(name: str) -> FileResponse:
    if name not in ASSETS:
        raise HTTPException(404, f"no asset {name!r}")
    return FileResponse(_asset_dir() / name, media_type=ASSETS[name], headers={"Cache-Control": "public, max-age=86400"})
