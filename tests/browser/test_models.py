"""The dashboard's saved calibrated model files in a real Chromium against the real app: a calibration's model
saved from the page and listed with what it holds (checked against the file's own listing over HTTP), used in
the form's case and run, deleted (after a confirmation) and gone, the form's model-file field offering the
saved names and saying when its name is not one, the server's 404 and 422 shown; and the empty state.
"""
from __future__ import annotations

import json
import time
from datetime import datetime
from urllib.parse import urlparse

from .conftest import Dashboard
from .test_field import number, to_realistic


def requests_to(dashboard: Dashboard, method: str, path: str) -> int:
    return sum(1 for m, url in dashboard.requests if m == method and urlparse(url).path == path)


def clear_models(client):
    """No saved models on the server (other tests of the session may have saved some)."""
    for row in client.get("/api/models").json():
        assert client.delete(f"/api/models/{row['name']}").status_code == 204


def wait_rows(dashboard: Dashboard, count: int):
    dashboard.page.wait_for_function(
        "n => document.querySelector('[data-testid=models-block]').dataset.count === String(n)", arg=count)


def test_no_saved_models_says_how_to_get_one(dashboard, client, screenshots_dir):
    clear_models(client)
    dashboard.el("models-refresh").click()
    wait_rows(dashboard, 0)
    empty = dashboard.el("models-empty").inner_text()
    assert "No saved models yet" in empty and "calibration" in empty and "Use this calibrated model" in empty
    assert dashboard.el("models-total").inner_text() == "0 files"
    assert dashboard.page.get_by_test_id("saved-model").count() == 0
    dashboard.el("models-block").screenshot(path=str(screenshots_dir / "models-empty.png"))

    # The form's field offers nothing, says so, and a typed name is flagged as not on the server.
    dashboard.load_preset("baseline")
    dashboard.el("ident-model-toggle").check()
    note = dashboard.el("model-file-note")
    assert "No saved model files yet" in note.inner_text()
    assert dashboard.page.locator("[data-testid=model-file-options] option").count() == 0
    dashboard.el("model-file").fill("by-hand.json")
    assert note.get_attribute("data-state") == "missing"
    assert "by-hand.json is not among the saved model files" in note.inner_text()


