"""In a real Chromium against the real app: a tandem's total force with its 95 % band on the results
view's "group totals" toggle (from the result's ``identification.groups``), and Table 2 in the field
setting run from the paper panel (the setting's choices from the API's schema, one preset and one seed),
its table, CSV and jobs-list line. Every number is checked against the job's own result over HTTP."""
from __future__ import annotations

from .test_sweep_table2_csv import download

#: A three-axle truck whose rear axles (1.3 m apart) form a tandem.
TANDEM_TRUCK = {"kind": "truck", "axle_spacings": [3.6, 1.3], "unsprung_masses": [700, 1000, 1000],
                "suspension_stiffness": [730000, 1000000, 1000000], "suspension_damping": [10000, 15000, 15000],
                "tyre_stiffness": [1750000, 3500000, 3500000], "tyre_damping": [1000, 2000, 2000],
                "cg_from_front": 2.8, "speed": 15.0, "lateral_position": 3.0, "start_position": -1.0}


def _chart(dashboard, testid: str) -> dict | None:
    return dashboard.page.evaluate(
        """id => { const d = document.querySelector(`[data-testid="${id}"]`);
                   if (!d || !d.data) return null;
                   const by = n => d.data.find(t => t.name === n);
                   const band = by("95 % band"), ident = by("identified"), truth = by("true"), stat = by("static");
                   return {band: band ? {fill: band.fill, x: band.x, y: band.y} : null,
                           ix: ident && ident.x, iy: ident && ident.y, ty: truth && truth.y, sy: stat && stat.y,
                           legend: [...d.querySelectorAll(".legendtext")].map(e => e.textContent)}; }""",
        testid)


def test_group_totals_toggle_draws_the_tandems_total_and_band(dashboard, client, screenshots_dir):
    el = dashboard.el
    dashboard.load_preset("baseline")

    def tandem(case):
        case["bridge"]["mesh"] = {"nx": 12, "ny": 8}
        case["bridge"]["n_modes"] = 8
        case["vehicles"] = [dict(TANDEM_TRUCK)]
        case["identification"].update(method="crossing", stations=["S1", "S2", "S4", "S5"])
        case["identification"]["noise"]["level"] = 0.02

    dashboard.edit_json(tandem)
    job = dashboard.run()
    result = client.get(f"/api/jobs/{job}/result").json()
    (group,) = result["identification"]["groups"]
    assert group["vehicle"] == 0 and group["axles"] == [1, 2] and group["band"] is not None
    # Off by default: the section and its toggle are there, no chart drawn.
    assert el("group-section").is_visible() and not el("group-totals").is_checked()
    assert not el("group-charts").is_visible() and _chart(dashboard, "group-chart-0") is None
    el("group-totals").check()
    el("group-charts").wait_for(state="visible")
    dashboard.page.wait_for_function(
        "() => document.querySelector('[data-testid=group-chart-0]').data?.length > 0")
    chart = _chart(dashboard, "group-chart-0")
    assert chart["band"] is not None and chart["band"]["fill"] == "toself" and "95 % band" in chart["legend"]
    on = [i for i, v in enumerate(group["band"]["low"]) if v is not None]
    assert on and len(chart["band"]["x"]) == 2 * len(on)
    # The outline is the group's high edge forwards and low edge backwards (kN), around its identified total.
    high, low = chart["band"]["y"][: len(on)], chart["band"]["y"][len(on):][::-1]
    assert high == [group["band"]["high"][i] / 1000 for i in on]
    assert low == [group["band"]["low"][i] / 1000 for i in on]
    total = [v / 1000 if v is not None else None for v in group["identified_force"]]
    assert chart["iy"] == total
    assert all(lo < total[i] < hi for i, lo, hi in zip(on, low, high))
    assert chart["ty"] == [v / 1000 for v in group["true_force"]]
    # Plotted against the first axle of the group's positions; the static line is the two axles' static loads.
    axles = {a["axle"]: a for a in result["axles"]}
    assert chart["ix"] == axles[1]["position_x"]
    assert chart["sy"][0] * 1000 == axles[1]["static_load"] + axles[2]["static_load"]
    caption = el("group-chart-0").locator("xpath=ancestor::figure").locator("figcaption").inner_text()
    assert "tandem, axles 2 + 3" in caption and f"dynamic skill {group['dynamic_skill']:.2f}" in caption
    el("group-section").screenshot(path=str(screenshots_dir / "group-totals.png"))
    # The time axis redraws the group's chart too; the toggle hides it again.
    el("force-axis-time").check()
    dashboard.page.wait_for_function(
        "t => document.querySelector('[data-testid=group-chart-0]').data?.[0]?.x?.[0] !== t",
        arg=chart["band"]["x"][0])
    assert _chart(dashboard, "group-chart-0")["ix"] == result["time"]
    el("force-axis-position").check()
    el("group-totals").uncheck()
    assert not el("group-charts").is_visible()


def test_a_single_axle_vehicle_result_has_no_group_section(dashboard, client):
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    job = dashboard.run()
    assert client.get(f"/api/jobs/{job}/result").json()["identification"]["groups"] == []
    assert dashboard.el("results-job").is_visible() and dashboard.page.get_by_test_id("group-section").count() == 0


def test_table2_in_the_field_setting_from_the_paper_panel(dashboard, client, screenshots_dir):
    el = dashboard.el
    page = dashboard.page
    choices = el("table2-setting").locator("option").evaluate_all("os => os.map(o => o.value)")
    assert choices == ["paper", "field"] and el("table2-setting").input_value() == "paper"
    assert not el("table2-presets").is_visible()
    el("table2-setting").select_option("field")
    assert el("table2-presets").is_visible() and "partly fixed supports" in el("table2-hint").inner_text()
    presets = el("table2-presets").locator("option").evaluate_all("os => os.map(o => o.value)")
    assert presets[0] == "" and "baseline" in presets and "wim" not in presets
    el("table2-presets").select_option("baseline")
    el("table2-seeds").fill("1")
    el("table2-run").click()
    el("table2-field").wait_for(timeout=240_000)
    job = el("table2-progress").get_attribute("data-job-id")
    assert client.get(f"/api/jobs/{job}/case").json() == {"seeds": [6], "setting": "field", "presets": ["baseline"]}
    table = client.get(f"/api/jobs/{job}/result").json()
    (row,) = table["rows"]
    shown = el("table2-field").get_by_test_id("table2-field-row")
    assert shown.count() == 1 and shown.get_attribute("data-id") == "baseline"
    for key in ("before_crossing", "scale_crossing", "shape_crossing", "shape_paper"):
        assert shown.get_by_test_id(f"field-{key}").inner_text() == f"{row[f'{key}_percent']:.2f}"
    assert el("table2-setting-label").get_attribute("data-setting") == "field"
    assert "seeds 6" in el("table2-setting-label").inner_text()
    el("paper-panel").screenshot(path=str(screenshots_dir / "table2-field.png"))
    name, lines = download(page, el("table2-csv"))
    assert name == f"axleload-table2-field-{job[:8]}.csv" and len(lines) == 1
    assert float(lines[0]["shape_crossing_percent"]) == row["shape_crossing_percent"]
    assert float(lines[0]["before_crossing_percent_per_seed"]) == row["before_crossing_percent_per_seed"][0]
    el("jobs-refresh").click()
    desc = page.locator(f"tr[data-job-id='{job}']").get_by_test_id("job-desc")
    page.wait_for_function("el => el.textContent.includes('field-realistic')", arg=desc.element_handle())
    assert desc.inner_text() == "table2 · 1 seed(s) · field-realistic (realistic setting 2): baseline"
