"""Bearer token on writes, open reads, CORS."""

from helpers import API, TOKEN

AUTH = {"Authorization": f"Bearer {TOKEN}"}
VEHICLE = {"name": "v", "preset": "ttw_ct29"}


def test_writes_need_the_token_when_set(token_client):
    c = token_client
    r = c.post(f"{API}/vehicles", json=VEHICLE)
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert c.post(f"{API}/vehicles", json=VEHICLE, headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert c.post(f"{API}/vehicles", json=VEHICLE, headers={"Authorization": f"Basic {TOKEN}"}).status_code == 401
    r = c.post(f"{API}/vehicles", json=VEHICLE, headers=AUTH)
    assert r.status_code == 201
    vid = r.json()["id"]
    assert c.put(f"{API}/vehicles/{vid}", json=VEHICLE).status_code == 401
    assert c.delete(f"{API}/vehicles/{vid}").status_code == 401
    assert c.post(f"{API}/analyses/root-locus", json={"preset": "ttw_ct29", "speeds_kmh": [20]}).status_code == 401
    assert c.post(f"{API}/logs", files={"file": ("a.csv", b"x")}).status_code == 401
    assert c.delete(f"{API}/vehicles/{vid}", headers=AUTH).status_code == 204


def test_auth_is_checked_before_the_body(token_client):
    """401, never 422 or 413, for an unauthenticated write: the token is checked before the body is read."""
    r = token_client.post(f"{API}/vehicles", json={"nonsense": True})
    assert r.status_code == 401
    r = token_client.post(f"{API}/vehicles", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 401
    r = token_client.post(f"{API}/vehicles", content=b"[" * 10_000, headers={"content-type": "application/json"})
    assert r.status_code == 401
    r = token_client.post(f"{API}/vehicles", content=b"{not json", headers={**AUTH, "content-type": "application/json"})
    assert r.status_code == 422


def test_reads_stay_open(token_client):
    for path in ("/health", "/models", "/presets", "/presets/ttw_ct29", "/vehicles", "/logs", "/jobs"):
        assert token_client.get(f"{API}{path}").status_code == 200, path


def test_no_token_configured_means_open_writes(client):
    assert client.post(f"{API}/vehicles", json=VEHICLE).status_code == 201


def test_token_comparison_is_constant_time(monkeypatch, token_client):
    import secrets

    seen = []
    original = secrets.compare_digest

    def spy(a, b):
        seen.append((a, b))
        return original(a, b)
    monkeypatch.setattr(secrets, "compare_digest", spy)
    token_client.post(f"{API}/vehicles", json=VEHICLE, headers={"Authorization": "Bearer guess"})
    assert seen == [(b"guess", TOKEN.encode())]


def test_cors_off_by_default(client):
    r = client.options(f"{API}/health", headers={"Origin": "https://example.org", "Access-Control-Request-Method": "GET"})
    assert "access-control-allow-origin" not in r.headers
    r = client.get(f"{API}/health", headers={"Origin": "https://example.org"})
    assert "access-control-allow-origin" not in r.headers


def test_cors_when_configured(make_client):
    c = make_client(cors_origins=["https://dash.example.org"])
    r = c.options(f"{API}/vehicles", headers={"Origin": "https://dash.example.org", "Access-Control-Request-Method": "POST"})
    assert r.status_code == 200 and r.headers["access-control-allow-origin"] == "https://dash.example.org"
    r = c.get(f"{API}/health", headers={"Origin": "https://evil.example.org"})
    assert "access-control-allow-origin" not in r.headers
