"""The service's front door: one ASGI middleware that checks every HTTP request before the app sees it.

In order:

1. **Host** must be one valid ``Host`` header (RFC 9110: a name or a bracketed IP literal and an
   optional port; no userinfo, nothing after the brackets) naming one of ``allowed_hosts`` (loopback
   by default): a page on another site cannot reach a local service through DNS rebinding. 400
   otherwise.
2. **Bearer token** (when ``api_token`` is set) for everything under ``/api/`` that reads or writes
   jobs or computes (all but ``/api/health`` and ``/api/presets``). 401 otherwise.
3. **Same origin** for requests that change state (POST, PUT, PATCH, DELETE): a browser's
   ``Origin`` (or, without one, its ``Referer``) must have this request's scheme (as a TLS-terminating
   proxy forwards it), host and port;
   another site, several ``Origin`` headers or ``Sec-Fetch-Site: cross-site`` are refused, so a
   page elsewhere cannot submit a form (multipart needs no CORS preflight) to this service. 403.
4. **Body size**, enforced while the body is read: over the limit the app gets no more of it and
   the client a 413 (a declared ``Content-Length`` over the limit is refused before reading).
   JSON bodies: ``max_body_bytes``; multipart uploads: ``max_upload_bytes`` plus room for the form.

The request's client (its peer address) is recorded for the per-client queue limit
(:mod:`app.quotas`). Every response gets security headers (no sniffing, no framing, a same-origin content policy).
"""
from __future__ import annotations

import hmac
import ipaddress
import json
import re
from urllib.parse import urlsplit

from .quotas import CLIENT, client_of

PUBLIC_API = ("/api/health", "/api/presets")
UNSAFE_METHODS = {"POST", "PUT", "PATCH", "DELETE"}
FORM_ALLOWANCE = 1_000_000  # multipart: the case text and the part headers besides the file (bytes)

SECURITY_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
    (b"content-security-policy",
     b"default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
     b"img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self'; worker-src 'self' blob:; "
     b"object-src 'none'; base-uri 'self'; form-action 'self'; frame-ancestors 'none'"),
]


class _TooLarge(Exception):
    pass


#: A Host header as RFC 9110 (7.2) and RFC 3986 (3.2.2) have it: ``uri-host [ ":" port ]``, the host an
#: IP literal in brackets, or a name of letters, digits, '-' and '.' (no userinfo, nothing after the
#: bracket but a port).
_HOST = re.compile(r"^(?:\[(?P<literal>[0-9A-Fa-f:.]+)\]|(?P<name>[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9.])?))"
                   r"(?::(?P<port>[0-9]{1,5}))?$")
DEFAULT_PORTS = {"http": 80, "https": 443}


def parse_host(host: str) -> tuple[str, int | None] | None:
    """(host name, port or None) of a Host header, or None when it is not one by the standard.

    ``[::1]:8000`` → ``("::1", 8000)``, ``Example.org`` → ``("example.org", None)``; refused:
    ``localhost:1@evil.example`` (userinfo), ``[::1].evil.example``, ``[::1]evil`` (text after the
    literal), a port that is no number or over 65535, an IPv6 literal that is no address.
    """
    match = _HOST.match(host.strip())
    if match is None:
        return None
    port = match.group("port")
    if port is not None and int(port) > 65535:
        return None
    literal = match.group("literal")
    if literal is not None:
        try:
            name = str(ipaddress.IPv6Address(literal))
        except ValueError:
            return None
    else:
        name = match.group("name").lower().rstrip(".")
    return name, None if port is None else int(port)


def _host_name(host: str) -> str:
    """The host part of a Host header (``[::1]:8000`` → ``::1``), or "" when it is not a valid one."""
    parsed = parse_host(host)
    return "" if parsed is None else parsed[0]


#: Headers a reverse proxy adds (a browser page cannot add them to a cross-site form or fetch without CORS).
_PROXY_HEADERS = ("x-forwarded-for", "x-forwarded-host", "x-real-ip", "forwarded", "via")


def _request_scheme(scope, headers: dict, claimed: str) -> str:
    """The scheme the browser used: the proxy's ``X-Forwarded-Proto`` (or ``Forwarded: proto=``) when it
    says; an ``https`` origin through a proxy that terminates TLS without saying so (it adds
    ``X-Forwarded-For``, ``Via``, ...); else the connection's own."""
    forwarded = headers.get("x-forwarded-proto", "").split(",")[0].strip().lower()
    if not forwarded:
        match = re.search(r"proto=\"?(https?)", headers.get("forwarded", ""), re.IGNORECASE)
        forwarded = match.group(1).lower() if match else ""
    if forwarded in DEFAULT_PORTS:
        return forwarded
    scheme = scope.get("scheme", "http")
    if scheme == "http" and claimed.lower().startswith("https://") and any(h in headers for h in _PROXY_HEADERS):
        return "https"
    return scheme


