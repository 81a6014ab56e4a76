"""The dashboard's field panel in a real Chromium against the real app: a calibration started from the
page (its factors, frequencies and residual as a view, its model file into the form's case, then a run
that identifies with it) and a small COST 323 accuracy study (the table of both methods, the
time-varying error, the error histogram), each checked against the job's own result over HTTP.
"""
from __future__ import annotations

from urllib.parse import urlparse

from .conftest import Dashboard


def to_realistic(dashboard: Dashboard, realistic, speed: float | None = None):
    """The baseline on a small mesh in the field-realistic setting (the shared ``realistic`` fixture)."""
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    dashboard.edit_json(lambda case: realistic(case, speed))
    dashboard.page.wait_for_function("() => !document.querySelector('[data-testid=ident-model]') ||"
                                     " document.querySelector('[data-testid=model-stiffness]')?.value === '0.95'")


def posts(dashboard: Dashboard, path: str) -> int:
    return sum(1 for method, url in dashboard.requests if method == "POST" and urlparse(url).path == path)


def number(text: str) -> float:
    return float(text.split()[0])


def test_calibration_from_the_page_shows_its_factors_and_its_model_file_identifies(dashboard, client, screenshots_dir,
                                                                                  realistic):
    page = dashboard.page
    to_realistic(dashboard, realistic, speed=5.0)  # a crawl run of the weighed vehicle
    dashboard.el("calib-run").click()
    dashboard.el("calib-factors").wait_for(timeout=60_000)
    assert posts(dashboard, "/api/calibrations") == 1
    job = dashboard.el("calib-progress").get_attribute("data-job-id")
    doc = client.get(f"/api/jobs/{job}/result").json()
    c = doc["calibration"]
    # The page shows the job's own numbers (4 decimals for the factors).
    shown = number(dashboard.el("calib-factors-stiffness").inner_text())
    assert shown == round(c["stiffness_factor"], 4)
    # The model was 0.95 of the truth's stiffness: the factor found brings it back up (≈ 1/0.95).
    assert 1.0 < shown < 1.12
    assert number(dashboard.el("calib-factors-mass").inner_text()) == round(c["mass_factor"], 4)
    residual = dashboard.el("calib-factors-residual").inner_text()
    assert residual.endswith("%") and number(residual) == round(c["residual_percent"], 2)
    measured = dashboard.el("calib-factors-f-measured").inner_text()
    if c["measured_frequency_hz"] is None:
        assert "not seen" in measured
    else:
        assert measured.endswith("Hz") and abs(number(measured) - c["measured_frequency_hz"]) < 1e-3
    assert dashboard.el("calib-factors-runs").inner_text() == str(c["runs"])
    assert set(page.locator("[data-testid=calib-lines] th").all_inner_texts()) == {"S1", "S2", "S4", "S5"}
    assert "null" not in dashboard.el("calib-view").inner_text()
    dashboard.el("calib-block").screenshot(path=str(screenshots_dir / "field-calibration.png"))

    # Use it: the file is saved on the server and named alone in the form's identification model.
    dashboard.el("calib-use").click()
    page.wait_for_function("() => document.querySelector('[data-testid=calib-use-status]').textContent.includes('Saved')")
    dashboard.open_json()
    for _ in range(100):  # the editor follows the form: on a loaded machine, a moment later
        model = dashboard.case_json()["identification"]["model"]
        if set(model) <= {"file", "use"}:
            break
        page.wait_for_timeout(100)
    assert model["file"] == f"calibration-{job[:12]}.json" and set(model) <= {"file", "use"}
    assert dashboard.el("model-file").input_value() == model["file"]
    # The case runs with it: the identification says which model it used.
    ran = dashboard.run(timeout=60_000)
    label = client.get(f"/api/jobs/{ran}/result").json()["identification"]["model"]["label"]
    assert model["file"] in label
    assert model["file"] in dashboard.el("ident-model-label").inner_text()


