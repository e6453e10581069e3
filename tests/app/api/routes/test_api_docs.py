"""/docs offline: Swagger UI's page names only this server's URLs, and each of them answers."""

import re

from helpers import API


def test_docs_page_loads_its_assets_from_this_server(client):
    page = client.get("/docs")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    urls = re.findall(r"""(?:src|href|url)\s*[:=]\s*['"]([^'"]+)['"]""", page.text)
    assert urls, page.text[:500]
    for url in urls:
        assert url.startswith("/"), f"{url} is not served by this server (a CDN?)"
        r = client.get(url)
        assert r.status_code == 200 and len(r.content) > 100, url
    assert "/openapi.json" in urls
    js = client.get("/docs/assets/swagger-ui-bundle.js")
    assert "javascript" in js.headers["content-type"] and b"SwaggerUIBundle" in js.content


def test_only_the_docs_assets_are_served(client):
    assert client.get("/docs/assets/../../etc/passwd").status_code == 404
    assert client.get("/docs/assets/index.html").status_code == 404
    assert client.get("/redoc").status_code == 404          # no packaged ReDoc: not offered
    assert "/docs" not in client.get("/openapi.json").json()["paths"]
    assert client.get(f"{API}/health").status_code == 200