def test_a_saved_model_is_listed_used_in_a_case_and_deleted(dashboard, client, screenshots_dir, realistic):
    page = dashboard.page
    clear_models(client)
    to_realistic(dashboard, realistic, speed=5.0)  # a crawl run of the weighed vehicle
    dashboard.el("calib-run").click()
    dashboard.el("calib-factors").wait_for(timeout=60_000)
    job = dashboard.el("calib-progress").get_attribute("data-job-id")
    name = f"calibration-{job[:12]}.json"
    dashboard.el("calib-use").click()  # saves the model (and names it in the form's case)
    row = page.locator(f"[data-testid=saved-model][data-name='{name}']")
    row.wait_for()
    wait_rows(dashboard, 1)
    assert dashboard.el("models-total").inner_text() == "1 file"

    # The row shows the file's own listing: factors to 4 decimals, the job, the stations, runs, residual.
    listed = client.get("/api/models").json()
    assert [r["name"] for r in listed] == [name]
    info = listed[0]
    assert info["job"] == job
    factors = row.get_by_test_id("saved-model-factors").inner_text()
    assert f"stiffness × {info['factors']['stiffness_factor']:.4f}" in factors
    assert f"mass × {info['factors']['mass_factor']:.4f}" in factors
    assert f"from calibration {job[:8]}" in row.get_by_test_id("saved-model-origin").inner_text()
    assert row.get_by_test_id("saved-model-origin").get_attribute("title") == f"job {job}"
    # The job it came from opens in the calibration view (the factors it shows are that job's).
    dashboard.el("calib-view").evaluate("v => v.replaceChildren()")
    row.get_by_test_id("saved-model-job").click()
    dashboard.el("calib-job").get_by_text(f"Calibration {job[:8]}").wait_for()
    calibrated_on = row.get_by_test_id("saved-model-calibrated-on").inner_text()
    assert "deflection at S1, S2, S4, S5" in calibrated_on and "plate bridge" in calibrated_on
    assert f"residual {info['residual_percent']:.2f} %" in calibrated_on and "1 run" in calibrated_on
    size = row.get_by_test_id("saved-model-size")
    assert size.get_attribute("title") == f"{info['size_bytes']} bytes"
    assert abs(number(size.inner_text()) - info["size_bytes"] / 1024) <= 0.05
    assert "null" not in dashboard.el("models-view").inner_text()

    # The form's field offers it and says what it names.
    options = page.locator("[data-testid=model-file-options] option")
    assert options.evaluate_all("os => os.map(o => o.value)") == [name]
    note = dashboard.el("model-file-note")
    assert note.get_attribute("data-state") == "saved" and f"from calibration {job[:8]}" in note.inner_text()

    # Back to the uncalibrated model, then "use in the case" from the list: the file alone in the form and JSON.
    dashboard.edit_json(lambda case: realistic(case, 5.0))
    assert dashboard.el("model-file").input_value() == ""
    row.get_by_test_id("saved-model-use").click()
    assert dashboard.case_json()["identification"]["model"]["file"] == name  # resolved or as written
    assert dashboard.el("model-file").input_value() == name
    assert name in dashboard.el("models-status").inner_text()
    dashboard.el("models-block").screenshot(path=str(screenshots_dir / "models-list.png"))
    dashboard.el("ident-model").screenshot(path=str(screenshots_dir / "models-form-field.png"))
    # (A use is told from the save when it comes over 1 s later: make sure it does.)
    time.sleep(max(0.0, datetime.fromisoformat(info["saved_at"]).timestamp() + 1.5 - time.time()))
    ran = dashboard.run(timeout=60_000)
    assert name in client.get(f"/api/jobs/{ran}/result").json()["identification"]["model"]["label"]
    assert name in dashboard.el("ident-model-label").inner_text()

    # The run named the file: a use (retention counts from it), shown once the list is refreshed.
    assert row.get_by_test_id("saved-model-used").count() == 0
    dashboard.el("models-refresh").click()
    used = client.get("/api/models").json()[0]["modified_at"]
    row.get_by_test_id("saved-model-used").wait_for()
    assert used > info["modified_at"]

    # Delete asks first: dismissed, nothing is sent.
    delete_path = f"/api/models/{name}"
    page.once("dialog", lambda d: d.dismiss())
    row.get_by_test_id("saved-model-delete").click()
    page.wait_for_timeout(200)
    assert requests_to(dashboard, "DELETE", delete_path) == 0 and row.count() == 1
    # Accepted: the file is gone on the server and from the list; the form says its name is no longer one,
    # and a run is refused (422) at the field.
    messages = []
    page.once("dialog", lambda d: (messages.append(d.message), d.accept()))
    row.get_by_test_id("saved-model-delete").click()
    wait_rows(dashboard, 0)
    assert name in messages[0]
    assert requests_to(dashboard, "DELETE", delete_path) == 1
    assert client.get("/api/models").json() == []
    assert dashboard.el("models-status").inner_text() == f"Deleted {name}."
    assert page.evaluate("() => document.activeElement.dataset.testid") == "models-refresh"  # focus kept in the list
    dashboard.el("models-empty").wait_for()
    assert note.get_attribute("data-state") == "missing" and options.count() == 0
    jobs_before = dashboard.job_posts()
    dashboard.el("run-button").click()
    errors = dashboard.el("form-errors")
    errors.get_by_text(f"no calibrated model file {name}").wait_for()
    assert "The API refused the case" in errors.inner_text()
    assert errors.get_by_test_id("error-link").inner_text() == "identification.model.file"
    assert dashboard.job_posts() == jobs_before + 1
    assert page.locator("[data-field-path='identification.model.file'] .field-error").count() == 1

    # Saved again over HTTP and deleted behind the page's back twice: a run refused for the file brings the
    # list up to date; the page's delete meets a 404 and says so.
    assert client.post(f"/api/models/from-job/{job}").status_code == 201
    dashboard.el("models-refresh").click()
    row.wait_for()
    assert client.delete(delete_path).status_code == 204
    dashboard.el("run-button").click()
    wait_rows(dashboard, 0)
    assert note.get_attribute("data-state") == "missing"

    assert client.post(f"/api/models/from-job/{job}").status_code == 201
    dashboard.el("models-refresh").click()
    row.wait_for()
    assert note.get_attribute("data-state") == "saved"
    assert client.delete(delete_path).status_code == 204
    page.once("dialog", lambda d: d.accept())
    row.get_by_test_id("saved-model-delete").click()
    dashboard.el("models-error").get_by_text(f"{name} was already gone").wait_for()
    wait_rows(dashboard, 0)
    # The page logs the refused requests (the 422 and the 404) as console errors: both expected here.
    dashboard.allowed_console += [r"status of 422", r"status of 404"]


