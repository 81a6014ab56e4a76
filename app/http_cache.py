"""Caching headers: what a browser may keep, and for how long.

* ``/vendor/*`` (the Plotly bundle, ~4.6 MB before compression): a day, then revalidated by ETag.
* A finished job's result, its record views and a sweep case's result never change (job ids are
  never reused): an hour, private. A running sweep's table does change (its rows fill in): its
  route sends ``no-cache`` itself, which this leaves alone.
* Every other ``/api`` answer (job status, listings) is live: ``no-cache`` (revalidate each time).
* The page's own files (``/``, ``/js``, ``/css``): ``no-cache`` with their ETags, so an updated
  dashboard is picked up at once while unchanged files cost a 304.

Compression is Starlette's ``GZipMiddleware`` behind :class:`BoundedGZipMiddleware` (added in
:func:`app.main.create_app`): a response larger than ``AXLELOAD_GZIP_MAX_BYTES`` (its
``Content-Length``: a views file, a result), or one that says ``Cache-Control: no-transform`` (a large
result streamed as CSV), is sent as it is, never gzipped per request (gzip of a 213 MB views file took
31.6 s of the web process's CPU per download).
"""
from __future__ import annotations

import re

from starlette.middleware.gzip import GZipMiddleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

_IMMUTABLE = re.compile(r"^/api/jobs/[^/]+/(result|views|cases/\d+(/views)?)$")


def cache_control(path: str, status: int) -> str | None:
    if status >= 400:
        return "no-store"
    if path.startswith("/vendor/"):
        return "public, max-age=86400"
    if _IMMUTABLE.match(path) and status == 200:
        return "private, max-age=3600"
    return "no-cache"


class CacheControlMiddleware:
    """Sets ``Cache-Control`` on responses that have none, and answers a matching ``If-None-Match``
    with ``304 Not Modified`` (no body), for any response that carries an ETag (files: the Plotly
    bundle, results). Pure ASGI: streamed bodies pass through untouched."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = scope.get("path", "")
        wanted = {v.decode("latin-1").strip() for k, v in scope.get("headers", []) if k.lower() == b"if-none-match"}
        wanted = {tag.strip() for value in wanted for tag in value.split(",")}
        state = {"not_modified": False}

        async def with_header(message: Message) -> None:
            if state["not_modified"]:  # the body of a 304: dropped, the response already ended
                return
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                if not any(k.lower() == b"cache-control" for k, _ in headers):
                    value = cache_control(path, int(message["status"]))
                    if value:
                        headers.append((b"cache-control", value.encode()))
                etag = next((v.decode("latin-1") for k, v in headers if k.lower() == b"etag"), None)
                if wanted and etag and int(message["status"]) == 200 and (etag in wanted or "*" in wanted):
                    state["not_modified"] = True
                    keep = {b"etag", b"cache-control", b"last-modified", b"vary"}
                    await send({"type": "http.response.start", "status": 304,
                                "headers": [(k, v) for k, v in headers if k.lower() in keep]})
                    await send({"type": "http.response.body", "body": b"", "more_body": False})
                    return
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, with_header)


def _uncompressed(message: Message, maximum_size: int) -> bool:
    """Whether a response (its start message) is sent as it is: over ``maximum_size`` bytes, or
    ``Cache-Control: no-transform``."""
    for key, value in message.get("headers", []):
        key = key.lower()
        if key == b"content-length" and value.isdigit() and int(value) > maximum_size:
            return True
        if key == b"cache-control" and b"no-transform" in value.lower():
            return True
    return False


class BoundedGZipMiddleware:
    """Gzip for responses from ``minimum_size`` to ``maximum_size`` bytes; larger ones (or those marked
    ``no-transform``) go out uncompressed, so that no download costs the web process a compression."""

    def __init__(self, app: ASGIApp, minimum_size: int = 1000, maximum_size: int = 8_000_000):
        self.app, self.minimum_size, self.maximum_size = app, minimum_size, maximum_size

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        raw = {"on": False}

        async def deciding(scope: Scope, receive: Receive, gzip_send: Send) -> None:
            async def choose(message: Message) -> None:
                if message["type"] == "http.response.start":
                    raw["on"] = _uncompressed(message, self.maximum_size)
                await (send if raw["on"] else gzip_send)(message)  # past the compressor, or through it

            await self.app(scope, receive, choose)

        await GZipMiddleware(deciding, minimum_size=self.minimum_size)(scope, receive, send)
