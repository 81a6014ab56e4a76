"""The dashboard in a real browser against the real app: presets, the form and its JSON, runs,
results, errors, the jobs panel and the influence view."""
from __future__ import annotations

import math

INERTIA_FULL = "whole-bridge accelerations (simulation only: the paper's idealisation)"


def test_page_loads_with_plotly_and_no_errors(dashboard):
    page = dashboard.page
    assert page.evaluate("typeof window.Plotly === 'object' && typeof window.Plotly.newPlot === 'function'")
    assert "ok" in dashboard.el("health").inner_text()
    options = dashboard.el("preset-select").locator("option").all_inner_texts()
    assert any(o.startswith("baseline") for o in options) and len(options) > 10
    assert page.locator("a[href='/docs']").count() >= 1
    assert dashboard.el("form-empty").is_visible()
    assert dashboard.el("run-button").is_disabled()


def test_preset_fills_the_form_and_form_and_json_stay_in_step(dashboard):
    dashboard.load_preset("baseline")
    el = dashboard.el
    assert el("vehicle-0-kind").input_value() == "sdof"
    assert el("vehicle-0-speed").input_value() == "10"
    assert el("vehicle-0-lateral").input_value() == "2"
    assert el("vehicle-0-start").input_value() == "-10"
    assert el("vehicle-0-mass").input_value() == "5000"
    assert el("road-roughness").input_value() == "average"
    assert el("road-seed").input_value() == "1"
    assert el("ident-method").input_value() == "paper"
    assert el("ident-inertia").input_value() == "full"
    assert el("ident-inertia").locator("option[value=full]").inner_text() == INERTIA_FULL
    assert el("noise-level").input_value() == "0"
    assert el("stations-table").locator("tbody tr").count() == 4
    assert el("station-3-use").is_checked() and not el("station-0-use").is_checked()
    # Labels are bound to their inputs and carry units.
    assert dashboard.page.get_by_label("Speed (m/s)").input_value() == "10"
    assert dashboard.page.get_by_label("Noise level E (%)").input_value() == "0"

    # Form → JSON
    el("vehicle-0-speed").fill("12.5")
    el("noise-level").fill("5")
    el("station-1-use").check()
    case = dashboard.case_json()
    assert case["vehicles"][0]["speed"] == 12.5
    assert case["identification"]["noise"]["level"] == 0.05
    assert case["identification"]["stations"] == ["S2", "S5"]
    el("road-roughness").select_option("C")
    el("ident-reg-mode").select_option("number")
    el("ident-reg-value").fill("0.001")
    el("ident-inertia").select_option("sensors")
    el("station-3-accel").check()
    case = dashboard.case_json()
    assert case["road"]["roughness"] == "C"
    assert case["identification"]["regularization"] == 0.001
    assert case["identification"]["inertia"] == "sensors" and case["identification"]["accelerometers"] == ["S5"]
    el("vehicle-0-kind").select_option("truck")
    case = dashboard.case_json()
    assert case["vehicles"][0]["kind"] == "truck" and "mass" not in case["vehicles"][0]
    assert case["vehicles"][0]["speed"] == 12.5
    el("add-vehicle").click()
    assert len(dashboard.case_json()["vehicles"]) == 2
    el("remove-vehicle-1").click()
    assert len(dashboard.case_json()["vehicles"]) == 1

    # JSON → form
    dashboard.edit_json(lambda c: c["vehicles"][0].update(speed=7))
    assert el("vehicle-0-speed").input_value() == "7"

    # Invalid JSON is reported and never sent.
    el("json-editor").fill('{"bridge": ')
    assert "Invalid JSON" in el("json-error").inner_text()
    el("run-button").click()
    assert "not valid" in el("form-errors").inner_text()
    assert dashboard.job_posts() == 0


def test_run_compare_forces_then_rerun_with_noise_and_crossing(dashboard, client, screenshots_dir):
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    job = dashboard.run()
    el = dashboard.el
    assert el("progress").get_attribute("aria-valuenow") == "100"
    assert "successful" in el("run-status").inner_text()

    full_id = job
    n_steps = len(client.get(f"/api/jobs/{full_id}/result").json()["time"])
    traces = dashboard.traces("force-chart-0")
    assert {"true", "identified", "static"} <= {t["name"] for t in traces}
    for t in traces:
        if t["name"] != "95 % band":  # the band is one closed outline over the span (tests/browser/test_force_bands.py)
            assert t["x"] == n_steps and t["y"] == n_steps, t
    first_error = dashboard.error_percent()
    assert 0 <= first_error < 5
    assert el("download-csv").get_attribute("href") == f"/api/jobs/{full_id}/result?format=csv"
    assert el("download-npz").get_attribute("href") == f"/api/jobs/{full_id}/result?format=npz"
    assert client.get(el("download-csv").get_attribute("href")).status_code == 200

    # Time axis, and the station responses with their selector.
    el("force-axis-time").check()
    assert dashboard.page.evaluate(
        "document.querySelector('[data-testid=force-chart-0]').layout.xaxis.title.text") == "time t (s)"
    station = dashboard.traces("station-chart")
    assert station and station[0]["name"] == "S5" and station[0]["y"] == n_steps
    el("station-select").select_option("S1")
    el("quantity-select").select_option("strain")
    assert dashboard.traces("station-chart")[0]["name"] == "S1"
    el("force-axis-position").check()

    # The results view, with the form scrolled back to its top.
    dashboard.el("json-details").locator("summary").click()
    dashboard.page.evaluate("""() => {
        document.querySelector('.case-column > .panel').scrollTop = 0;
        document.querySelector('[data-testid=results-section]').scrollIntoView({block: 'start'}); }""")
    dashboard.page.screenshot(path=str(screenshots_dir / "dashboard.png"))

    # 10 % noise and the whole-crossing method: a different error, and static weights with classes.
    el("noise-level").fill("10")
    el("ident-method").select_option("crossing")
    assert dashboard.case_json()["identification"]["noise"]["level"] == 0.1
    second = dashboard.run()
    assert second != job
    assert dashboard.error_percent() != first_error
    assert "crossing" in el("ident-summary").inner_text()
    assert el("gross-table").is_visible()
    names = {t["name"] for t in dashboard.traces("force-chart-0")}
    assert "static weight" in names


