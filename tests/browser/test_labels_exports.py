"""What each number is, in a real Chromium against the real app: a run from measured records says it is
measured (no class, no error, no "simulated" wording, its own y-range), every run is labelled idealised or
field-realistic in its titles, exports, the jobs list and the comparison; every chart exports SVG and PNG
(2× and 4×) without the screen's notes, and no chart offers to upload itself anywhere."""
from __future__ import annotations

import re
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

#: Words a measured-record run must not show: it was not simulated, nothing is exact, no model error is known.
SIMULATION_WORDS = re.compile(r"simulat|exact axle paths|no model error|as simulated|beyond D\(|[ABCD]\(\d+\)", re.IGNORECASE)


def identify_uploaded(dashboard) -> str:
    """The example case and its measured records, identified from the page; the identify job's id."""
    el = dashboard.el
    dashboard.load_preset("baseline")
    dashboard.open_json()
    el("json-editor").fill((EXAMPLES / "identify_example.json").read_text())
    el("measurements-file").set_input_files(str(EXAMPLES / "measurements_example.csv"))
    el("identify-button").click()
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=measurements-status]').textContent.startsWith('Identified')",
        timeout=60_000)
    job = el("progress").get_attribute("data-job-id")
    dashboard.page.wait_for_function(
        "id => document.querySelector('[data-testid=results-job]')?.textContent.includes(id)", arg=job[:8])
    return job


def chart_layout(dashboard, testid: str) -> dict:
    return dashboard.page.evaluate(
        """id => { const d = document.querySelector(`[data-testid="${id}"]`);
                   return {range: d.layout.yaxis.range || null, autorange: d.layout.yaxis.autorange ?? null,
                           annotations: (d.layout.annotations || []).map(a => ({name: a.name || null, text: a.text}))}; }""",
        testid)


