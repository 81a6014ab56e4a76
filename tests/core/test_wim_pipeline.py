"""A record to the vehicle table (core.wim.pipeline), end to end on a simulated stream.

The stream: 60 s of the default installation's traffic (seed 4; trucks and cars in two lanes, the
sensors' noise, offsets and drift), simulated on the installation's own bridge and weighed through
it: the idealised setting (an inverse crime, used here only to check the plumbing: the accuracy
of the realistic setting is the stream study's, docs/accuracy.md). Checked: every truck found and
weighed, cars counted, gross weights close, the same answer from the CSV and the HDF5 file, and
from a file weighed in short overlapping windows as from the record held whole.
"""
import numpy as np
import pytest

from core import modal_model
from core.wim.formats import write_stream
from core.wim.installation import default_installation
from core.wim.pipeline import weigh_file, weigh_record
from core.wim.stream import simulate_stream
from core.wim.traffic import TrafficSpec


@pytest.fixture(scope="module")
def stream():
    inst = default_installation()
    model = modal_model(inst.bridge)
    record, truth = simulate_stream(model, inst, TrafficSpec(seed=4), 60.0)
    return inst, model, record, truth


@pytest.fixture(scope="module")
def weighed(stream):
    inst, model, record, _ = stream
    return weigh_record(record, inst, model)


def test_every_truck_is_found_and_weighed(stream, weighed):
    _, _, _, truth = stream
    trucks = sorted((v for v in truth.vehicles if v.kind == "truck"), key=lambda v: v.arrival_s)
    found = sorted(weighed["vehicles"], key=lambda v: v["arrival_s"])
    assert len(found) == len(trucks) > 0
    for f, t in zip(found, trucks):
        assert abs(f["arrival_s"] - t.arrival_s) < 0.05
        assert f["lane"] == t.lane
        assert len(f["axle_loads_n"]) == len(t.static_axle_loads_n)
        assert f["gross_weight_n"] == pytest.approx(sum(t.static_axle_loads_n), rel=0.05)
        lo, hi = f["gross_weight_interval_n"]
        assert lo < f["gross_weight_n"] < hi
    n_cars = sum(1 for v in truth.vehicles if v.kind == "car")
    assert abs(weighed["cars"] - n_cars) <= 1


def test_csv_and_hdf5_give_the_same_answer(stream, weighed, tmp_path):
    inst, model, record, _ = stream
    answers = []
    for name in ("record.csv", "record.h5"):
        path = write_stream(record, tmp_path / name)
        answers.append(weigh_file(path, inst, model, window_s=600.0))
    a, b = answers
    assert len(a["vehicles"]) == len(b["vehicles"]) == len(weighed["vehicles"])
    for u, v in zip(a["vehicles"], b["vehicles"]):
        assert u["arrival_s"] == pytest.approx(v["arrival_s"], abs=1e-9)
        np.testing.assert_allclose(u["axle_loads_n"], v["axle_loads_n"], rtol=1e-9)
    assert a["cars"] == b["cars"]


def test_short_overlapping_windows_weigh_each_vehicle_once(stream, weighed, tmp_path):
    inst, model, record, _ = stream
    path = write_stream(record, tmp_path / "record.h5")
    windowed = weigh_file(path, inst, model, window_s=25.0, overlap_s=8.0)
    assert len(windowed["vehicles"]) == len(weighed["vehicles"])
    for u, v in zip(windowed["vehicles"], weighed["vehicles"]):
        assert u["arrival_s"] == pytest.approx(v["arrival_s"], abs=1e-6)
        assert u["gross_weight_n"] == pytest.approx(v["gross_weight_n"], rel=0.02)
