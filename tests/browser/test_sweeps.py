"""Reopening past jobs and sweeps, in a real browser against the real app: a job's case back in the
form, a sweep's progress, table and chart, one case of it in the results view, and the API's refusals."""
from __future__ import annotations

import os
import signal
import time
from urllib.parse import urlparse

import httpx
import pytest

SMALL = {"mesh": {"nx": 12, "ny": 8}, "n_modes": 8}


def small_baseline(client) -> dict:
    case = client.get("/api/presets/baseline").json()
    case["bridge"].update(SMALL)
    return case


def open_from_jobs_panel(dashboard, job_id: str):
    page = dashboard.page
    dashboard.el("jobs-refresh").click()
    page.wait_for_function(
        "id => document.querySelector(`tr[data-job-id=\"${id}\"]`)?.dataset.status === 'successful'", arg=job_id)
    page.locator(f"tr[data-job-id='{job_id}']").get_by_test_id("job-open").click()


def sweep_posts(dashboard) -> int:
    return sum(1 for method, url in dashboard.requests if method == "POST" and urlparse(url).path == "/api/sweeps")


def chart(dashboard, testid: str) -> dict:
    return dashboard.page.evaluate(
        """id => { const d = document.querySelector(`[data-testid="${id}"]`);
                   return {traces: (d.data || []).map(t => ({name: t.name, x: t.x, y: t.y,
                                                            error: t.error_y && t.error_y.visible ? t.error_y : null})),
                           layout: d.layout}; }""", testid)


def test_reopening_a_past_job_fills_the_form_with_its_case(dashboard, client, screenshots_dir, wait_finished):
    case = small_baseline(client)
    case["vehicles"][0].update(speed=13.5, lateral_position=2.5)
    case["road"]["roughness"] = "good"
    case["identification"].update(method="crossing")
    case["identification"]["noise"]["level"] = 0.03
    job = client.post("/api/jobs", json=case).json()["id"]
    wait_finished(client, job)
    el = dashboard.el
    assert el("form-empty").is_visible()

    open_from_jobs_panel(dashboard, job)
    dashboard.page.wait_for_function(
        "id => document.querySelector('[data-testid=results-job]')?.textContent.includes(id)", arg=job[:8])
    assert el("vehicle-0-speed").input_value() == "13.5"
    assert el("vehicle-0-lateral").input_value() == "2.5"
    assert el("road-roughness").input_value() == "good"
    assert el("ident-method").input_value() == "crossing"
    assert el("noise-level").input_value() == "3"
    assert el("bridge-mesh-nx").input_value() == "12" and el("bridge-n-modes").input_value() == "8"
    assert dashboard.case_json()["vehicles"][0]["speed"] == 13.5
    assert dashboard.case_json() == client.get(f"/api/jobs/{job}/case").json()
    description = el("preset-description").inner_text()
    assert "Reopened" in description and job[:8] in description
    assert el("preset-select").input_value() == ""
    assert not el("run-button").is_disabled()
    # The span shading comes from the result's bridge.
    span = client.get(f"/api/jobs/{job}/result").json()["bridge"]["length"]
    shape = chart(dashboard, "force-chart-0")["layout"]["shapes"][0]
    assert (shape["x0"], shape["x1"]) == (0, span)
    assert "span 12 m × 8 m" in el("results").inner_text()

    # A sweep reopens too: its base case into the form, its grid into the sweep controls, its table.
    base = small_baseline(client)
    base["identification"]["noise"]["level"] = 0.05
    sweep = client.post("/api/sweeps", json={"base": base, "grid": {"vehicles.0.lateral_position": [1.5, 2.5]},
                                             "seeds": [1, 2]}).json()["id"]
    wait_finished(client, sweep)
    open_from_jobs_panel(dashboard, sweep)
    dashboard.page.wait_for_function(
        "id => document.querySelector('[data-testid=sweep-job]')?.textContent.includes(id)", arg=sweep[:8])
    assert el("sweep-table").get_by_test_id("sweep-row").count() == 4
    assert el("sweep-param").input_value() == "vehicles.0.lateral_position"
    assert el("sweep-values").input_value() == "1.5, 2.5"
    assert el("sweep-seeds").input_value() == "2"
    assert el("noise-level").input_value() == "5" and el("vehicle-0-speed").input_value() == "10"
    # Two seeds per value: the chart's points are means, with min–max bars.
    rows = client.get(f"/api/jobs/{sweep}/result").json()["rows"]
    trace = chart(dashboard, "sweep-chart")["traces"][0]
    assert trace["x"] == [1.5, 2.5]
    errors = [[r["axles"][0]["error_percent"] for r in rows if r["values"]["vehicles.0.lateral_position"] == y]
              for y in (1.5, 2.5)]
    assert trace["y"] == pytest.approx([sum(e) / 2 for e in errors])
    assert trace["error"]["array"] == pytest.approx([max(e) - sum(e) / 2 for e in errors])
    assert trace["error"]["arrayminus"] == pytest.approx([sum(e) / 2 - min(e) for e in errors])
    dashboard.page.wait_for_timeout(400)  # the smooth scroll to the sweep
    dashboard.page.screenshot(path=str(screenshots_dir / "sweep-seeds.png"))


