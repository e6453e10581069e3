"""Plain helpers of the service tests (fixtures stay in conftest.py): ``from helpers import API``."""

from __future__ import annotations

import time
from typing import Any

API = "/api/v1"
TOKEN = "s3cret-token-for-tests"


def wait_for_job(client, url: str, timeout_s: float = 30.0) -> dict[str, Any]:
    """Poll a job until it has finished (or ``timeout_s`` passed); its last state."""
    deadline = time.monotonic() + timeout_s
    while True:
        body = client.get(url).json()
        if body["state"] in ("succeeded", "failed", "cancelled") or time.monotonic() > deadline:
            return body
        time.sleep(0.02)


def assert_422_at(response, *loc: Any) -> dict[str, Any]:
    """The response is a 422 with an error at ``loc`` (a prefix of its ``loc``)."""
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert isinstance(detail, list) and detail
    locs = [tuple(item["loc"]) for item in detail]
    assert any(l[: len(loc)] == tuple(loc) for l in locs), f"no error at {loc}: {locs}"
    return response.json()