def test_a_measured_record_run_is_labelled_measured(dashboard, client):
    job = identify_uploaded(dashboard)
    result = client.get(f"/api/jobs/{job}/result").json()
    assert all("true_force" not in a for a in result["axles"])  # the API's word: no truth
    el = dashboard.el
    text = el("results").inner_text()
    assert not SIMULATION_WORDS.search(text), SIMULATION_WORDS.search(text)
    assert not re.search(r"\bnull\b", text)
    assert el("run-label").get_attribute("data-setting") == "measured records"
    assert "measured" in el("ident-records").inner_text()
    assert el("ident-model-label").inner_text() == "the case's bridge model"
    assert "not measured" in el("ident-kinematics-label").inner_text()
    # No reference weight: the axle table gives the identified static weight, and no error and no class.
    table = el("error-table")
    assert table.get_attribute("data-measured") == "true"
    heads = table.locator("thead th").all_inner_texts()
    assert not any("Error" in t or "class" in t for t in heads), heads
    shown = float(el("error-row-0").get_by_test_id("static-weight").inner_text())
    assert shown == round(result["axles"][0]["static_weight"] / 1000, 2)
    # The station chart is the records as measured; the force chart's y-range is the identified force's own.
    assert "as measured" in el("station-chart").locator("xpath=ancestor::figure").inner_text()
    ident_kn = sorted(v / 1000 for v in result["axles"][0]["identified_force"] if v is not None)
    layout = chart_layout(dashboard, "force-chart-0")
    lo, hi = layout["range"]
    assert lo <= ident_kn[len(ident_kn) // 50] and hi >= ident_kn[-len(ident_kn) // 50 - 1]
    assert hi - lo < 3 * (ident_kn[-1] - ident_kn[0]) + 1
    # The jobs list says it too.
    row = dashboard.page.locator(f"tr[data-job-id='{job}']").get_by_test_id("job-desc")
    dashboard.page.wait_for_function(
        "id => document.querySelector(`tr[data-job-id=\"${id}\"] [data-testid=job-desc]`)?.textContent.includes('measured')",
        arg=job)
    assert "measured records" in row.inner_text()


def test_exports_carry_no_notes_and_no_chart_offers_a_cloud(dashboard, tmp_path):
    page = dashboard.page
    el = dashboard.el
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    el("noise-level").fill("10")  # the paper's method on noisy records: spikes beyond the readable range
    dashboard.run()
    notes = [a for a in chart_layout(dashboard, "force-chart-0")["annotations"] if a["name"] == "note"]
    assert notes and "beyond this range" in notes[0]["text"]
    figure = el("force-chart-0").locator("xpath=ancestor::figure")
    assert "idealised" in figure.locator("figcaption").inner_text()
    with page.expect_download() as dl:
        figure.get_by_test_id("export-svg").click()
    assert dl.value.suggested_filename == "axleload-force-v1-a1.svg"
    svg = Path(dl.value.path()).read_text()
    assert svg.startswith("<svg") and "identified" in svg and "trimmed ends" in svg  # (a key, not a note)
    assert "beyond this range" not in svg and "full range" not in svg
    assert "idealised" in svg  # the run's label is under the plot
    assert "λ =" not in svg  # the settings caption only when asked for
    figure.get_by_test_id("export-caption").check()
    with page.expect_download() as dl:
        figure.get_by_test_id("export-svg").click()
    captioned = Path(dl.value.path()).read_text()
    assert "λ =" in captioned and "paper method" in captioned and "beyond this range" not in captioned
    # PNG at 2× and 4×: the 4× image has twice the 2× one's pixels on each side.
    sizes = {}
    for testid in ("export-png", "export-png4"):
        with page.expect_download() as dl:
            figure.get_by_test_id(testid).click()
        data = Path(dl.value.path()).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        sizes[testid] = (int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big"))
    assert sizes["export-png4"][0] == 2 * sizes["export-png"][0], sizes
    # The on-screen note is still on the page: only the export leaves it out.
    assert any(a["name"] == "note" for a in chart_layout(dashboard, "force-chart-0")["annotations"])
    # Every chart drawn has its export buttons, and no toolbar has a cloud "Share", Chart Studio or the logo.
    counts = page.evaluate("""() => {
        const plots = [...document.querySelectorAll('.js-plotly-plot')];
        return {plots: plots.length,
                without: plots.filter(p => !(p.closest('figure') || p.parentElement)
                                       .querySelector('[data-testid=chart-exports]')).map(p => p.dataset.testid),
                share: document.querySelectorAll('.modebar-btn[data-title*="Share"], .modebar-btn[data-title*="Chart Studio"]').length,
                logo: document.querySelectorAll('.modebar-btn--logo').length,
                cloud: plots.filter(p => p._context.showSendToCloud || p._context.showEditInChartStudio
                                      || p._context.displaylogo).length}; }""")
    assert counts["plots"] >= 4 and counts["without"] == [] and counts["share"] == 0, counts
    assert counts["logo"] == 0 and counts["cloud"] == 0, counts
    # The toolbar's own image button (which would keep the notes) is gone too.
    el("force-chart-0").hover()
    assert page.locator("[data-testid=force-chart-0] .modebar-btn[data-title*='Download']").count() == 0
    assert page.locator("[data-testid=force-chart-0] .modebar-btn").count() > 0  # (zoom, pan … stay)


def test_idealised_and_field_realistic_runs_are_told_apart_everywhere(dashboard, client, wait_finished, realistic):
    from core import presets

    def submit(case):
        case["bridge"].update(mesh={"nx": 12, "ny": 8}, n_modes=8)
        return client.post("/api/jobs", json=case).json()["id"]

    ideal = submit(presets.preset("baseline"))
    field = submit(realistic(presets.preset("baseline")))
    for job in (ideal, field):
        assert wait_finished(client, job, timeout=120)["status"] == "successful"
    page = dashboard.page
    el = dashboard.el
    el("jobs-refresh").click()
    # The jobs list.
    for job, setting in ((ideal, "idealised"), (field, "field-realistic")):
        page.wait_for_function(
            "([id, s]) => document.querySelector(`tr[data-job-id=\"${id}\"] [data-testid=job-desc]`)"
            "?.textContent.includes(` · ${s} · `)", arg=[job, setting])
        page.locator(f"tr[data-job-id='{job}']").get_by_test_id("job-compare").check()
    # The compare legend, its table and its exports.
    page.wait_for_function("() => (document.querySelector('[data-testid=compare-chart-0]')?.data || []).length >= 3")
    names = page.evaluate("document.querySelector('[data-testid=compare-chart-0]').data.map(t => t.name)")
    assert any("idealised" in n and ideal[:8] in n for n in names), names
    assert any("field-realistic" in n and field[:8] in n for n in names), names
    labels = el("compare-label").locator("td").all_inner_texts()
    assert labels[0].startswith("idealised: the simulating model") and labels[1].startswith("field-realistic: model error")
    compare = el("compare-chart-0").locator("xpath=ancestor::figure")
    with page.expect_download() as dl:
        compare.get_by_test_id("export-svg").click()
    svg = Path(dl.value.path()).read_text()
    assert "A: idealised" in svg and "B: field-realistic" in svg
    # The results of the field-realistic run: its label in the heading, the chart titles and the export.
    page.locator(f"tr[data-job-id='{field}']").get_by_test_id("job-open").click()
    page.wait_for_function("id => document.querySelector('[data-testid=results-job]')?.textContent.includes(id)",
                           arg=field[:8])
    assert el("run-label").get_attribute("data-setting") == "field-realistic"
    caption = el("force-chart-0").locator("xpath=ancestor::figure").locator("figcaption").inner_text()
    assert "field-realistic" in caption
    assert "field-realistic" in el("station-chart").locator("xpath=ancestor::figure").inner_text()
    # The table of the paper: its row chart exports with the paper's (idealised) setting.
    el("table2-seeds").fill("1")
    el("table2-run").click()
    el("table2").wait_for(timeout=120_000)
    page.locator("[data-testid=table2-row][data-id=baseline]").first.get_by_test_id("table2-open").click()
    page.wait_for_function("() => document.querySelector('[data-testid=table2-row-chart]')?.data?.length")
    row = el("table2-row-chart")
    assert row.locator("xpath=..").get_by_test_id("chart-exports").count() == 1
    with page.expect_download() as dl:
        row.locator("xpath=..").get_by_test_id("export-png4").click()
    assert dl.value.suggested_filename.endswith("@4x.png")