def test_sweep_of_vehicle_speed_table_chart_and_one_case(dashboard, client, screenshots_dir):
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    el = dashboard.el
    el("sweep-param").select_option("vehicles.0.speed")
    el("sweep-values").fill("5, 10, 15, 20")
    assert "4 values → 4 cases" in el("sweep-hint").inner_text()
    assert "Current value: 10" in el("sweep-hint").inner_text()
    el("sweep-run").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=sweep-progress]').dataset.status === 'successful'"
        " && document.querySelectorAll('[data-testid=sweep-row]').length === 4", timeout=30_000)
    sweep = el("sweep-progress").get_attribute("data-job-id")
    assert el("sweep-progress").get_attribute("aria-valuenow") == "100"
    assert "4/4 cases" in el("sweep-status").inner_text()
    assert client.get(f"/api/jobs/{sweep}/case").json()["grid"] == {"vehicles.0.speed": [5, 10, 15, 20]}

    table = client.get(f"/api/jobs/{sweep}/result").json()
    rows = el("sweep-table").get_by_test_id("sweep-row")
    for i, speed in enumerate([5, 10, 15, 20]):
        row = rows.nth(i)
        cells = row.locator("td").all_inner_texts()
        assert cells[0] == str(speed) and cells[1] == "successful"
        axle = table["rows"][i]["axles"][0]
        assert row.get_by_test_id("sweep-error-percent").inner_text() == f"{axle['error_percent']:.2f}"
        assert row.get_by_test_id("sweep-error-trimmed").inner_text() == f"{axle['error_percent_trimmed']:.2f}"
        assert row.get_by_test_id("sweep-static-weight").inner_text() == "—"  # the paper's method has none

    plot = chart(dashboard, "sweep-chart")
    assert len(plot["traces"]) == 1
    trace = plot["traces"][0]
    assert trace["x"] == [5, 10, 15, 20] and len(trace["y"]) == 4
    assert trace["y"] == pytest.approx([r["axles"][0]["error_percent"] for r in table["rows"]])
    assert trace["error"] is None  # one run per value: no bars
    assert plot["layout"]["xaxis"]["title"]["text"] == "Vehicle 1 speed (m/s)"
    el("sweep-metric-trimmed").check()
    assert chart(dashboard, "sweep-chart")["traces"][0]["y"] == pytest.approx(
        [r["axles"][0]["error_percent_trimmed"] for r in table["rows"]])
    el("sweep-metric-error").check()

    dashboard.page.evaluate("document.querySelector('[data-testid=sweep-panel]').scrollIntoView({block: 'start'})")
    dashboard.page.wait_for_timeout(300)
    dashboard.page.screenshot(path=str(screenshots_dir / "sweep.png"))

    # Case 2 (15 m/s) in the results view.
    rows.nth(2).get_by_test_id("sweep-open-case").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=results-job]')?.textContent.includes('case 2')")
    assert sweep[:8] in el("results-job").inner_text()
    assert "vehicles.0.speed = 15" in el("results-sweep-case").inner_text()
    n_steps = len(client.get(f"/api/jobs/{sweep}/cases/2").json()["time"])
    traces = dashboard.traces("force-chart-0")
    assert {"true", "identified"} <= {t["name"] for t in traces}
    # The band is one closed outline over the span, not one point per step (tests/browser/test_force_bands.py).
    assert all(t["x"] == n_steps for t in traces if t["name"] != "95 % band")
    assert el("download-csv").get_attribute("href") == f"/api/jobs/{sweep}/cases/2?format=csv"
    assert client.get(el("download-csv").get_attribute("href")).status_code == 200
    assert "current" in rows.nth(2).get_attribute("class")
    dashboard.page.wait_for_timeout(400)
    dashboard.page.screenshot(path=str(screenshots_dir / "sweep-case.png"))

    # The jobs panel lists the sweep, and its Open button is live.
    job_row = dashboard.page.locator(f"tr[data-job-id='{sweep}']")
    job_row.wait_for()
    assert "sweep" in job_row.inner_text() and job_row.get_by_test_id("job-open").is_enabled()


