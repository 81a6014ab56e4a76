"""The force chart draws the identified force's 95 % band (a shaded area, legend "95 % band") from the
result's ``band``, the error table shows the dynamic skill, and an exported figure keeps the band."""
from __future__ import annotations

from pathlib import Path


def _band(dashboard, testid: str) -> dict:
    return dashboard.page.evaluate(
        """id => { const d = document.querySelector(`[data-testid="${id}"]`);
                   const t = d.data.find(t => t.name === "95 % band");
                   const ident = d.data.find(t => t.name === "identified");
                   return t ? {fill: t.fill, showlegend: t.showlegend, x: t.x, y: t.y, ix: ident.x, iy: ident.y,
                               legend: [...d.querySelectorAll(".legendtext")].map(e => e.textContent),
                               filled: [...d.querySelectorAll(".scatterlayer .js-fill")]
                                 .filter(p => (p.getAttribute("d") || "").length > 10).length} : null; }""",
        testid)


def test_force_chart_draws_the_band_and_the_export_keeps_it(dashboard, client, tmp_path):
    el = dashboard.el
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    el("noise-level").fill("5")
    job = dashboard.run()
    result = client.get(f"/api/jobs/{job}/result").json()
    axle = result["axles"][0]
    band = _band(dashboard, "force-chart-0")
    assert band is not None and band["fill"] == "toself"
    assert "95 % band" in band["legend"] and band["filled"] >= 1  # drawn as a shaded area, with its legend entry
    on = [i for i, v in enumerate(axle["band"]["low"]) if v is not None]
    assert len(band["x"]) == 2 * len(on)
    # The outline is the result's high edge forwards and low edge backwards, in kN, around the identified force.
    assert band["y"][0] == axle["band"]["high"][on[0]] / 1000 and band["y"][-1] == axle["band"]["low"][on[0]] / 1000
    ident = {x: y for x, y in zip(band["ix"], band["iy"]) if y is not None}
    upper = band["y"][: len(on)]
    lower = band["y"][len(on):][::-1]
    for x, hi, lo in zip(band["x"][: len(on)], upper, lower):
        assert lo < ident[x] < hi
    # The error table's dynamic skill is the result's.
    skill = el("error-row-0").get_by_test_id("dynamic-skill").inner_text()
    assert skill == f"{axle['dynamic_skill']:.2f}"
    # The time axis draws it too.
    el("force-axis-time").check()
    assert _band(dashboard, "force-chart-0") is not None
    el("force-axis-position").check()
    # An exported figure keeps the band (its legend entry and its filled outline).
    figure = el("force-chart-0").locator("xpath=ancestor::figure")
    with dashboard.page.expect_download() as dl:
        figure.get_by_test_id("export-svg").click()
    svg = Path(dl.value.path()).read_text()
    assert "95 % band" in svg and "js-fill" in svg
