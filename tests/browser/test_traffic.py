"""The dashboard's traffic panel in a real Chromium against the real app: a short stream simulated from
the page over the wim preset, weighed, its timeline (the job's downsampled envelope, events and vehicles
marked), the vehicle table (every truck and car of the truth, sortable, filtered, overloads highlighted
by the page's limits), a truck's forces and intervals, and the report's histograms, each checked
against the jobs' own results over HTTP."""
from __future__ import annotations

from urllib.parse import urlparse

#: 25 s of the wim preset's traffic, seed 1: three trucks (two of them on the span together) and six cars.
DURATION, SEED = "25", "1"


def posts(dashboard, path: str) -> int:
    return sum(1 for method, url in dashboard.requests if method == "POST" and urlparse(url).path == path)


def rows(page, selector: str = "") -> list[dict]:
    return page.eval_on_selector_all(f"[data-testid=traffic-row]{selector}", """trs => trs.map(tr => ({
        index: tr.dataset.index, kind: tr.dataset.kind, lane: tr.dataset.lane, overload: tr.dataset.overload,
        gross: tr.querySelector('[data-col=gross]').textContent}))""")


def test_a_stream_simulated_and_weighed_in_the_panel(dashboard, client, screenshots_dir):
    page = dashboard.page
    el = dashboard.el
    page.wait_for_function("() => document.querySelector('[data-testid=traffic-case]').value.includes('lanes')")
    el("traffic-duration").fill(DURATION)
    el("traffic-seed").fill(SEED)
    el("traffic-simulate").click()
    page.wait_for_function("() => document.querySelector('[data-testid=traffic-stream]').dataset.jobId",
                           timeout=120_000)
    stream = el("traffic-stream").get_attribute("data-job-id")
    truth = client.get(f"/api/streams/{stream}/truth").json()
    n_trucks = sum(1 for v in truth["vehicles"] if v["kind"] == "truck")
    assert n_trucks == 3 and f"{n_trucks} trucks" in el("traffic-stream").inner_text()

    el("traffic-weigh").click()
    el("traffic-table").wait_for(timeout=180_000)
    assert posts(dashboard, "/api/streams") == 1 and posts(dashboard, "/api/wim") == 1
    job = el("traffic-progress").get_attribute("data-job-id")
    doc = client.get(f"/api/jobs/{job}/result").json()
    assert client.get(f"/api/jobs/{job}/case").json()["stream"] == stream

    # The table: every truck weighed, every car counted, as the job says.
    shown = rows(page)
    assert sum(r["kind"] == "truck" for r in shown) == len(doc["vehicles"]) == n_trucks
    assert sum(r["kind"] == "car" for r in shown) == doc["cars"] == truth["cars"]
    assert el("traffic-trucks").inner_text() == str(n_trucks)
    el("traffic-filter-kind").select_option("truck")
    assert [r["kind"] for r in rows(page)] == ["truck"] * n_trucks
    el("traffic-filter-lane").select_option("1")
    assert {r["lane"] for r in rows(page)} == {"1"}
    assert len(rows(page)) == sum(1 for v in doc["vehicles"] if v["lane"] == 1)
    el("traffic-filter-lane").select_option("")
    el("traffic-sort-gross").click()
    grosses = [float(r["gross"]) for r in rows(page)]
    assert grosses == sorted(grosses) and len(grosses) == n_trucks
    el("traffic-sort-gross").click()
    assert [float(r["gross"]) for r in rows(page)] == sorted(grosses, reverse=True)

    # Overloads by the page's limits (no truck of this stream is over 400 kN; all are over 50 kN).
    assert not rows(page, "[data-overload=true]")
    el("traffic-gross-limit").fill("50")
    el("traffic-gross-limit").dispatch_event("change")
    assert len(rows(page, "[data-overload=true]")) == n_trucks
    assert el("traffic-overloads").inner_text() == str(n_trucks)
    el("traffic-gross-limit").fill("400")
    el("traffic-gross-limit").dispatch_event("change")

    # The timeline: the job's envelope of every strain channel, the events, a mark per truck and car.
    timeline = client.get(f"/api/wim/{job}/timeline").json()
    traces = dashboard.traces("traffic-timeline")
    names = [t["name"] for t in traces]
    assert set(timeline["channels"]) <= set(names) and {"events", "trucks (weighed)", "cars (counted)"} <= set(names)
    assert all(t["x"] == 2 * len(timeline["t"]) <= 3000 for t in traces if t["name"] in timeline["channels"])
    assert next(t for t in traces if t["name"] == "trucks (weighed)")["x"] == n_trucks
    assert next(t for t in traces if t["name"] == "cars (counted)")["x"] == truth["cars"]
    # Plotly's toolbar as every chart of the page has it: no logo, no lasso.
    assert page.locator("[data-testid=traffic-timeline] .modebar-btn--logo").count() == 0
    assert page.locator("[data-testid=traffic-timeline] [data-val=lasso]").count() == 0

    # A click on a truck: its forces, weights with intervals, residual.
    el("traffic-filter-kind").select_option("truck")
    first = rows(page)[0]
    page.locator("[data-testid=traffic-row][data-kind=truck]").first.click()
    el("traffic-force-chart").locator(".main-svg").first.wait_for()
    vehicle = doc["vehicles"][int(first["index"])]
    forces = client.get(f"/api/wim/{job}/vehicles/{first['index']}/forces").json()
    axle_traces = [t for t in dashboard.traces("traffic-force-chart") if t["name"] in
                   {f"axle {a + 1}" for a in range(len(vehicle["axle_loads_n"]))}]
    assert len(axle_traces) == len(vehicle["axle_loads_n"]) and axle_traces[0]["x"] == len(forces["time_s"])
    assert page.locator("[data-testid=traffic-axle-row]").count() == len(vehicle["axle_loads_n"])
    gross = el("traffic-gross-row").inner_text()
    lo, hi = vehicle["gross_weight_interval_n"]
    assert f"{vehicle['gross_weight_n'] / 1000:.1f}" in gross and f"{lo / 1000:.1f} – {hi / 1000:.1f}" in gross
    assert f"{vehicle['residual_percent']:.2f} %" in el("traffic-residual").inner_text()
    assert page.locator("[data-testid=traffic-row].selected").count() == 1

    # The report's histograms: one bar trace each, every truck (or axle) counted in the bins.
    for key, count in (("gross", n_trucks), ("speed", n_trucks),
                       ("axle", sum(len(v["axle_loads_n"]) for v in doc["vehicles"]))):
        bars = page.eval_on_selector(f"[data-testid=traffic-hist-{key}]", "d => d.data[0].y.reduce((a, b) => a + b, 0)")
        outside = int(el(f"traffic-hist-{key}").get_attribute("data-outside"))
        assert bars + outside == count
    el("traffic-panel").screenshot(path=str(screenshots_dir / "traffic.png"))


def test_the_panel_says_why_a_stream_is_refused(dashboard):
    dashboard.page.wait_for_function("() => document.querySelector('[data-testid=traffic-case]').value !== ''")
    dashboard.allowed_console.append("422")
    dashboard.el("traffic-duration").fill("3600")  # over the service's budget of record values
    dashboard.el("traffic-simulate").click()
    dashboard.page.wait_for_function("() => !document.querySelector('[data-testid=traffic-error]').hidden")
    text = dashboard.el("traffic-error").inner_text()
    assert "duration" in text and "AXLELOAD_MAX_RESULT_VALUES" in text
    assert not dashboard.el("traffic-simulate").is_disabled()