def test_bad_sweep_value_shows_the_api_message(dashboard, client):
    dashboard.allowed_console.append(r"status of 422")  # Chromium logs every 4xx response
    total = client.get("/api/jobs").json()["total"]
    dashboard.load_preset("baseline")
    el = dashboard.el
    el("sweep-param").select_option("vehicles.0.speed")

    el("sweep-values").fill("5, fast")  # not a number: refused here, nothing sent
    el("sweep-run").click()
    assert "“fast” is not a number" in el("sweep-errors").inner_text()
    assert sweep_posts(dashboard) == 0

    el("sweep-values").fill("5, -1")
    el("sweep-run").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=sweep-errors]').innerText.includes('greater than or equal to 0.001')")
    text = el("sweep-errors").inner_text()
    assert "refused the sweep" in text
    assert "grid entry “vehicles.0.speed”" in text and "vehicles.0.speed=-1" in text
    assert el("sweep-values").get_attribute("aria-invalid") == "true"
    assert sweep_posts(dashboard) == 1
    assert client.get("/api/jobs").json()["total"] == total
    assert el("sweep-run-card").is_hidden()


def _sweep_worker(service, job_id: str, position: int, timeout: float = 60.0) -> int:
    """The pid of the worker process running the sweep's ``position``-th task, once it runs it."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        futures = service._futures.get(job_id) or []
        if len(futures) > position and (pid := service.runner.worker_pid(futures[position])) is not None:
            return pid
        time.sleep(0.01)
    pytest.fail(f"task {position} of sweep {job_id} never ran")


def test_a_running_sweeps_rows_appear_and_one_opens_before_it_ends(process_dashboard, screenshots_dir):
    """Eight cases on one worker process, as four chunks of two; the worker is stopped (SIGSTOP)
    once it has taken the third chunk, so the page must show cases 0-3 while 4-7 are pending
    (these crawl over the deck, about half a second each: the third chunk is caught running)."""
    dashboard, app = process_dashboard
    page, el = dashboard.page, dashboard.el
    page.evaluate("performance.setResourceTimingBufferSize(5000)")  # (to time the page's requests)
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    el("sweep-param").select_option("vehicles.0.speed")
    el("sweep-values").fill("6, 7, 8, 9, 0.15, 0.16, 0.17, 0.18")
    el("sweep-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=sweep-progress]').dataset.jobId")
    sweep = el("sweep-progress").get_attribute("data-job-id")
    pid = _sweep_worker(app.state.service, sweep, 2)  # (it runs cases 4 and 5 for about a second)
    os.kill(pid, signal.SIGSTOP)
    try:
        page.wait_for_function(
            """() => { const rows = [...document.querySelectorAll('[data-testid=sweep-row]')];
                       return rows.filter((r) => r.dataset.status === 'successful').length === 4; }""",
            timeout=60_000)
        assert el("sweep-progress").get_attribute("data-status") == "running"
        rows = el("sweep-table").get_by_test_id("sweep-row")
        assert [rows.nth(i).get_attribute("data-status") for i in range(8)] == ["successful"] * 4 + ["pending"] * 4
        for i in range(8):
            assert rows.nth(i).get_by_test_id("sweep-open-case").is_enabled() == (i < 4)
        assert "not finished yet" in rows.nth(6).inner_text() and "pending" in rows.nth(6).inner_text()
        counts = el("sweep-counts").inner_text()
        assert "4 successful, 4 pending" in counts and "running: 4 of 8 done" in counts
        assert chart(dashboard, "sweep-chart")["traces"][0]["x"] == [6, 7, 8, 9]  # the finished cases only
        assert "4 cases not finished are left out" in el("sweep-chart-note").inner_text()
        page.evaluate("document.querySelector('[data-testid=sweep-view] table').scrollIntoView({block: 'center'})")
        page.wait_for_timeout(300)
        page.screenshot(path=str(screenshots_dir / "sweep-running.png"))

        # Case 1 (7 m/s) opens in the results view while the others still wait.
        rows.nth(1).get_by_test_id("sweep-open-case").click()
        page.wait_for_function(
            "() => document.querySelector('[data-testid=results-job]')?.textContent.includes('case 1')")
        assert "vehicles.0.speed = 7" in el("results-sweep-case").inner_text()
        assert {"true", "identified"} <= {t["name"] for t in dashboard.traces("force-chart-0")}
        assert httpx.get(f"{dashboard.base}/api/jobs/{sweep}").json()["status"] == "running"

        # While it runs, the page fetches the table again and again, no faster than the jobs panel
        # refreshes (1.5 s).
        fetches = """() => performance.getEntriesByType('resource')
            .filter((e) => new URL(e.name).pathname.endsWith('/result')).map((e) => e.startTime)"""
        page.wait_for_function(f"() => ({fetches})().length >= 3")
        starts = page.evaluate(fetches)
        gaps = [b - a for a, b in zip(starts, starts[1:])]
        assert min(gaps) > 1450, gaps  # (ms)

        # The jobs panel's Open works on the running sweep too: the same rows, still live.
        dashboard.el("jobs-refresh").click()
        job_row = page.locator(f"tr[data-job-id='{sweep}']")
        page.wait_for_function(
            "id => document.querySelector(`tr[data-job-id=\"${id}\"]`)?.dataset.status === 'running'", arg=sweep)
        job_row.get_by_test_id("job-open").click()
        page.wait_for_function("() => document.querySelectorAll('[data-testid=sweep-row][data-status=pending]')"
                               ".length === 4")
    finally:
        os.kill(pid, signal.SIGCONT)
    page.wait_for_function(
        """() => document.querySelector('[data-testid=sweep-progress]').dataset.status === 'successful'
                 && document.querySelectorAll('[data-testid=sweep-row][data-status=successful]').length === 8""",
        timeout=60_000)
    assert chart(dashboard, "sweep-chart")["traces"][0]["x"] == [0.15, 0.16, 0.17, 0.18, 6, 7, 8, 9]
    assert "pending" not in el("sweep-counts").inner_text()
    assert "current" in el("sweep-table").get_by_test_id("sweep-row").nth(1).get_attribute("class")