def test_refused_case_shows_the_api_errors_and_creates_no_job(dashboard, client):
    dashboard.allowed_console.append(r"status of 422")  # Chromium logs every 4xx response
    total = client.get("/api/jobs").json()["total"]
    dashboard.load_preset("baseline")
    el = dashboard.el
    el("vehicle-0-speed").fill("-1")
    el("run-button").click()
    errors = el("form-errors")
    errors.wait_for(state="visible")
    assert "vehicles.0.speed: Input should be greater than or equal to 0.001" in errors.inner_text()  # the speed bound
    speed_field = dashboard.page.locator("[data-field-path='vehicles.0.speed']")
    assert "greater than or equal to 0.001" in speed_field.locator(".field-error").inner_text()
    assert el("vehicle-0-speed").get_attribute("aria-invalid") == "true"

    el("vehicle-0-speed").fill("10")
    dashboard.edit_json(lambda c: c["vehicles"][0].update(mass=-1))
    el("run-button").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=form-errors]').innerText.includes('vehicles.0.mass')")
    assert "vehicles.0.mass: Input should be greater than or equal to 1" in errors.inner_text()  # the mass bound
    assert dashboard.job_posts() == 2
    assert client.get("/api/jobs").json()["total"] == total


def test_failed_job_shows_its_error(tight_dashboard):
    # 45 steps × 8 modes pass the costing before the run; RK4 needs 12 sub-steps per step for the plate's modes,
    # over the service's work limit of 2 000: the job fails in the worker, naming the field.
    dashboard = tight_dashboard
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    dashboard.el("solver-time-step").fill("0.05")
    dashboard.run(expect="failed")
    text = dashboard.el("run-error").inner_text()
    assert "solver.time_step" in text and "RK4" in text and "Traceback" not in text


def test_jobs_panel_lists_opens_and_deletes(dashboard, client):
    # One job from another client of the API, one from this page.
    case = client.get("/api/presets/road-good").json()
    case["bridge"].update(mesh={"nx": 12, "ny": 8}, n_modes=8)
    other = client.post("/api/jobs", json=case).json()["id"]
    dashboard.load_preset("speed-20")
    dashboard.shrink_bridge()
    job = dashboard.run()
    el = dashboard.el
    rows = el("jobs-table").get_by_test_id("job-row")
    row = dashboard.page.locator(f"tr[data-job-id='{job}']")
    row.wait_for()
    assert "successful" in row.inner_text() and "simulate" in row.inner_text() and "100 %" in row.inner_text()
    other_row = dashboard.page.locator(f"tr[data-job-id='{other}']")
    dashboard.page.wait_for_function(
        "id => document.querySelector(`tr[data-job-id=\"${id}\"]`)?.dataset.status === 'successful'", arg=other)
    assert rows.count() == len(client.get("/api/jobs", params={"limit": 25}).json()["items"])

    other_row.get_by_test_id("job-open").click()
    dashboard.page.wait_for_function(
        "id => document.querySelector('[data-testid=results-job]')?.textContent.includes(id)", arg=other[:8])
    assert dashboard.traces("force-chart-0")

    before = rows.count()
    other_row.get_by_test_id("job-delete").click()
    dashboard.page.wait_for_function("id => !document.querySelector(`tr[data-job-id=\"${id}\"]`)", arg=other)
    assert rows.count() == before - 1
    assert client.get(f"/api/jobs/{other}").status_code == 404
    assert "deleted" in el("results").inner_text()


def test_influence_surface_heatmap(dashboard):
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    el = dashboard.el
    assert el("influence-station").input_value() == "3"  # S5, the identification station
    el("influence-draw").click()
    dashboard.page.wait_for_function(
        "() => (document.querySelector('[data-testid=influence-chart]').data || []).length > 0")
    heat = dashboard.page.evaluate("""() => {
        const t = document.querySelector('[data-testid=influence-chart]').data[0];
        return {type: t.type, rows: t.z.length, cols: t.z[0].length, x: t.x.length, y: t.y.length,
                max: Math.max(...t.z.flat())}; }""")
    assert heat["type"] == "heatmap"
    assert heat["rows"] == heat["y"] > 1 and heat["cols"] == heat["x"] > 1
    assert math.isfinite(heat["max"]) and heat["max"] > 0
    el("influence-type").select_option("surface")
    assert dashboard.page.evaluate(
        "document.querySelector('[data-testid=influence-chart]').data[0].type") == "surface"
