"""The dashboard for research work, in a real Chromium against the real app: comparing runs, the deck
plan, every case field, uploads of measured records and modes files, the paper's Table 2, readable
results (y-range, records, cursor), and the finish (narrow screens, focus, exports, dark theme).

Screenshots are kept under ``out/screenshots/`` (git-ignored) as the tests' artefacts.
"""
from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import urlparse

from .conftest import Dashboard

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def chart(dashboard, testid: str) -> dict:
    return dashboard.page.evaluate(
        """id => { const d = document.querySelector(`[data-testid="${id}"]`);
                   return {traces: (d.data || []).map(t => ({name: t.name, x: t.x, y: t.y})),
                           range: d.layout.yaxis.range, autorange: d.layout.yaxis.autorange,
                           shapes: (d.layout.shapes || []).map(s => ({name: s.name, x0: s.x0, x1: s.x1}))}; }""",
        testid)


def wait_resolved(dashboard):
    """Until the JSON editor shows the server's resolved case (the solver block with every default)."""
    dashboard.page.wait_for_function(
        "() => { try { const c = JSON.parse(document.querySelector('[data-testid=json-editor]').value);"
        " return c.solver && 'strain_formula' in c.solver; } catch (e) { return false; } }")


def posts(dashboard, path: str) -> int:
    return sum(1 for method, url in dashboard.requests if method == "POST" and urlparse(url).path == path)


def small_job(client, **ident) -> str:
    case = client.get("/api/presets/baseline").json()
    case["bridge"].update(mesh={"nx": 12, "ny": 8}, n_modes=8)
    case["identification"].update(ident)
    return client.post("/api/jobs", json=case).json()["id"]


def test_compare_two_jobs_overlays_their_forces_and_tables_their_differences(dashboard, client, wait_finished,
                                                                          screenshots_dir):
    a = small_job(client)
    b = small_job(client, method="crossing", noise={"level": 0.05, "model": "std", "seed": 2})
    for job in (a, b):
        assert wait_finished(client, job)["status"] == "successful"
    page = dashboard.page
    dashboard.el("jobs-refresh").click()
    for job in (a, b):
        row = page.locator(f"tr[data-job-id='{job}']")
        row.wait_for()
        page.wait_for_function("id => document.querySelector(`tr[data-job-id=\"${id}\"] [data-testid=job-desc]`)"
                               "?.textContent.includes('inertia')", arg=job)
        row.get_by_test_id("job-compare").check()
    desc = page.locator(f"tr[data-job-id='{b}']").get_by_test_id("job-desc").inner_text()
    assert "simulate" in desc and "crossing" in desc and "noise 5 %" in desc and "sdof 10 m/s" in desc and "error" in desc
    page.wait_for_function("() => (document.querySelector('[data-testid=compare-chart-0]')?.data || []).length >= 3")
    traces = chart(dashboard, "compare-chart-0")["traces"]
    names = [t["name"] for t in traces]
    assert names[0] == "true" and sum(1 for n in names if n.startswith(("A:", "B:"))) == 2, names
    assert any("paper" in n for n in names) and any("crossing" in n for n in names)
    ra = client.get(f"/api/jobs/{a}/result").json()
    assert len(traces[0]["y"]) == len(ra["time"])
    table = dashboard.el("compare-table")
    diff = table.locator("tr[data-diff=true]")
    diff_fields = diff.locator("th").all_inner_texts()
    assert "identification.method" in diff_fields and "identification.noise.level" in diff_fields
    assert "vehicles.0.speed" not in diff_fields
    errors = table.get_by_test_id("compare-error").first.locator("td").all_inner_texts()
    rb = client.get(f"/api/jobs/{b}/result").json()
    assert errors == [f"{ra['axles'][0]['error_percent']:.2f}", f"{rb['axles'][0]['error_percent']:.2f}"]
    dashboard.el("compare-panel").screenshot(path=str(screenshots_dir / "compare.png"))