def test_study_from_the_page_shows_the_cost323_table_and_the_histogram(dashboard, client, screenshots_dir,
                                                                      realistic):
    page = dashboard.page
    to_realistic(dashboard, realistic)
    # Bad input first: nothing is sent.
    dashboard.el("study-trucks").fill("1")
    dashboard.el("study-run").click()
    assert "2 to 1000" in dashboard.el("study-error").inner_text()
    assert posts(dashboard, "/api/studies") == 0

    dashboard.el("study-trucks").fill("3")
    dashboard.el("study-seed").fill("2")
    dashboard.el("study-run").click()
    dashboard.el("study-table").wait_for(timeout=90_000)
    assert posts(dashboard, "/api/studies") == 1
    job = dashboard.el("study-progress").get_attribute("data-job-id")
    acc = client.get(f"/api/jobs/{job}/result").json()
    assert client.get(f"/api/jobs/{job}/case").json()["trucks"] == 3

    rows = page.get_by_test_id("study-row")
    assert rows.count() == 4
    gross = page.locator("[data-testid=study-row][data-criterion=gross_vehicle_weight]")
    best = gross.locator("td[data-method=best]").all_inner_texts()
    moses = gross.locator("td[data-method=moses]").all_inner_texts()
    # n, mean %, std %, π0 %, δ_min %, class: the job's own values, both methods side by side.
    for shown, row in ((best, acc["cost323"]["gross_vehicle_weight"]),
                       (moses, acc["moses"]["cost323"]["gross_vehicle_weight"])):
        assert shown[0] == "3" == str(row["n"])
        assert float(shown[1]) == round(row["mean_percent"], 2)
        assert float(shown[2]) == round(row["std_percent"], 2)
        # Three weighings are too few for COST 323 (at least 10): no class, no π0, no δ_min.
        assert row["class"] is None and row["classified"] is False and row["n_required"] == 10
        assert shown[3] == shown[4] == "–" and shown[5] == "not classified"
    gross_cell = gross.locator("td[data-method=best][data-testid=class]")
    assert gross_cell.get_attribute("title") == "n = 3 weighings, at least 10 needed"
    # Every weighed criterion has fewer than 10 weighings with 3 trucks: none is classified, nor the system.
    assert acc["cost323"]["overall"] is None and acc["moses"]["cost323"]["overall"] is None
    assert dashboard.el("overall-best").inner_text() == dashboard.el("overall-moses").inner_text() == "not classified"
    note = dashboard.el("study-small-sample").inner_text()
    assert "gross vehicle weight (n = 3 weighings, at least 10 needed)" in note
    for key, r in acc["cost323"].items():
        if isinstance(r, dict) and r["n"]:
            assert r["not_classified"] in note
    dynamic = dashboard.el("study-dynamic").inner_text()
    assert f"mean {acc['dynamic_error_percent']['mean']:.2f} %" in dynamic
    assert f"mean {acc['moses']['dynamic_error_percent']['mean']:.2f} %" in dynamic
    setting = dashboard.el("study-setting").inner_text()
    assert "axle detectors at x = -7.00, -3.50, 1.00 m" in setting and "stiffness" in setting

    # The histogram: both methods, on the study's bins; every truck counted (in a bin or outside).
    traces = page.evaluate("""() => document.querySelector('[data-testid=study-histogram]').data
        .map(t => ({name: t.name, type: t.type, y: Array.from(t.y)}))""")
    assert [t["type"] for t in traces] == ["bar", "bar"] and "Moses" in traces[1]["name"]
    hist = acc["histograms"]["gross_percent"]
    assert traces[0]["y"] == hist["best"]["counts"] and traces[1]["y"] == hist["moses"]["counts"]
    assert sum(traces[0]["y"]) + hist["best"]["outside"] == 3
    assert "null" not in dashboard.el("study-view").inner_text()  # nothing missing shows as a word
    dashboard.el("field-panel").screenshot(path=str(screenshots_dir / "field-study.png"))
    dashboard.el("study-hist-field").select_option("single_axle_percent")
    page.wait_for_function("n => Array.from(document.querySelector('[data-testid=study-histogram]').data[0].y)"
                           ".reduce((a, b) => a + b, 0) === n",
                           arg=sum(acc["histograms"]["single_axle_percent"]["best"]["counts"]))

    # The jobs panel opens the study in the same view (no raw JSON any more).
    dashboard.el("study-view").evaluate("v => v.replaceChildren()")
    dashboard.el("jobs-refresh").click()
    page.locator(f"tr[data-job-id='{job}'] [data-testid=job-open]").click()
    dashboard.el("study-table").wait_for()
    assert "3 trucks" in page.locator(f"tr[data-job-id='{job}']").get_by_test_id("job-desc").inner_text()


def test_calibration_from_measured_records_uploaded_on_the_page(dashboard, client, tmp_path, realistic):
    import dataclasses

    from app.schemas import CaseSchema
    from core.cases.case import run_case
    from core.field.detectors import simulate_hits
    from core.cases.measurements import records_from_simulation, write_records

    to_realistic(dashboard, realistic, speed=5.0)
    dashboard.edit_json(lambda c: c["identification"].update(inertia="none", accelerometers=[]))
    # No file chosen: said so, nothing sent.
    dashboard.el("calib-records-run").click()
    assert "measurements CSV" in dashboard.el("calib-error").inner_text()
    assert posts(dashboard, "/api/calibrations/records") == 0

    # The records of the weighed truck's crossing, made from the same case on the true bridge.
    case = dashboard.case_json()
    core_case = CaseSchema.model_validate(case).to_core()
    sim = run_case(dataclasses.replace(core_case, identification=None), cache_dir=False)
    hits = simulate_hits(core_case.vehicles, core_case.kinematics.detectors)
    csv_path = write_records(records_from_simulation(sim, core_case.identification, hits=hits), tmp_path / "run.csv")
    dashboard.el("calib-records-file").set_input_files(str(csv_path))
    dashboard.el("calib-records-run").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=calib-progress]').dataset.status === 'successful'"
        " && document.querySelector('[data-testid=calib-factors]')", timeout=60_000)
    assert posts(dashboard, "/api/calibrations/records") == 1 and posts(dashboard, "/api/calibrations") == 0
    job = dashboard.el("calib-progress").get_attribute("data-job-id")
    found = client.get(f"/api/jobs/{job}/result").json()["calibration"]["stiffness_factor"]
    assert number(dashboard.el("calib-factors-stiffness").inner_text()) == round(found, 4)
    # The model had 0.95 of the truth's stiffness: the measured crossing says so within 1 %.
    assert abs(found * 0.95 - 1.0) < 0.01