def _origin_of(url: str) -> tuple[str, str, int] | None:
    """(scheme, host, port) of an Origin or Referer, the port defaulted by the scheme; None if unreadable."""
    try:
        parts = urlsplit(url)
        scheme = parts.scheme.lower()
        if scheme not in DEFAULT_PORTS or parts.username is not None or parts.password is not None:
            return None
        parsed = parse_host(parts.netloc)
    except ValueError:
        return None
    if parsed is None:
        return None
    return scheme, parsed[0], parsed[1] if parsed[1] is not None else DEFAULT_PORTS[scheme]


class Guard:
    """ASGI middleware applying the checks above (see the module docstring)."""

    def __init__(self, app, settings):
        self.app = app
        self.hosts = set(settings.allowed_host_list)
        self.token = settings.api_token.get_secret_value().encode() if settings.api_token else None
        self.max_body = settings.max_body_bytes
        self.max_upload = settings.max_upload_bytes + FORM_ALLOWANCE

    async def _refuse(self, send, status: int, detail: str, extra: list | None = None) -> None:
        body = json.dumps({"detail": detail}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                *SECURITY_HEADERS, *(extra or [])]})
        await send({"type": "http.response.body", "body": body})

    @staticmethod
    def _same_origin(scope, headers: dict, counts: dict, host: str) -> bool:
        """Whether a request that changes data comes from this service's own origin (or from no page).

        The origin is the ``Origin`` header (exactly one), else the ``Referer`` (a browser that sends
        no Origin still sends it, unless a policy strips it); each must match the request's scheme,
        host and port. A request with neither (a script, the CLI) is no browser's and passes;
        ``Sec-Fetch-Site: cross-site`` is refused whatever the rest says.
        """
        if headers.get("sec-fetch-site") == "cross-site" or counts.get("origin", 0) > 1:
            return False
        claimed = headers.get("origin")
        if claimed is None:
            claimed = headers.get("referer")
            if claimed is None:
                return True
        scheme = _request_scheme(scope, headers, claimed)
        parsed = parse_host(host)
        if parsed is None or scheme not in DEFAULT_PORTS:
            return False
        own = (scheme, parsed[0], parsed[1] if parsed[1] is not None else DEFAULT_PORTS[scheme])
        return _origin_of(claimed) == own

    def _protected(self, path: str) -> bool:
        return path.startswith("/api/") and not any(path == p or path.startswith(p + "/") for p in PUBLIC_API)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers, counts = {}, {}
        for key, value in scope.get("headers", []):
            name = key.decode("latin-1").lower()
            headers.setdefault(name, value.decode("latin-1"))
            counts[name] = counts.get(name, 0) + 1
        host = headers.get("host", "")
        if counts.get("host", 0) > 1 or parse_host(host) is None and not ("*" in self.hosts and not host):
            return await self._refuse(send, 400, "the Host header is not one valid host name (RFC 9110), so it is "
                                      "not served here (AXLELOAD_ALLOWED_HOSTS)")
        if "*" not in self.hosts and _host_name(host) not in self.hosts:
            return await self._refuse(send, 400, "this host name is not served here (AXLELOAD_ALLOWED_HOSTS)")
        if self.token is not None and self._protected(scope["path"]):
            auth = headers.get("authorization", "")
            scheme, _, given = auth.partition(" ")
            if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), self.token):
                return await self._refuse(send, 401, "a valid bearer token is needed (Authorization: Bearer ...)",
                                          [(b"www-authenticate", b'Bearer realm="axleload"')])
        if scope["method"] in UNSAFE_METHODS and not self._same_origin(scope, headers, counts, host):
            return await self._refuse(send, 403, "cross-origin requests that change data are refused")
        limit = self.max_upload if headers.get("content-type", "").startswith("multipart/") else self.max_body
        declared = headers.get("content-length")
        if declared is not None:
            try:
                too_big = int(declared) > limit
            except ValueError:
                return await self._refuse(send, 400, "Content-Length is not a number")
            if too_big:
                return await self._refuse(send, 413, f"the request body is over {limit} bytes")

        state = {"read": 0, "too_large": False, "started": False}

        async def limited_receive():
            message = await receive()
            if message["type"] == "http.request":
                state["read"] += len(message.get("body", b""))
                if state["read"] > limit:
                    state["too_large"] = True
                    raise _TooLarge()
            return message

        async def guarded_send(message):
            if state["too_large"]:
                if message["type"] == "http.response.start" and not state["started"]:
                    state["started"] = True
                    await self._refuse(send, 413, f"the request body is over {limit} bytes")
                return  # the app's own answer to the cut body is replaced by the 413
            if message["type"] == "http.response.start":
                state["started"] = True
                names = {k.lower() for k, _ in message.get("headers", [])}
                message = {**message, "headers": [*message.get("headers", []),
                                                  *[(k, v) for k, v in SECURITY_HEADERS if k not in names]]}
            await send(message)

        CLIENT.set(client_of(scope))  # (per-client limits: the request's context, the route's thread included)
        try:
            await self.app(scope, limited_receive, guarded_send)
        except _TooLarge:
            if not state["started"]:
                state["started"] = True
                await self._refuse(send, 413, f"the request body is over {limit} bytes")