def test_deck_plan_places_and_moves_stations_and_flags_off_deck_ones(dashboard, screenshots_dir):
    dashboard.load_preset("baseline")
    page = dashboard.page
    outline = dashboard.el("deck-outline")
    outline.wait_for()
    assert dashboard.page.locator("[data-testid^=deck-station-]").count() == 4
    assert "ident" in dashboard.el("deck-station-3").get_attribute("class")  # S5 identifies
    assert dashboard.el("deck-track-0").count() >= 1 and dashboard.el("deck-axle-0-0").count() == 1
    outline.scroll_into_view_if_needed()
    box = outline.bounding_box()
    # Click at a quarter of the span, three quarters of the width (y up): a new station there.
    page.mouse.click(box["x"] + 0.25 * box["width"], box["y"] + 0.25 * box["height"])
    page.wait_for_function("() => document.querySelectorAll('[data-testid^=deck-station-]').length === 5")
    new = dashboard.case_json()["stations"][-1]
    assert abs(new["x"] - 3.0) <= 0.2 and abs(new["y"] - 6.0) <= 0.2, new
    # Drag S1 to the middle of the deck.
    dot = dashboard.el("deck-station-0").locator("circle.dot")
    start = dot.bounding_box()
    page.mouse.move(start["x"] + start["width"] / 2, start["y"] + start["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + 0.5 * box["width"], box["y"] + 0.5 * box["height"], steps=8)
    page.mouse.up()
    s1 = dashboard.case_json()["stations"][0]
    assert s1["name"] == "S1" and abs(s1["x"] - 6.0) <= 0.2 and abs(s1["y"] - 4.0) <= 0.2, s1
    assert len(dashboard.case_json()["stations"]) == 5  # the drag added none
    # An off-deck position is shown before anything is sent, by the plan and by the server's check.
    dashboard.el("station-1-x").fill("15")
    assert "off the deck" in dashboard.el("deck-errors").inner_text()
    assert "off" in dashboard.el("deck-station-1").get_attribute("class")
    dashboard.el("case-checks").wait_for(state="visible")
    assert "stations.1" in dashboard.el("case-checks").inner_text()
    assert dashboard.job_posts() == 0
    dashboard.el("deck").screenshot(path=str(screenshots_dir / "deck-plan.png"))


def test_every_field_from_the_schema_and_a_truck_axle_table_run(dashboard, client):
    schema = client.get("/openapi.json").json()["components"]["schemas"]
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    el = dashboard.el
    el("bridge-thickness").focus()  # leave the JSON editor: it shows the resolved case when not being typed in
    wait_resolved(dashboard)
    shown = dashboard.case_json()
    assert shown["bridge"]["poisson_ratio"] == 0.15 and shown["solver"]["integrator"] == "rk4"  # defaults filled in
    supports = el("bridge-supports").locator("option").evaluate_all("os => os.map(o => o.value)")
    assert supports == schema["PlateBridge"]["properties"]["supports"]["enum"]
    methods = el("ident-method").locator("option").evaluate_all("os => os.map(o => o.value)")
    assert methods == schema["Identification"]["properties"]["method"]["enum"]
    for testid in ("bridge-thickness", "bridge-density", "bridge-modulus", "bridge-damping", "bridge-mesh-ny",
                   "solver-free-vibration", "solver-strain-formula", "road-n-max", "ident-trim", "ident-influence"):
        assert el(testid).count() == 1, testid
    el("bridge-thickness").fill("0.32")
    el("bridge-supports").select_option("ss-all")
    assert dashboard.case_json()["bridge"]["thickness"] == 0.32
    assert dashboard.case_json()["bridge"]["supports"] == "ss-all"
    if el("solver-patch-length").count():  # the tyre contact patch, where the schema has one
        el("solver-patch-length").fill("0.3")
        assert dashboard.case_json()["solver"]["contact_patch"]["length"] == 0.3
        el("ident-patch-points").check()
        assert dashboard.case_json()["identification"]["contact_patch"] is None
    # The identification's own model (model error) and where its axle paths come from (detectors).
    el("ident-model-toggle").check()
    el("model-stiffness").fill("1.1")
    el("model-mesh-nx").fill("10")
    model = dashboard.case_json()["identification"]["model"]
    assert model["stiffness_factor"] == 1.1 and model["mesh"]["nx"] == 10
    sources = el("kinematics-source").locator("option").evaluate_all("os => os.map(o => o.value)")
    assert sources == schema["Detectors"]["properties"]["source"]["enum"]
    el("kinematics-source").select_option("detectors")
    el("kinematics-positions").fill("-20, -15, -10")
    el("kinematics-jitter").fill("0.0005")
    kin = dashboard.case_json()["identification"]["kinematics"]
    # (the editor may already show the server's resolved block, with the other fields' defaults)
    assert (kin["source"], kin["positions"], kin["jitter"]) == ("detectors", [-20, -15, -10], 0.0005)
    el("kinematics-source").select_option("exact")
    el("ident-model-toggle").uncheck()
    assert dashboard.case_json()["identification"].get("model") is None  # left out, or null once resolved
    labels = el("ident-method").locator("option").all_inner_texts()
    assert all(label.split(":")[0] in methods for label in labels)

    el("vehicle-0-kind").select_option("truck")
    el("ident-method").select_option("moses")  # one station: static weights of any number of axles
    assert el("vehicle-0-axles").locator("tbody tr").count() == 3
    el("vehicle-0-add-axle").click()
    assert el("vehicle-0-axles").locator("tbody tr").count() == 4
    el("vehicle-0-axle-3-unsprung_masses").fill("750")
    el("vehicle-0-axle-3-spacing").fill("1.4")
    el("vehicle-0-track").fill("1.8")
    truck = dashboard.case_json()["vehicles"][0]
    assert truck["kind"] == "truck" and len(truck["axle_spacings"]) == 3 and truck["axle_spacings"][2] == 1.4
    assert truck["unsprung_masses"][3] == 750 and len(truck["tyre_stiffness"]) == 4
    assert dashboard.el("deck-track-0").count() == 2  # two wheel paths, 1.8 m apart
    assert dashboard.page.locator("[data-testid^=deck-axle-0-]").count() == 4
    job = dashboard.run()
    result = client.get(f"/api/jobs/{job}/result").json()
    assert len(result["axles"]) == 4
    assert client.get(f"/api/jobs/{job}/case").json()["vehicles"][0]["unsprung_masses"][3] == 750
    assert el("error-table").locator("tbody tr").count() == 4
    assert el("ident-inertia-row").count() == 0  # Moses: no inertia row
    assert "not used" in el("lambda-meaning").inner_text()


def test_upload_a_modes_file_and_measured_records_from_the_page(dashboard, client, screenshots_dir):
    dashboard.load_preset("baseline")
    el = dashboard.el
    el("modes-file").set_input_files(str(EXAMPLES / "modes_example.json"))
    el("modes-upload").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=modes-status]').textContent.includes('12 m × 8 m')")
    assert el("bridge-kind").input_value() == "modal"
    assert el("bridge-file").input_value() == "modes_example.json"
    assert dashboard.case_json()["bridge"] == {"kind": "modal", "file": "modes_example.json"} \
        or dashboard.case_json()["bridge"]["file"] == "modes_example.json"
    assert "12 m by 8 m" in dashboard.el("deck-plan").get_attribute("aria-label")
    assert any(m["name"] == "modes_example.json" for m in client.get("/api/modes").json())
    job = dashboard.run()
    assert client.get(f"/api/jobs/{job}/result").json()["bridge"]["length"] == 12.0

    # Measured records with their case.
    case = json.loads((EXAMPLES / "identify_example.json").read_text())
    dashboard.open_json()
    el("json-editor").fill(json.dumps(case, indent=2))
    el("measurements-file").set_input_files(str(EXAMPLES / "measurements_example.csv"))
    before = posts(dashboard, "/api/identify")
    el("identify-button").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=measurements-status]').textContent.startsWith('Identified')",
        timeout=60_000)
    assert posts(dashboard, "/api/identify") == before + 1
    ident_job = el("progress").get_attribute("data-job-id")
    record = client.get(f"/api/jobs/{ident_job}").json()
    assert record["kind"] == "identify" and record["status"] == "successful"
    assert "identify" in el("results-job").inner_text()
    traces = dashboard.traces("force-chart-0")
    assert "identified" in {t["name"] for t in traces}
    dashboard.el("uploads").screenshot(path=str(screenshots_dir / "uploads.png"))


