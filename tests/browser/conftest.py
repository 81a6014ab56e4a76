"""Browser tests: the real app (uvicorn, inline executor, a temporary data dir) driven by a real Chromium.

Nothing is mocked. Debian's ``/usr/bin/chromium`` is used through Playwright; ``make test`` installs it
when missing. Every page records its console errors and every request it makes: a test fails if the
page logs an unexpected error or asks anything of a host other than this machine.
"""
from __future__ import annotations

import json
import re
import socket
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlparse

import httpx
import pytest
import uvicorn

from app.main import create_app
from app.settings import Settings

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
LOCAL_HOSTS = {"127.0.0.1", "localhost", "::1"}
SCREENSHOTS = Path(__file__).resolve().parents[2] / "out" / "screenshots"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory) -> Path:
    """The server's data directory (for a file an operator would place there by hand, as in ``models/``)."""
    return tmp_path_factory.mktemp("axleload-browser")


@pytest.fixture(scope="session")
def server(data_dir):
    """The app on a free port, in a background thread; yields its base URL."""
    settings = Settings(data_dir=data_dir, executor="inline")
    with _serve(create_app(settings)) as (base, _):
        yield base


@pytest.fixture
def process_server(tmp_path):
    """Another app, whose jobs run on a pool of one spawned worker process (a test may stop it with
    SIGSTOP to hold a sweep at a known point); yields its base URL and the app."""
    app = create_app(Settings(data_dir=tmp_path, executor="process", max_workers=1))
    with _serve(app) as served:
        yield served


@contextmanager
def _serve(app):
    """Serve ``app`` on a free port in a background thread: (its base URL, the app) until the end."""
    port = _free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", lifespan="on")
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, name="uvicorn", daemon=True)
    thread.start()
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 30
    while True:
        try:
            if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if not thread.is_alive() or time.monotonic() > deadline:
            pytest.fail("the app did not answer /api/health within 30 s")
        time.sleep(0.05)
    try:
        yield base, app
    finally:
        srv.should_exit = True
        thread.join(timeout=10)


@pytest.fixture(scope="session")
def client(server):
    """An HTTP client of the same server (to check what the browser did, never to fake it)."""
    with httpx.Client(base_url=server, timeout=30) as http:
        yield http


