"""Pure ASGI middleware (so they also hold for streamed bodies without Content-Length): the bearer
token (checked first), request body limits, and the nesting depth of JSON bodies."""

from __future__ import annotations

import json
import re
import secrets
from typing import Any, Callable

import numpy as np

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send


class BodyTooLarge(HTTPException):
    def __init__(self, limit: int):
        super().__init__(413, f"request body larger than {limit} bytes")


class BodySizeLimitMiddleware:
    """413 for bodies above ``limit_for(path)`` bytes (checked on Content-Length, then while reading)."""

    def __init__(self, app: ASGIApp, limit_for: Callable[[str], int]):
        self.app = app
        self.limit_for = limit_for

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        limit = self.limit_for(scope["path"])
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    length = int(value)
                except ValueError:
                    await _reply(send, 400, "invalid Content-Length")
                    return
                if length > limit:
                    await _reply(send, 413, f"request body larger than {limit} bytes")
                    return
        received = 0
        started = False

        async def limited_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise BodyTooLarge(limit)
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except BodyTooLarge as exc:
            if started:
                raise
            await _reply(send, 413, exc.detail)


async def _reply(send: Send, status: int, detail: str, headers: list | None = None) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close"), *(headers or [])]})
    await send({"type": "http.response.body", "body": body})


# -- access: the token is checked before anything reads the body --------------------------------

#: POST paths a read-only token may use: analyses, which write only to the result cache.
ANALYSIS_PATHS = re.compile(r"^/api/v1/(analyses/[a-z-]+|simulations/[a-z-]+|logs/\d+/fit)/?$")
#: Always open: health (for probes) and the API description.
OPEN_PATHS = re.compile(r"^/api/v1/(health)/?$|^/(openapi\.json|docs|redoc)")


def access_needed(method: str, path: str, reads_need_token: bool) -> str | None:
    """``None`` (open), ``"read"`` (the read or the write token) or ``"write"`` (the write token)."""
    if not path.startswith("/api/") or OPEN_PATHS.match(path) or method == "OPTIONS":
        return None
    if method in ("GET", "HEAD"):
        return "read" if reads_need_token else None
    if method == "POST" and ANALYSIS_PATHS.match(path):
        return "read"
    return "write"


class AccessMiddleware:
    """401 for a missing or wrong bearer token, before the body is read or parsed (so an
    unauthenticated client learns nothing from a 413 or 422). Sets ``scope["ttw.access"]``.

    With ``TTW_API_TOKEN`` unset everything is open. Otherwise writes need it; GETs need a token
    (it or ``TTW_API_READ_TOKEN``) when ``TTW_API_TOKEN_READS`` is true; analyses accept either token.
    """

    def __init__(self, app: ASGIApp, settings):
        self.app = app
        self.settings = settings

    def _grant(self, scope: Scope) -> str | None:
        for name, value in scope.get("headers", ()):
            if name == b"authorization":
                scheme, _, given = value.decode("latin-1").partition(" ")
                if scheme.lower() != "bearer":
                    return None
                given_b = given.strip().encode()
                write = self.settings.api_token.get_secret_value().encode()
                if secrets.compare_digest(given_b, write):
                    return "write"
                read = self.settings.api_read_token
                if read is not None and secrets.compare_digest(given_b, read.get_secret_value().encode()):
                    return "read"
                return None
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or self.settings.api_token is None:
            await self.app(scope, receive, send)
            return
        need = access_needed(scope["method"], scope["path"], self.settings.api_token_reads)
        grant = self._grant(scope) if need else None
        if need is not None and not (grant == "write" or (need == "read" and grant == "read")):
            msg = "missing or invalid bearer token" if grant is None else "this token may only read and run analyses"
            await _reply(send, 401 if grant is None else 403, msg, [(b"www-authenticate", b"Bearer")])
            return
        scope["ttw.access"] = grant or "open"
        await self.app(scope, receive, send)


# -- JSON bodies: nesting depth checked before FastAPI parses them ------------------------------

def _json_path_too_deep(data: Any, limit: int) -> list[str | int] | None:
    """The path to the first value nested deeper than ``limit``, or None (iterative: no recursion)."""
    stack: list[tuple[Any, list[str | int]]] = [(data, [])]
    while stack:
        value, path = stack.pop()
        if isinstance(value, (dict, list)):
            if len(path) >= limit:
                return path
            items = value.items() if isinstance(value, dict) else enumerate(value)
            stack.extend((v, [*path, k]) for k, v in items if isinstance(v, (dict, list)))
    return None


def check_json_depth(body: bytes, limit: int) -> tuple[list[str | int], str] | None:
    """(loc, message) when a JSON body nests deeper than ``limit`` levels, else None.

    A vectorised bracket count (numpy) bounds the depth from above; only a body whose count
    exceeds the limit is parsed to find the exact path (brackets inside strings inflate the count,
    never lower it)."""
    if not body:
        return None
    b = np.frombuffer(body, dtype=np.uint8)
    step = (np.isin(b, (91, 123)).astype(np.int32) - np.isin(b, (93, 125)).astype(np.int32))
    if step.size == 0 or int(np.cumsum(step).max(initial=0)) <= limit:
        return None
    try:
        data = json.loads(body)
    except RecursionError:
        return ["body"], f"the JSON body is nested deeper than {limit} levels"
    except ValueError:
        return None  # not JSON: FastAPI answers its own 422 (json_invalid) with the position
    path = _json_path_too_deep(data, limit)
    if path is None:
        return None
    return ["body", *path], f"nested deeper than {limit} levels (the limit of a JSON body, TTW_MAX_JSON_DEPTH)"


class JsonDepthMiddleware:
    """422 naming the location for JSON bodies nested deeper than ``limit`` (instead of FastAPI's
    400 "There was an error parsing the body" when the parser recurses too deep). Bodies above
    ``offload_bytes`` are checked in a worker thread, never on the event loop."""

    def __init__(self, app: ASGIApp, limit: int, offload_bytes: int = 64 * 1024):
        self.app = app
        self.limit = limit
        self.offload_bytes = offload_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send)
            return
        ctype = next((v for k, v in scope.get("headers", ()) if k == b"content-type"), b"")
        if not ctype.startswith(b"application/json"):
            await self.app(scope, receive, send)
            return
        chunks = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                await self.app(scope, _replay([message]), send)
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if len(body) > self.offload_bytes:
            import anyio.to_thread

            problem = await anyio.to_thread.run_sync(check_json_depth, body, self.limit)
        else:
            problem = check_json_depth(body, self.limit)
        if problem is not None:
            loc, msg = problem
            payload = json.dumps({"detail": [{"loc": loc, "msg": msg, "type": "json_too_deep"}]}).encode()
            await send({"type": "http.response.start", "status": 422,
                        "headers": [(b"content-type", b"application/json"),
                                    (b"content-length", str(len(payload)).encode())]})
            await send({"type": "http.response.body", "body": payload})
            return
        await self.app(scope, _replay([{"type": "http.request", "body": body, "more_body": False}], receive), send)


def _replay(messages: list[Message], then: Receive | None = None) -> Receive:
    queue = list(messages)

    async def receive() -> Message:
        if queue:
            return queue.pop(0)
        if then is not None:
            return await then()
        return {"type": "http.disconnect"}
    return receive
