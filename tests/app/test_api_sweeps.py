"""Sweeps over HTTP: a grid of cases on a process pool and on a Dask cluster, with the same numbers."""
from __future__ import annotations

import csv
import io

import numpy as np

SPEEDS = [5, 10, 15, 20]


def _run_sweep(client, sweep, wait_job) -> tuple[dict, dict]:
    resp = client.post("/api/sweeps", json=sweep)
    assert resp.status_code == 201, resp.text
    job = resp.json()
    assert job["kind"] == "sweep" and resp.headers["location"] == f"/api/jobs/{job['id']}"
    history = []
    done = wait_job(client, job["id"], history=history, timeout=120)
    assert done["status"] == "successful", done
    progress = [j["progress"] for j in history]
    assert progress == sorted(progress)
    assert done["summary"] == {"n_cases": len(SPEEDS), "failed": 0}
    assert done["message"] == f"{len(SPEEDS)}/{len(SPEEDS)} cases successful"
    assert "csv" not in done["links"]
    table = client.get(done["links"]["result"]).json()
    assert table["schema"] == "axleload.sweep/1" and table["parameters"] == ["vehicles.0.speed"]
    assert table["n_cases"] == len(table["rows"]) == len(SPEEDS)
    for i, (row, speed) in enumerate(zip(table["rows"], SPEEDS)):
        assert row["index"] == i and row["values"] == {"vehicles.0.speed": speed}
        assert row["status"] == "successful" and row["result"] == f"/api/jobs/{job['id']}/cases/{i}"
        assert 0 < row["axles"][0]["error_percent"] < 10
    # Slower crossings take more steps.
    n_steps = [row["n_steps"] for row in table["rows"]]
    assert n_steps == sorted(n_steps, reverse=True)
    assert client.get(f"/api/jobs/{job['id']}/result", params={"format": "csv"}).status_code == 422
    assert client.get(f"/api/jobs/{job['id']}/cases/{len(SPEEDS)}").status_code == 404
    return done, table


def _without_links(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k != "result"} for row in rows]


def test_sweep_on_process_pool_and_dask_cluster_agree(api, small_case, wait_job, dask_cluster, tmp_path):
    sweep = {"base": small_case(), "grid": {"vehicles.0.speed": SPEEDS}}

    with api(data_dir=tmp_path / "process", executor="process", max_workers=2) as client:
        done_p, table_p = _run_sweep(client, sweep, wait_job)
        case_p = client.get(f"/api/jobs/{done_p['id']}/cases/2").json()
        npz = client.get(f"/api/jobs/{done_p['id']}/cases/2", params={"format": "npz"})
        with np.load(io.BytesIO(npz.content)) as data:
            arrays_p = {k: data[k] for k in data.files}
        rows = list(csv.reader(io.StringIO(client.get(f"/api/jobs/{done_p['id']}/cases/2?format=csv").text)))
        assert len(rows) - 1 == len(case_p["time"]) == table_p["rows"][2]["n_steps"]

    with api(data_dir=tmp_path / "dask", dask_address=dask_cluster.scheduler_address) as client:
        assert client.get("/api/health").json()["executor"] == "dask"
        done_d, table_d = _run_sweep(client, sweep, wait_job)
        case_d = client.get(f"/api/jobs/{done_d['id']}/cases/2").json()
        npz = client.get(f"/api/jobs/{done_d['id']}/cases/2", params={"format": "npz"})
        with np.load(io.BytesIO(npz.content)) as data:
            arrays_d = {k: data[k] for k in data.files}

        # A single job on the cluster too: its worker reports to the same SQLite file.
        resp = client.post("/api/jobs", json=small_case())
        assert resp.status_code == 201
        single = wait_job(client, resp.json()["id"], timeout=60)
        assert single["status"] == "successful"
        assert single["summary"]["axles"] == table_d["rows"][1]["axles"]  # the 10 m/s case

    # Identical numbers, exactly: per-case summaries, errors, and one case's full result.
    assert _without_links(table_p["rows"]) == _without_links(table_d["rows"])
    assert ([r["axles"][0]["error_percent"] for r in table_p["rows"]]
            == [r["axles"][0]["error_percent"] for r in table_d["rows"]])
    assert case_p == case_d
    assert case_p["schema"] == "axleload.result/1" and case_p["axles"][0]["identified_force"]
    assert set(arrays_p) == set(arrays_d)
    for name in arrays_p:
        np.testing.assert_array_equal(arrays_p[name], arrays_d[name], err_msg=name)


def test_sweep_keeps_failed_cases_in_its_table(api, small_case, wait_job):
    """One case fails in the engine (RK4's sub-steps over the work limit, which the costing before the run cannot
    count: 12 per step with 8 modes at 0.05 s): its row says why, the other rows are results."""
    base = small_case()
    base["identification"] = None
    base["solver"]["time_step"] = 0.05
    with api(max_solver_work=2000) as client:
        resp = client.post("/api/sweeps", json={"base": base, "grid": {"bridge.n_modes": [2, 8]},
                                                "seeds": [1, 2]})
        assert resp.status_code == 201, resp.text
        done = wait_job(client, resp.json()["id"])
        # Not successful: two cases failed. The table is kept all the same, and says why.
        assert done["status"] == "failed" and done["summary"] == {"n_cases": 4, "failed": 2}
        assert done["message"] == "2/4 cases successful"
        assert done["error"].startswith("2 of 4 cases failed") and "solver.time_step" in done["error"]
        assert done["links"]["result"] == f"/api/jobs/{done['id']}/result"
        table = client.get(f"/api/jobs/{done['id']}/result").json()
        assert table["parameters"] == ["bridge.n_modes", "seed"]
        assert [(r["values"]["bridge.n_modes"], r["values"]["seed"], r["status"]) for r in table["rows"]] == [
            (2, 1, "successful"), (2, 2, "successful"), (8, 1, "failed"), (8, 2, "failed")]
        for row in table["rows"][2:]:
            assert "solver.time_step" in row["error"] and "result" not in row
            assert client.get(f"/api/jobs/{done['id']}/cases/{row['index']}").status_code == 404
        # The two seeds are two different roads.
        a, b = (client.get(f"/api/jobs/{done['id']}/cases/{i}").json() for i in (0, 1))
        assert a["axles"][0]["true_force"] != b["axles"][0]["true_force"]