def test_table2_view_lists_every_row_beside_the_papers_value(dashboard, client, screenshots_dir):
    el = dashboard.el
    el("table2-seeds").fill("1")
    el("table2-run").click()
    el("table2").wait_for(timeout=120_000)
    job = el("table2-progress").get_attribute("data-job-id")
    table = client.get(f"/api/jobs/{job}/result").json()
    rows = el("table2").get_by_test_id("table2-row")
    assert rows.count() == len(table["rows"]) > 30
    for i, r in enumerate(table["rows"]):
        row = rows.nth(i)
        assert row.get_attribute("data-id") == r["id"]
        paper = row.get_by_test_id("paper-value").inner_text()
        assert paper == (f"{r['paper_percent']:.2f}" if r["paper_percent"] is not None else "— (not in the paper)")
        assert row.get_by_test_id("ours-value").inner_text() == f"{r['error_percent']:.2f}"
    # A row opens its case in the form and its forces.
    target = next(i for i, r in enumerate(table["rows"]) if r["id"] == "speed-20" and r["response"] == "strain")
    rows.nth(target).get_by_test_id("table2-open").click()
    dashboard.page.wait_for_function("() => (document.querySelector('[data-testid=table2-row-chart]')?.data || []).length === 4")
    dashboard.page.wait_for_function("() => document.querySelector('[data-testid=vehicle-0-speed]')?.value === '20'")
    assert dashboard.case_json()["identification"]["response"] == "strain"
    el("paper-panel").screenshot(path=str(screenshots_dir / "table2.png"))


