"""The accuracy study truck by truck, in a real Chromium against the real app: the sortable table of the
trucks (the job's own numbers), its CSV built in the page, the plots of error against speed, gross weight
and configuration, the COST 323 terms explained, the setting labelled, and a new study's progress in
place of the old tables."""
from __future__ import annotations

import csv
import io
from pathlib import Path

from .test_field import to_realistic


def cell(row, key: str, method: str | None = None) -> str:
    sel = f"td[data-key={key}]" + (f"[data-method={method}]" if method else "")
    return row.locator(sel).inner_text()


def test_study_trucks_table_csv_plots_and_terms(dashboard, client, realistic):
    page = dashboard.page
    el = dashboard.el
    to_realistic(dashboard, realistic)
    el("study-trucks").fill("3")
    el("study-seed").fill("4")
    el("study-run").click()
    el("study-trucks-table").wait_for(timeout=120_000)
    job = el("study-progress").get_attribute("data-job-id")
    acc = client.get(f"/api/jobs/{job}/result").json()
    trucks = acc["trucks"]
    # The setting is labelled, and the COST 323 terms are explained.
    assert el("study-label").get_attribute("data-setting") == "field-realistic"
    terms = el("study-terms")
    terms.locator("summary").click()
    text = terms.inner_text()
    assert "π0" in text and "δ_min" in text and "R2, environment I" in text and "traffic flow" in text
    # One row per truck, with the job's own numbers.
    rows = page.get_by_test_id("study-truck")
    assert rows.count() == 3
    for i, r in enumerate(trucks):
        row = page.locator(f"[data-testid=study-truck][data-truck='{i + 1}']")
        t = r["truck"]
        assert cell(row, "configuration") == t["configuration"]
        assert float(cell(row, "speed_m_s")) == round(t["speed_m_s"], 2)
        assert cell(row, "lane") == str(t["lane"])
        assert float(cell(row, "lateral_position_m")) == round(t["lateral_position_m"], 2)
        assert float(cell(row, "gross_weight_kn")) == round(t["gross_weight_n"] / 1000, 1)
        for m in ("best", "moses"):
            assert float(cell(row, f"{m}_gross_error_percent", m)) == round(r[m]["gross_percent"], 2)
            ident_kn = t["gross_weight_n"] * (1 + r[m]["gross_percent"] / 100) / 1000
            assert float(cell(row, f"{m}_gross_kn", m)) == round(ident_kn, 1)
    # Sorting by speed, both ways.
    speeds = sorted(r["truck"]["speed_m_s"] for r in trucks)
    el("truck-sort-speed_m_s").click()
    shown = [float(v) for v in rows.locator("td[data-key=speed_m_s]").all_inner_texts()]
    assert shown == [round(v, 2) for v in speeds]
    assert page.locator("th[data-key=speed_m_s]").get_attribute("aria-sort") == "ascending"
    el("truck-sort-speed_m_s").click()
    shown = [float(v) for v in rows.locator("td[data-key=speed_m_s]").all_inner_texts()]
    assert shown == [round(v, 2) for v in reversed(speeds)]
    # The CSV: made in the page from the result, full precision, each truck once.
    before = len(dashboard.requests)
    with page.expect_download() as dl:
        el("study-trucks-csv").click()
    assert dl.value.suggested_filename == f"axleload-study-{job[:8]}-trucks.csv"
    assert len(dashboard.requests) == before  # nothing was fetched for it
    table = list(csv.DictReader(io.StringIO(Path(dl.value.path()).read_text())))
    assert len(table) == 3
    method = acc["setting"]["method"]
    for line, r in zip(table, trucks):
        assert float(line["speed_m_s"]) == r["truck"]["speed_m_s"]
        assert float(line[f"{method}_gross_error_percent"]) == r["best"]["gross_percent"]
        assert float(line["moses_gross_error_percent"]) == r["moses"]["gross_percent"]
        assert [float(v) for v in line["moses_axle_error_percent"].split(";")] == r["moses"]["axle_percent"]
        assert line["configuration"] == r["truck"]["configuration"]
    # The plot: both methods, one point per truck; against configuration it is categorical.
    traces = dashboard.traces("truck-plot")
    assert [t["x"] for t in traces] == [3, 3] and "Moses (B-WIM)" in {t["name"] for t in traces}
    el("truck-plot-x").select_option("configuration")
    page.wait_for_function("() => document.querySelector('[data-testid=truck-plot]').layout.xaxis.type === 'category'")
    el("truck-plot-x").select_option("gross_weight_kn")
    ys = page.evaluate("document.querySelector('[data-testid=truck-plot]').data[1].y")
    assert ys == [r["moses"]["gross_percent"] for r in trucks]
    # The jobs list says which setting the study ran.
    page.wait_for_function(
        "id => document.querySelector(`tr[data-job-id=\"${id}\"] [data-testid=job-desc]`)?.textContent"
        ".includes(\"the form's case, field-realistic\")", arg=job)
    # A new study: its progress replaces the old tables until it ends.
    el("study-trucks").fill("2")
    el("study-run").click()
    el("study-pending").wait_for()
    assert el("study-table").count() == 0 and el("study-trucks-table").count() == 0
    page.wait_for_function("() => document.querySelectorAll('[data-testid=study-truck]').length === 2", timeout=120_000)
