"""Caching headers: what a browser may keep, and for how long.

* ``/vendor/*`` (the Plotly bundle, ~4.6 MB before compression): a day, then revalidated by ETag.
* A finished job's result, its record views and a sweep case's result never change (job ids are
  never reused): an hour, private. A running sweep's table does change (its rows fill in): its
  route sends ``no-cache`` itself, which this leaves alone.
* Every other ``/api`` answer (job status, listings) is live: ``no-cache`` (revalidate each time).
* The page's own files (``/``, ``/js``, ``/css``): ``no-cache`` with their ETags, so an updated
  dashboard is picked up at once while unchanged files cost a 304.

Compression is Starlette's ``GZipMiddleware`` (added in :func:`app.main.create_app`).
"""
from __future__ import annotations

import re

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