def spiky_truck(client) -> dict:
    """The paper's method on a 3-axle truck: near the supports the per-step solve blows up."""
    case = client.get("/api/presets/baseline").json()
    case["bridge"].update(mesh={"nx": 12, "ny": 8}, n_modes=8)
    case["vehicles"] = [{"kind": "truck", "speed": 10.0, "lateral_position": 4.0, "start_position": -1.0}]
    case["identification"].update(stations=["S1", "S2", "S4", "S5"], method="paper", regularization=0.0)
    return case


def test_a_spiky_identification_keeps_the_true_force_readable(dashboard, client, screenshots_dir):
    case = spiky_truck(client)
    dashboard.open_json()
    dashboard.el("json-editor").fill(json.dumps(case))
    job = dashboard.run()
    result = client.get(f"/api/jobs/{job}/result").json()
    axle = result["axles"][0]
    true_kn = [v / 1000 for v in axle["true_force"]]
    ident_kn = [abs(v) / 1000 for v in axle["identified_force"] if v is not None]
    c = chart(dashboard, "force-chart-0")
    lo, hi = c["range"]
    assert max(ident_kn) > 3 * max(true_kn), "the case should spike (else this test shows nothing)"
    # The true force fills at least 40 % of the plotted height; the spike is cut off.
    assert (max(true_kn) - min(true_kn)) / (hi - lo) >= 0.4 and hi < max(ident_kn)
    assert lo <= min(true_kn) and hi >= max(max(true_kn), axle["static_load"] / 1000)
    trimmed = [s for s in c["shapes"] if s["name"] == "trimmed"]
    span = result["bridge"]["length"]
    assert [(s["x0"], s["x1"]) for s in trimmed] == [(0, 0.1 * span), (0.9 * span, span)]
    assert {"enters", "leaves"} <= {s["name"] for s in c["shapes"]}
    dashboard.el("force-chart-0").screenshot(path=str(screenshots_dir / "force-readable.png"))
    dashboard.el("force-full-range").check()
    full = chart(dashboard, "force-chart-0")
    assert full["autorange"] is True
    assert dashboard.page.evaluate(
        "document.querySelector('[data-testid=force-chart-0]')._fullLayout.yaxis.range[1]") >= max(ident_kn) * 0.99


