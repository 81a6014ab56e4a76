"""Sweeps and Table 2 in numbers one can take away, in a real Chromium against the real app: a seeded
sweep's mean ± std row per value and its CSV files (cases, per value), Table 2's spread over the seeds,
its CSV and the reasons for its differences from the paper. Every number is checked against the job's
own result over HTTP."""
from __future__ import annotations

import csv
import io
import statistics
from pathlib import Path

import pytest

from .test_sweeps import open_from_jobs_panel, small_baseline


def download(page, button) -> tuple[str, list[dict]]:
    with page.expect_download() as dl:
        button.click()
    return dl.value.suggested_filename, list(csv.DictReader(io.StringIO(Path(dl.value.path()).read_text())))


def test_sweep_mean_std_per_value_and_csv(dashboard, client, wait_finished):
    base = small_baseline(client)
    base["identification"]["noise"]["level"] = 0.05
    sweep = client.post("/api/sweeps", json={"base": base, "grid": {"vehicles.0.speed": [8.0, 12.0]},
                                             "seeds": [1, 2, 3]}).json()["id"]
    assert wait_finished(client, sweep, timeout=120)["status"] == "successful"
    page = dashboard.page
    open_from_jobs_panel(dashboard, sweep)
    dashboard.el("sweep-stats").wait_for()
    rows = client.get(f"/api/jobs/{sweep}/result").json()["rows"]
    per_value = {v: [r["axles"][0]["error_percent"] for r in rows if r["values"]["vehicles.0.speed"] == v]
                 for v in (8.0, 12.0)}
    shown = dashboard.el("sweep-stats").get_by_test_id("sweep-stats-row")
    assert shown.count() == 2
    for i, v in enumerate((8.0, 12.0)):
        row = shown.nth(i)
        assert row.locator("th").inner_text() == f"{v:g}" and row.locator("td").first.inner_text() == "3"
        text = row.locator("td[data-quantity=error_percent]").first.inner_text()
        mean, std = (float(x) for x in text.split(" ± "))
        assert mean == round(statistics.mean(per_value[v]), 2) and std == round(statistics.stdev(per_value[v]), 2)
    name, cases = download(page, dashboard.el("sweep-csv"))
    assert name == f"axleload-sweep-{sweep[:8]}-cases.csv" and len(cases) == 6
    for line, r in zip(cases, rows):
        assert int(line["case"]) == r["index"] and float(line["vehicles.0.speed"]) == r["values"]["vehicles.0.speed"]
        assert float(line["v0.a0.error_percent"]) == r["axles"][0]["error_percent"]
        assert float(line["v0.a0.static_weight_n"]) == pytest.approx(r["axles"][0]["static_weight"]) \
            if r["axles"][0].get("static_weight") is not None else line["v0.a0.static_weight_n"] == ""
    name, stats = download(page, dashboard.el("sweep-stats-csv"))
    assert name.endswith("-per-value.csv") and [float(s["vehicles.0.speed"]) for s in stats] == [8.0, 12.0]
    for s, v in zip(stats, (8.0, 12.0)):
        assert int(s["n"]) == 3
        assert float(s["v0.a0.error_percent.mean"]) == pytest.approx(statistics.mean(per_value[v]), rel=1e-12)
        assert float(s["v0.a0.error_percent.std"]) == pytest.approx(statistics.stdev(per_value[v]), rel=1e-12)


def test_table2_spread_csv_and_differences(dashboard, client):
    el = dashboard.el
    el("table2-seeds").fill("2")  # two seeds: a spread
    el("table2-run").click()
    el("table2").wait_for(timeout=120_000)
    page = dashboard.page
    job = el("table2-progress").get_attribute("data-job-id")
    table = client.get(f"/api/jobs/{job}/result").json()
    first = table["rows"][0]
    row = el("table2").get_by_test_id("table2-row").first
    spread = row.get_by_test_id("ours-spread").inner_text()
    seeds = first["error_percent_per_seed"]
    assert spread.startswith(f"± {statistics.stdev(seeds):.2f} (") and f"{min(seeds):.2f} to {max(seeds):.2f}" in spread
    name, lines = download(page, el("table2-csv"))
    assert name == f"axleload-table2-{job[:8]}.csv" and len(lines) == len(table["rows"])
    for line, r in zip(lines, table["rows"]):
        assert line["case"] == r["id"] and line["response"] == r["response"] and int(line["axle"]) == r["axle"] + 1
        assert float(line["error_percent"]) == r["error_percent"]
        assert [float(x) for x in line["best_error_percent_per_seed"].split(";")] == r["best_error_percent_per_seed"]
        assert float(line["error_percent_std"]) == pytest.approx(statistics.stdev(r["error_percent_per_seed"]))
    reasons = el("table2-differences")
    reasons.locator("summary").click()
    assert "Strain" in reasons.inner_text() and "No inertia" in reasons.inner_text()


def test_sweep_units_as_in_the_form_and_station_positions(dashboard, client):
    """Noise is typed and shown in % in the sweep as in the form; the API and the CSV keep the fraction.
    A station's position and the identification model's factors are sweepable parameters."""
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    el = dashboard.el
    options = el("sweep-param").locator("option").evaluate_all("os => os.map(o => o.value)")
    assert "stations.3.x" in options and "stations.3.y" in options
    assert not any(o.startswith("identification.model.") for o in options)  # no model block: nothing to vary
    el("sweep-param").select_option("identification.noise.level")
    el("sweep-values").fill("2, 5")
    hint = el("sweep-hint").inner_text()
    assert "Current value: 0 %" in hint and "in %" in hint
    el("sweep-run").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=sweep-progress]').dataset.status === 'successful'"
        " && document.querySelectorAll('[data-testid=sweep-row]').length === 2", timeout=60_000)
    sweep = el("sweep-progress").get_attribute("data-job-id")
    assert client.get(f"/api/jobs/{sweep}/case").json()["grid"] == {"identification.noise.level": [0.02, 0.05]}
    shown = [row.locator("td").first.inner_text() for row in el("sweep-table").get_by_test_id("sweep-row").all()]
    assert shown == ["2", "5"]
    x = dashboard.page.evaluate("document.querySelector('[data-testid=sweep-chart]').data[0].x")
    assert x == [2, 5]
    assert "Noise level E (%)" in el("sweep-table").inner_text()
    _, cases = download(dashboard.page, el("sweep-csv"))
    assert [float(c["identification.noise.level"]) for c in cases] == [0.02, 0.05]
    # With a model block, its factors can be swept too.
    dashboard.edit_json(lambda c: c["identification"].update(model={"stiffness_factor": 0.95, "mass_factor": 1.0}))
    dashboard.page.wait_for_function(
        "() => [...document.querySelectorAll('[data-testid=sweep-param] option')]"
        ".some(o => o.value === 'identification.model.stiffness_factor')")
