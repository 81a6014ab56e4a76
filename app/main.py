"""The web application: ``create_app()`` builds it from one :class:`~app.settings.Settings`."""
from __future__ import annotations

import logging
import math
import reprlib
from contextlib import asynccontextmanager
from pathlib import Path

import anyio.to_thread
from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from starlette.routing import compile_path
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException

from core import __version__
from core import CaseError

from .errors import (DISK_FULL, DataBudgetFull, FilesMissing, InputError, QueueFull, disk_full, encodable, store_busy,
                     too_many_digits)
from .http_cache import BoundedGZipMiddleware, CacheControlMiddleware
from .routers import bridges, dashboard, files, identify, jobs, models, system, traffic, with_field_locs
from .quotas import SubmissionGate
from .security import Guard
from .service import JobService, ServiceUnavailable
from .settings import Settings

log = logging.getLogger(__name__)
_HERE = Path(__file__).resolve().parent
#: The dashboard: shipped inside the package by a wheel (app/static), beside the package in a checkout.
STATIC_DIR = _HERE / "static" if (_HERE / "static").is_dir() else _HERE.parent / "static"
#: Most errors listed in one 422, and the longest excerpt of an offending value quoted in it.
MAX_ERRORS, MAX_EXCERPT = 20, 80


def _plotly_js() -> Path | None:
    """The installed plotly package's own bundle (served locally: no CDN)."""
    try:
        import plotly
    except ImportError:  # pragma: no cover
        return None
    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    return path if path.exists() else None


def _docs_assets() -> Path | None:
    """Swagger UI and ReDoc bundles from the installed ``fastapi-offline`` package (served locally)."""
    try:
        import fastapi_offline
    except ImportError:  # pragma: no cover
        return None
    path = Path(fastapi_offline.__file__).parent / "static"
    return path if (path / "swagger-ui-bundle.js").exists() else None


#: What ReDoc's bundle loads from a CDN, and the local stand-in: an empty image (``img-src data:``).
_CDN_LOGO = b"https://cdn.redoc.ly/redoc/logo-mini.svg"
_NO_LOGO = b"data:image/svg+xml,%3Csvg xmlns='http://www.w3.org/2000/svg' width='1' height='1'/%3E"


def local_redoc(bundle: bytes) -> bytes:
    """ReDoc's bundle with nothing fetched from elsewhere (its logo replaced by an empty image)."""
    return bundle.replace(_CDN_LOGO, _NO_LOGO)


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 3, 6, 6, MAX_EXCERPT, 40


def _excerpt(value):
    """A short, JSON-safe excerpt of an offending value (finite numbers as they are, the rest as text)."""
    if value is None or isinstance(value, bool) or isinstance(value, int) and abs(value) < 10**15:
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    text = value if isinstance(value, str) else _REPR.repr(value)  # depth- and length-limited
    return encodable(text if len(text) <= MAX_EXCERPT else text[:MAX_EXCERPT - 1] + "…")


def short_errors(errors) -> list[dict]:
    """Validation errors as a 422 body: the field, the reason, at most a short excerpt of the value."""
    out = []
    for err in with_field_locs(errors)[:MAX_ERRORS]:
        loc = [p if isinstance(p, int) else encodable(str(p)) for p in err.get("loc", ())]
        item = {"loc": loc, "msg": encodable(str(err.get("msg", ""))[:600]), "type": err.get("type")}
        if "input" in err:
            item["input"] = _excerpt(err["input"])
        out.append(item)
    if len(errors) > MAX_ERRORS:
        out.append({"loc": ["body"], "msg": f"… and {len(errors) - MAX_ERRORS} more errors", "type": "value_error"})
    return out


def unreadable_body(exc: BaseException) -> str | None:
    """Why a JSON body that the framework could not parse (its generic 400) cannot be read, when the reason is
    one the user can fix: an integer longer than Python reads, or nesting deeper than the parser goes."""
    cause = exc.__cause__
    if isinstance(cause, RecursionError):
        return "not valid JSON here: nested too deeply"
    if isinstance(cause, ValueError) and "digits" in str(cause):
        return too_many_digits()
    return None


