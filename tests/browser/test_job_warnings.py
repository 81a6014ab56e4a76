"""A job's layout warning in the dashboard once it has run, in a real Chromium against the real app:
under its row of the jobs list and in the run's status line, after its message has become "done"."""
from __future__ import annotations

from .test_layout_before_run import ONE_LINE, _accelerometers


def test_a_finished_jobs_layout_warning_stays_in_the_jobs_list(dashboard, client):
    dashboard.load_preset("baseline")
    dashboard.shrink_bridge()
    dashboard.edit_json(_accelerometers(ONE_LINE))
    job = dashboard.run()
    assert client.get(f"/api/jobs/{job}").json()["warnings"]  # (the API's record, for the page's rows)
    row = dashboard.page.locator(f"tr[data-job-id='{job}']")
    row.wait_for()
    dashboard.page.wait_for_function(
        "id => document.querySelector(`tr[data-job-id=\"${id}\"]`)?.dataset.status === 'successful'", arg=job)
    warning = row.get_by_test_id("job-warnings")
    assert warning.count() == 1
    text = warning.inner_text()
    assert text.startswith("Warning: ") and "cannot tell mode 1" in text and "torsion" in text, text
    assert "cannot tell mode 1" in dashboard.el("run-status").inner_text()
    dashboard.check_clean()
