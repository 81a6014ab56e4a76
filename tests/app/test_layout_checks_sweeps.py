"""Checks before a run for sweeps and calibrations (app/jobs/layout.py), and a job's layout warnings kept
once it runs: a sweep case whose accelerometers cannot work refused at its grid entry (or at the base
when every case is), a sweep's warnings naming its cases, a calibration warned (its own fit does not
use the accelerometers), the warnings still on the job (and in the listing) after it has run."""
import json

from app.jobs.layout import CALIBRATION_ACCELEROMETERS, WARNED

from .test_layout_checks_api import ON_SUPPORT, ONE_LINE, _accelerometers, _refusal

GOOD = ((3.2, 2.0), (6.0, 2.0), (3.2, 4.0))


def _two_layouts(small_case, second) -> dict:
    """A base with two sets of accelerometers, A1-A3 on one line (y = 6 m) and B1-B3 at ``second``."""
    case = _accelerometers(small_case(), ONE_LINE)
    case["stations"] += [{"name": f"B{i + 1}", "x": x, "y": y} for i, (x, y) in enumerate(second)]
    return case


def test_a_sweep_case_whose_accelerometers_cannot_work_is_refused_at_its_grid_entry(api, small_case):
    sweep = {"base": _two_layouts(small_case, ON_SUPPORT),
             "grid": {"identification.accelerometers": [["A1", "A2", "A3"], ["B1", "B2", "B3"]]}}
    with api() as client:
        msg = _refusal(client.post("/api/sweeps", json=sweep), ["grid", "identification.accelerometers"])
        assert msg.startswith("case 1 (identification.accelerometers=['B1', 'B2', 'B3']) cannot run: "
                              "identification.accelerometers: "), msg
        assert "see none of the 3 lowest modes" in msg
        assert client.get("/api/jobs").json()["total"] == 0  # nothing stored, nothing run


def test_a_sweep_whose_base_layout_cannot_work_is_refused_at_the_base(api, small_case):
    sweep = {"base": _accelerometers(small_case(), ON_SUPPORT), "grid": {"vehicles.0.speed": [10.0, 15.0]},
             "seeds": [1, 2]}
    with api() as client:
        msg = _refusal(client.post("/api/sweeps", json=sweep), ["base", "identification", "accelerometers"])
        assert "see none of the 3 lowest modes" in msg
        assert client.get("/api/jobs").json()["total"] == 0


def test_a_sweeps_layout_warnings_name_their_cases_and_stay_with_the_job(api, small_case, wait_job):
    sweep = {"base": _two_layouts(small_case, GOOD),
             "grid": {"identification.accelerometers": [["A1", "A2", "A3"], ["B1", "B2", "B3"]]}, "seeds": [1, 2]}
    with api() as client:
        resp = client.post("/api/sweeps", json=sweep)
        assert resp.status_code == 201, resp.text
        job = resp.json()
        # cases 0 and 1 are the one-line layout (seeds 1 and 2: checked once), 2 and 3 the good one
        assert len(job["warnings"]) >= 1 and all(w.startswith("cases 0, 1: ") for w in job["warnings"]), job
        assert any("cannot tell mode 1" in w and "torsion" in w for w in job["warnings"])
        assert job["message"].startswith(WARNED)
        done = wait_job(client, job["id"], timeout=120)
        assert done["status"] == "successful" and done["message"] == "4/4 cases successful", done
        assert done["warnings"] == job["warnings"]
        listed = client.get("/api/jobs").json()["items"][0]
        assert listed["id"] == job["id"] and listed["warnings"] == job["warnings"]


def test_a_jobs_layout_warning_is_kept_once_it_has_run(api, small_case, wait_job):
    with api() as client:
        job = client.post("/api/jobs", json=_accelerometers(small_case(), ONE_LINE)).json()
        assert any("cannot tell mode 1" in w for w in job["warnings"]), job
        done = wait_job(client, job["id"])
        assert done["status"] == "successful" and not done["message"].startswith(WARNED), done
        assert done["warnings"] == job["warnings"]
        assert client.get(f"/api/jobs/{job['id']}").json()["warnings"] == job["warnings"]
        plain = client.post("/api/jobs", json=_accelerometers(small_case(), GOOD)).json()
        assert plain["warnings"] == [] and wait_job(client, plain["id"])["warnings"] == []


def test_calibrations_check_the_layout_before_queueing(api, small_case, wait_job):
    """The calibration's fit is static (no accelerometers): a layout an identification would refuse is a
    warning saying so, and the calibration runs."""
    with api() as client:
        resp = client.post("/api/calibrations", json=_accelerometers(small_case(), ON_SUPPORT))
        assert resp.status_code == 201, resp.text
        job = resp.json()
        assert len(job["warnings"]) == 1 and job["warnings"][0].startswith(CALIBRATION_ACCELEROMETERS), job
        assert "see none of the 3 lowest modes" in job["warnings"][0]
        done = wait_job(client, job["id"], timeout=120)
        assert done["status"] == "successful", done
        assert done["warnings"] == job["warnings"]
        warned = client.post("/api/calibrations", json=_accelerometers(small_case(), ONE_LINE)).json()
        assert any("cannot tell mode 1" in w for w in warned["warnings"]), warned
        wait_job(client, warned["id"], timeout=120)


def test_a_sweep_checks_each_distinct_layout_once(api, small_case, monkeypatch):
    """Speeds and seeds do not change what the accelerometers' fit sees: 6 cases, 1 check; with detector
    kinematics (checked against each vehicle's run) every speed is checked."""
    from app.jobs import layout

    checked = []
    real = layout.layouts_task

    def counting(cases, *args, **kwargs):
        checked.append(len(cases))
        return real(cases, *args, **kwargs)

    monkeypatch.setattr(layout, "layouts_task", counting)
    sweep = {"base": _accelerometers(small_case(), ONE_LINE), "grid": {"vehicles.0.speed": [10.0, 12.0, 15.0]},
             "seeds": [1, 2]}
    with api() as client:
        resp = client.post("/api/sweeps", json=sweep)
        assert resp.status_code == 201, resp.text
        assert checked == [1] and resp.json()["warnings"][0].startswith("cases 0, 1, 2, 3, 4, 5: ")
        sweep["base"]["identification"]["kinematics"] = {"source": "detectors", "positions": [1.0, 3.0]}
        resp = client.post("/api/sweeps", json=sweep)
        assert resp.status_code == 201, resp.text
        assert checked == [1, 3]


def test_a_calibration_from_records_is_warned_of_accelerometers_an_identification_would_refuse(
        api, small_case, wait_job, tmp_path):
    from .test_layout_checks_api import _diagonal, _write_records

    case = _diagonal(small_case)
    _write_records(case, tmp_path / "records.csv")
    for i, (x, y) in enumerate(ON_SUPPORT):
        case["stations"][7 + i].update(x=x, y=y)
    with api() as client:
        resp = client.post("/api/calibrations/records", data={"case": json.dumps(case)},
                           files={"measurements": ("m.csv", (tmp_path / "records.csv").read_bytes(), "text/csv")})
        assert resp.status_code == 201, resp.text
        warnings = resp.json()["warnings"]
        assert len(warnings) == 1 and warnings[0].startswith(CALIBRATION_ACCELEROMETERS) and "see none" in warnings[0]
        done = wait_job(client, resp.json()["id"], timeout=120)
        assert done["status"] == "successful" and done["warnings"] == warnings, done
