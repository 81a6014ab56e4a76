"""A time budget per plot (/api/bridges/*): a large plot is stopped so that the next one runs (issue 20, scope 6)."""
from __future__ import annotations

import copy
import threading
import time


def _influence(bridge: dict, grid: dict | None = None) -> dict:
    return {"bridge": bridge, "station": {"name": "S1", "x": 3.2, "y": 2.0}, "method": "modal",
            "grid": grid or {"nx": 25, "ny": 17}}


def test_a_large_plot_is_stopped_at_its_budget_and_the_next_users_plot_runs(api, small_case):
    small = small_case()["bridge"]
    big = copy.deepcopy(small)
    big.update(mesh={"nx": 357, "ny": 400}, n_modes=2)  # in budget, over a minute of one core (issue 20)
    with api(executor="process", max_workers=1, plot_time_s=3.0) as client:
        warm = client.post("/api/bridges/influence", json=_influence(small))  # (the plot worker started)
        assert warm.status_code == 200, warm.text
        got = {}

        def large():
            t0 = time.monotonic()
            got["big"] = client.post("/api/bridges/influence", json=_influence(big))
            got["big_s"] = time.monotonic() - t0

        thread = threading.Thread(target=large)
        thread.start()
        time.sleep(1.0)  # the large plot holds the only plot worker
        t0 = time.monotonic()
        other = client.post("/api/bridges/modes", json={"bridge": {**small, "n_modes": 6}, "grid": {"nx": 9, "ny": 5}})
        waited = time.monotonic() - t0
        thread.join(60)
        print(f"large plot answered in {got['big_s']:.1f} s ({got['big'].status_code}); "
              f"the small one, sent 1 s later, in {waited:.1f} s")
        assert got["big"].status_code == 503, got["big"].text
        assert "AXLELOAD_PLOT_TIME_S" in got["big"].json()["detail"]
        assert got["big_s"] < 3.0 + 6.0  # stopped at its budget (not the minute it would take)
        assert other.status_code == 200, other.text
        assert waited < 3.0 + 15.0  # served once the large plot was stopped (a new worker started)
        # And the plot worker still serves plots afterwards.
        again = client.post("/api/bridges/influence", json=_influence(small, {"nx": 9, "ny": 5}))
        assert again.status_code == 200, again.text