def test_files_an_operator_placed_are_listed_and_offered_or_flagged(dashboard, client, data_dir, tmp_path, realistic,
                                                                   screenshots_dir):
    from app.cli import main

    clear_models(client)
    models = data_dir / "models"
    models.mkdir(exist_ok=True)
    # A model written by `axleload calibrate` and copied in by hand, and a stray JSON file that is no model.
    case = realistic(client.get("/api/presets/baseline").json(), 5.0)
    case["bridge"].update(mesh={"nx": 12, "ny": 8}, n_modes=8)
    (tmp_path / "case.json").write_text(json.dumps(case))
    assert main(["calibrate", str(tmp_path / "case.json"), "-o", str(models / "bridge-a.json")]) == 0
    (models / "notes.json").write_text('{"not": "a model"}')
    dashboard.el("models-refresh").click()
    wait_rows(dashboard, 2)
    page = dashboard.page
    operator = page.locator("[data-testid=saved-model][data-name='bridge-a.json']")
    stray = page.locator("[data-testid=saved-model][data-name='notes.json']")
    factors = json.loads((models / "bridge-a.json").read_text())["model"]
    assert f"stiffness × {factors['stiffness_factor']:.4f}" in operator.get_by_test_id("saved-model-factors").inner_text()
    assert "no calibration job recorded" in operator.get_by_test_id("saved-model-origin").inner_text()
    assert operator.get_attribute("data-usable") == "true" and stray.get_attribute("data-usable") == "false"
    assert "not a calibrated model file" in stray.get_by_test_id("saved-model-problem").inner_text()
    assert stray.get_by_test_id("saved-model-use").is_disabled()

    # No case in the form yet: "use" says why, and changes nothing.
    operator.get_by_test_id("saved-model-use").click()
    assert "load a preset first" in dashboard.el("models-error").inner_text()
    dashboard.load_preset("baseline")
    dashboard.el("ident-model-toggle").check()
    # The form's field offers the usable file only; naming the stray one is flagged.
    options = page.locator("[data-testid=model-file-options] option")
    assert options.evaluate_all("os => os.map(o => o.value)") == ["bridge-a.json"]
    note = dashboard.el("model-file-note")
    assert "1 saved model file: pick one" in note.inner_text()
    dashboard.el("model-file").fill("notes.json")
    assert note.get_attribute("data-state") == "unusable" and "not a usable calibrated model file" in note.inner_text()
    operator.get_by_test_id("saved-model-use").click()
    assert dashboard.el("models-error").is_hidden()
    # The editor may already show the server's resolved case (its defaults filled in): the file is what "use" set.
    assert dashboard.case_json()["identification"]["model"]["file"] == "bridge-a.json"
    assert note.get_attribute("data-state") == "saved" and "no calibration job recorded" in note.inner_text()

    # The stray file deleted from the page; the operator's stays.
    page.once("dialog", lambda d: d.accept())
    stray.get_by_test_id("saved-model-delete").click()
    wait_rows(dashboard, 1)
    assert sorted(p.name for p in models.iterdir()) == ["bridge-a.json"]

    # On a phone, in the dark theme: the list scrolls inside its box, the page does not widen.
    page.set_viewport_size({"width": 390, "height": 844})
    page.emulate_media(color_scheme="dark")
    page.wait_for_timeout(200)
    widths = page.evaluate("() => [document.documentElement.scrollWidth, document.body.scrollWidth]")
    assert max(widths) <= 390, widths
    dashboard.el("models-block").screenshot(path=str(screenshots_dir / "models-narrow-dark.png"))