def create_app(settings: Settings | None = None, service: JobService | None = None) -> FastAPI:
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        app.state.settings = settings
        app.state.service = service or JobService(settings)
        # The threads that run synchronous routes and file responses: bounded (anyio's default is 40).
        anyio.to_thread.current_default_thread_limiter().total_tokens = settings.web_threads
        log.info("axleload %s: data in %s, executor %s", __version__, settings.data_dir, settings.executor)
        try:
            yield
        finally:
            if service is None:
                app.state.service.close()

    app = FastAPI(title="axleload", version=__version__, lifespan=lifespan, docs_url=None, redoc_url=None,
                  description="Simulate vehicle–bridge interaction and identify dynamic axle loads from bridge "
                              "responses. All quantities SI; deflection downward positive, strain tension "
                              "positive, forces compression positive."
                              + (" Job, sweep, identify and bridge endpoints need `Authorization: Bearer <token>`."
                                 if settings.api_token else ""))
    app.state.settings = settings

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, exc: RequestValidationError):
        return JSONResponse(status_code=422, content={"detail": short_errors(exc.errors())})

    def _redacted(request: Request, message: str) -> str:
        service_ = getattr(request.app.state, "service", None)
        return service_.redact(message) if service_ is not None else encodable(message[:600])

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException):
        # The framework's 400 for a body it could not parse: a 422 at ``body`` saying why and the limit, when the
        # user can fix it (without Python's hint on its digit limit); any other HTTP error as the framework has it.
        msg = unreadable_body(exc) if exc.status_code == 400 else None
        if msg is None:
            return await http_exception_handler(request, exc)
        return JSONResponse(status_code=422, content={"detail": [{"loc": ["body"], "msg": msg, "type": "json_invalid"}]})

    @app.exception_handler(CaseError)
    async def _case_error(request: Request, exc: CaseError):
        return JSONResponse(status_code=422, content={"detail": [
            {"loc": ["body", *encodable(exc.field).split(".")], "msg": _redacted(request, exc.message),
             "type": "value_error"}]})

    @app.exception_handler(InputError)
    async def _input_error(request: Request, exc: InputError):
        return JSONResponse(status_code=422, content={"detail": [
            {"loc": ["body", *(p if isinstance(p, int) else encodable(str(p)) for p in exc.loc)],
             "msg": _redacted(request, exc.message), "type": "value_error"}]})

    @app.exception_handler(FilesMissing)
    async def _files_missing(_request: Request, exc: FilesMissing):
        return JSONResponse(status_code=404, content={"detail": str(exc)})

    @app.exception_handler(OSError)
    @app.exception_handler(OperationalError)
    async def _storage_error(_request: Request, exc: Exception):
        # A full disk is a 507 saying how to free space; the job store locked for longer than its timeout
        # (30 s) a 503, try again; any other storage error stays a 500 (and is logged).
        if disk_full(exc):
            return JSONResponse(status_code=507, content={"detail": DISK_FULL})
        if store_busy(exc):
            log.warning("job store unavailable: %s", exc)
            return JSONResponse(status_code=503, content={"detail": "the job store is busy or unavailable; try again"},
                                headers={"Retry-After": "10"})
        log.error("storage error", exc_info=exc)
        return JSONResponse(status_code=500, content={"detail": "Internal Server Error"})

    @app.exception_handler(DataBudgetFull)
    async def _budget_full(_request: Request, exc: DataBudgetFull):
        return JSONResponse(status_code=507, content={"detail": str(exc)})

    @app.exception_handler(QueueFull)
    async def _queue_full(_request: Request, exc: QueueFull):
        return JSONResponse(status_code=429, content={"detail": str(exc)}, headers={"Retry-After": "30"})

    @app.exception_handler(ServiceUnavailable)
    async def _unavailable(_request: Request, exc: ServiceUnavailable):
        return JSONResponse(status_code=503, content={"detail": str(exc)}, headers={"Retry-After": "10"})

    for router in (system.router, jobs.router, identify.router, bridges.router, files.router, models.router,
                   dashboard.router, traffic.router):
        app.include_router(router)
    # Compressed JSON and Plotly bundle (the inner middleware sets Cache-Control first).
    app.add_middleware(SubmissionGate, slots=settings.submission_slots)  # innermost: a burst cannot starve reads
    app.add_middleware(CacheControlMiddleware)
    app.add_middleware(BoundedGZipMiddleware, minimum_size=1000, maximum_size=settings.gzip_max_bytes)
    app.add_middleware(Guard, settings=settings)  # outermost: the checks come before anything else

    operations: list = []  # (path regex, methods) of the documented operations

    @app.api_route("/api/{rest:path}", methods=["GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"],
                   include_in_schema=False)
    def _no_such_operation(request: Request):
        # Under /api/, a path no operation has is a 404, a method its path lacks a 405 listing the ones it
        # has (not the static files' answer for the dashboard).
        if not operations:
            for template, methods in app.openapi()["paths"].items():
                operations.append((compile_path(template)[0], {m.upper() for m in methods}))
        allowed = sorted({m for regex, methods in operations if regex.match(request.url.path) for m in methods})
        if "GET" in allowed:
            allowed.append("HEAD")
        if not allowed:
            return JSONResponse(status_code=404, content={"detail": "no such operation"})
        return JSONResponse(status_code=405, content={"detail": "method not allowed"},
                            headers={"Allow": ", ".join(allowed)})

    docs = _docs_assets()
    if docs is not None:
        redoc_js: list[bytes] = []

        @app.get("/vendor/docs/redoc.standalone.js", include_in_schema=False)
        def redoc_bundle() -> Response:
            # ReDoc shows Redocly's logo from a CDN (which the content policy blocks): served without it.
            if not redoc_js:
                redoc_js.append(local_redoc((docs / "redoc.standalone.js").read_bytes()))
            return Response(redoc_js[0], media_type="application/javascript")

        app.mount("/vendor/docs", StaticFiles(directory=docs), name="docs-assets")

        @app.get("/docs", include_in_schema=False)
        def swagger_ui() -> HTMLResponse:
            return get_swagger_ui_html(openapi_url=app.openapi_url, title="axleload API",
                                       swagger_js_url="/vendor/docs/swagger-ui-bundle.js",
                                       swagger_css_url="/vendor/docs/swagger-ui.css",
                                       swagger_favicon_url="/vendor/docs/favicon.png",
                                       swagger_ui_parameters={"validatorUrl": None})  # (no call to a validator)

        @app.get("/redoc", include_in_schema=False)
        def redoc() -> HTMLResponse:
            return get_redoc_html(openapi_url=app.openapi_url, title="axleload API",
                                  redoc_js_url="/vendor/docs/redoc.standalone.js",
                                  redoc_favicon_url="/vendor/docs/favicon.png", with_google_fonts=False)

    plotly_js = _plotly_js()
    if plotly_js is not None:
        @app.get("/vendor/plotly.min.js", include_in_schema=False)
        def plotly_bundle():
            return FileResponse(plotly_js, media_type="application/javascript")

    if STATIC_DIR.is_dir():
        app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="static")
    return app