def test_results_records_cursor_focus_tooltips_and_exports(dashboard, client, screenshots_dir):
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    dashboard.el("noise-level").fill("5")
    job = dashboard.run()
    page = dashboard.page
    el = dashboard.el
    # Keyboard focus moved to the results.
    page.wait_for_function("() => document.activeElement?.dataset.testid === 'results-job'")
    # The record the method was given (noisy), its reconstruction and the residual.
    names = [t["name"] for t in dashboard.traces("record-chart-S5")]
    assert names == ["given to the method (noisy)", "reconstructed", "residual"]
    views = client.get(f"/api/jobs/{job}/views").json()
    clean = client.get(f"/api/jobs/{job}/result").json()["stations"]["S5"]["deflection"]
    shown = page.evaluate("document.querySelector('[data-testid=\"record-chart-S5\"]').data[0].y")
    assert shown == [v * 1e3 for v in views["records"]["stations"]["S5"]["measured"]] and shown != [v * 1e3 for v in clean]
    # The paper's figures of this run.
    assert dashboard.traces("fig-road")[0]["y"] > 100
    assert [t["name"] for t in dashboard.traces("fig-decomposition")] == ["total", "interaction part", "inertia part"]
    el("fig5-draw").click()  # Fig. 5: the station's influence surface in 3-D
    page.wait_for_function(
        "() => document.querySelector('[data-testid=influence-chart]').data?.[0]?.type === 'surface'")
    # The time cursor moves the axles on the deck plan and a marker on every chart.
    x_before = float(el("deck-axle-0-0").get_attribute("data-x"))
    slider = el("time-cursor")
    n = int(slider.get_attribute("max"))
    slider.evaluate("(s, v) => { s.value = v; s.dispatchEvent(new Event('input')); }", str(n // 2))
    assert el("deck-time").text_content().startswith("t = ")
    x_mid = float(el("deck-axle-0-0").get_attribute("data-x"))
    assert x_mid != x_before and 0 < x_mid < 12
    for testid in ("force-chart-0", "station-chart", "record-chart-S5", "fig-decomposition"):
        shapes = chart(dashboard, testid)["shapes"]
        assert any(s["name"] == "cursor" for s in shapes), testid
    # "Error" is explained; λ too, for the paper's method; the inertia row is there (not Moses).
    assert "Σ|F_identified − F_true| / Σ|F_true|" in el("error-formula").get_attribute("title")
    assert "Tikhonov" in el("lambda-meaning").inner_text()
    assert el("ident-inertia-row").count() == 1
    result = client.get(f"/api/jobs/{job}/result").json()
    assert el("ident-model-label").inner_text() == result["identification"]["model"]["label"]
    assert el("ident-kinematics-label").inner_text().startswith(result["identification"]["kinematics"]["label"])
    # Text alternatives and exports.
    assert "error" in el("force-chart-0").get_attribute("aria-label")
    with page.expect_download() as dl:
        el("force-chart-0").locator("xpath=ancestor::figure").get_by_test_id("export-svg").click()
    assert dl.value.suggested_filename.endswith(".svg")
    with page.expect_download() as dl:
        el("force-chart-0").locator("xpath=ancestor::figure").get_by_test_id("export-png").click()
    assert dl.value.suggested_filename.endswith(".png")
    el("results-section").screenshot(path=str(screenshots_dir / "results-research.png"))
    # Pinned: the run waits in the comparison for another.
    el("pin-run").click()
    dashboard.el("compare-empty").wait_for()
    assert "One run chosen" in el("compare-empty").inner_text()


def test_edits_are_never_lost_silently(dashboard):
    page = dashboard.page
    el = dashboard.el
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    dashboard.run()
    assert el("results-stale").is_hidden()
    el("vehicle-0-speed").fill("11")
    el("results-stale").wait_for(state="visible")
    # A preset over unsaved edits asks; saying no keeps the edits.
    dialogs = []
    page.once("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
    el("preset-select").select_option("speed-20")
    page.wait_for_function("() => document.querySelector('[data-testid=preset-select]').value === 'baseline'")
    assert dialogs and "edits" in dialogs[0]
    assert el("vehicle-0-speed").input_value() == "11"
    # A reload keeps the case (it lives in the address).
    page.reload()
    page.wait_for_selector("body[data-ready='true']")
    assert el("vehicle-0-speed").input_value() == "11"
    assert dashboard.case_json()["bridge"]["mesh"] == {"nx": 12, "ny": 8}
    page.once("dialog", lambda d: d.accept())
    el("preset-select").select_option("speed-20")
    page.wait_for_function("() => document.querySelector('[data-testid=vehicle-0-speed]')?.value === '20'")


def test_error_summary_links_to_its_field(dashboard):
    dashboard.allowed_console.append(r"status of 422")  # Chromium logs every 4xx response
    dashboard.load_preset("baseline")
    dashboard.el("vehicle-0-speed").fill("-1")
    dashboard.el("run-button").click()
    link = dashboard.el("form-errors").get_by_test_id("error-link").first
    link.wait_for()
    assert link.inner_text() == "vehicles.0.speed"
    link.click()
    assert dashboard.page.evaluate("document.activeElement.dataset.testid") == "vehicle-0-speed"


def test_narrow_screen_dark_theme(browser, server, screenshots_dir):
    context = browser.new_context(viewport={"width": 390, "height": 844}, color_scheme="dark")
    try:
        page = context.new_page()
        board = Dashboard(page, server).open()
        board.load_preset("baseline")
        board.shrink_bridge()
        board.run()
        page.wait_for_timeout(300)
        widths = page.evaluate("() => [document.documentElement.scrollWidth, document.body.scrollWidth, window.innerWidth]")
        assert widths[0] <= 390 and widths[1] <= 390, widths
        bg = page.evaluate("getComputedStyle(document.body).backgroundColor")
        assert bg == "rgb(15, 20, 27)", bg  # the dark theme's background
        page.screenshot(path=str(screenshots_dir / "narrow-dark.png"), full_page=True)
        page.set_viewport_size({"width": 1440, "height": 1000})
        page.wait_for_timeout(300)
        page.screenshot(path=str(screenshots_dir / "desktop-dark.png"))
        board.check_clean()
    finally:
        context.close()
