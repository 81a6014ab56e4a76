"""The form's "Before you run" check of the sensor layout, in a real Chromium against the real app: the
one-line accelerometer layout warned (the modes it cannot tell apart, where to move an accelerometer)
before anything runs, the warning gone once the suggestion is followed, accelerometers on a support
line refused naming their field."""
from __future__ import annotations

ONE_LINE = ((3.2, 6.0), (6.0, 6.0), (8.8, 6.0))


def _accelerometers(points):
    def edit(case):
        case["stations"] = [s for s in case["stations"] if not s["name"].startswith("A")]
        case["stations"] += [{"name": f"A{i + 1}", "x": x, "y": y} for i, (x, y) in enumerate(points)]
        case["identification"].update(inertia="sensors", accelerometers=["A1", "A2", "A3"])
    return edit


def _checks_text(dashboard, needle: str) -> str:
    dashboard.page.wait_for_function(
        "t => { const b = document.querySelector('[data-testid=case-checks]');"
        " return !b.hidden && b.textContent.includes(t); }", arg=needle)
    return dashboard.el("case-checks").inner_text()


def test_before_you_run_warns_of_a_one_line_accelerometer_layout(dashboard, screenshots_dir):
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    n = len(dashboard.case_json()["stations"])
    dashboard.edit_json(_accelerometers(ONE_LINE))
    text = _checks_text(dashboard, "cannot tell mode 1")
    assert "the server would run this case, but warns" in text
    assert "torsion" in text and "A2 moved to x = 6 m, y = 0.5 m" in text  # where to put it
    assert dashboard.el("case-checks").get_by_test_id("check-warning").count() == 1
    dashboard.el("case-checks").screenshot(path=str(screenshots_dir / "layout-warning.png"))
    # Following the suggestion in the form's station table clears the warning.
    dashboard.el(f"station-{n + 1}-y").fill("0.5")
    dashboard.page.wait_for_function("() => document.querySelector('[data-testid=case-checks]').hidden")
    # Accelerometers where the deck does not move: refused before the run, naming the field.
    dashboard.edit_json(_accelerometers(((0.0, 2.0), (0.0, 4.0), (0.0, 6.0))))
    text = _checks_text(dashboard, "see none")
    assert "the server would refuse this case" in text and "identification.accelerometers" in text
    assert dashboard.job_posts() == 0  # nothing was run