@pytest.fixture(scope="session")
def browser():
    if not CHROMIUM.exists():
        pytest.fail(f"Chromium is missing ({CHROMIUM}): `make test` installs it (Debian package chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


class Dashboard:
    """The page plus what it logged and requested, and the steps the tests share."""

    def __init__(self, page, base: str):
        self.page = page
        self.base = base
        self.console_errors: list[str] = []
        self.requests: list[tuple[str, str]] = []
        self.allowed_console: list[str] = []  # regexes of console errors a test expects
        page.on("console", lambda msg: msg.type == "error" and self.console_errors.append(msg.text))
        page.on("pageerror", lambda err: self.console_errors.append(f"page error: {err}"))
        page.on("request", lambda req: self.requests.append((req.method, req.url)))

    def open(self):
        self.page.goto(self.base + "/")
        self.page.wait_for_selector("body[data-ready='true']")
        return self

    def el(self, testid: str):
        return self.page.get_by_test_id(testid)

    def load_preset(self, name: str = "baseline"):
        self.el("preset-select").select_option(name)
        self.page.wait_for_function(
            "name => document.querySelector('[data-testid=preset-description]').textContent !== ''"
            " && document.querySelector('[data-testid=vehicle-0-speed]') !== null", arg=name)

    def case_json(self) -> dict:
        return json.loads(self.el("json-editor").input_value())

    def open_json(self):
        details = self.el("json-details")
        if not details.evaluate("d => d.open"):
            details.locator("summary").click()

    def edit_json(self, edit):
        """Apply ``edit(case)`` through the advanced JSON editor."""
        self.open_json()
        case = self.case_json()
        edit(case)
        self.el("json-editor").fill(json.dumps(case, indent=2))

    def shrink_bridge(self):
        def small(case):
            case["bridge"]["mesh"] = {"nx": 12, "ny": 8}
            case["bridge"]["n_modes"] = 8
        self.edit_json(small)
        assert self.el("bridge-n-modes").input_value() == "8"

    def job_posts(self) -> int:
        return sum(1 for method, url in self.requests if method == "POST" and urlparse(url).path == "/api/jobs")

    def run(self, expect: str = "successful", timeout: float = 30_000) -> str:
        """Click Run and wait for the new job to finish with ``expect`` (and its results to show)."""
        previous = self.el("progress").get_attribute("data-job-id")
        self.el("run-button").click()
        self.page.wait_for_function(
            """([prev, s]) => { const bar = document.querySelector('[data-testid=progress]');
                               return bar.dataset.jobId && bar.dataset.jobId !== prev && bar.dataset.status === s; }""",
            arg=[previous, expect], timeout=timeout)
        job = self.el("progress").get_attribute("data-job-id")
        if expect == "successful":
            self.page.wait_for_function(
                "id => document.querySelector('[data-testid=results-job]')?.textContent.includes(id)",
                arg=job[:8], timeout=timeout)
        return job

    def traces(self, testid: str) -> list[dict]:
        return self.page.evaluate(
            """id => (document.querySelector(`[data-testid="${id}"]`).data || []).map(t => ({
                   name: t.name, type: t.type, x: t.x ? t.x.length : null, y: t.y ? t.y.length : null}))""",
            testid)

    def error_percent(self, row: int = 0) -> float:
        return float(self.el(f"error-row-{row}").get_by_test_id("error-percent").inner_text())

    def check_clean(self):
        foreign = [url for _, url in self.requests
                   if urlparse(url).scheme in ("http", "https", "ws", "wss")
                   and urlparse(url).hostname not in LOCAL_HOSTS]
        assert not foreign, f"requests to other hosts: {foreign}"
        unexpected = [m for m in self.console_errors
                      if not any(re.search(pattern, m) for pattern in self.allowed_console)]
        assert not unexpected, f"console errors: {unexpected}"


@pytest.fixture(scope="session")
def browser_context(browser):
    """One context for the session (its HTTP cache keeps the Plotly bundle); each test gets its own page."""
    context = browser.new_context(viewport={"width": 1440, "height": 1000}, accept_downloads=True)
    try:
        yield context
    finally:
        context.close()


@contextmanager
def _dashboard_on(browser_context, base: str):
    page = browser_context.new_page()
    page.set_default_timeout(15_000)
    board = Dashboard(page, base)
    try:
        yield board.open()
        board.check_clean()
    finally:
        page.close()


@pytest.fixture
def dashboard(browser_context, server):
    """A fresh page on the dashboard; checks its requests and console errors afterwards."""
    with _dashboard_on(browser_context, server) as board:
        yield board


@pytest.fixture
def process_dashboard(browser_context, process_server):
    """A fresh page on :func:`process_server`'s dashboard (checked the same way), and that app."""
    base, app = process_server
    with _dashboard_on(browser_context, base) as board:
        yield board, app


@pytest.fixture
def tight_dashboard(browser_context, tmp_path):
    """A fresh page on an app whose solver work limit (``AXLELOAD_MAX_SOLVER_WORK``) is 2 000: a plate's RK4
    sub-steps, which only its modes can tell, make a job over it fail when it runs (a failed job to show)."""
    app = create_app(Settings(data_dir=tmp_path, executor="inline", max_solver_work=2000))
    with _serve(app) as (base, _), _dashboard_on(browser_context, base) as board:
        yield board


@pytest.fixture(scope="session")
def screenshots_dir() -> Path:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    return SCREENSHOTS


@pytest.fixture
def wait_finished():
    """``wait_finished(client, job_id)``: poll a job (over HTTP) until it finishes; its record."""

    def wait(client, job_id: str, timeout: float = 60) -> dict:
        deadline = time.monotonic() + timeout
        while True:
            job = client.get(f"/api/jobs/{job_id}").json()
            if job["status"] in ("successful", "failed", "dismissed"):
                return job
            if time.monotonic() > deadline:
                pytest.fail(f"job {job_id} did not finish within {timeout} s")
            time.sleep(0.1)

    return wait
