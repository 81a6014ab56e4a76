"""The accuracy study split into chunks of trucks that can run anywhere: the chunks' rows joined are the
serial run's, bit for bit; a study whose layout cannot work is refused before any truck is simulated."""
from __future__ import annotations

import json
import pickle
from dataclasses import replace

import pytest

from core import CaseError
from core.studies import accuracy
from core.studies.accuracy import (baseline_setting, prepare_study, run_study, study_rows, study_trucks,
                                   summarise_study)


def test_a_truck_is_the_same_draw_whatever_the_study_size():
    whole = study_trucks(9, seed=4)
    assert [t.index for t in study_trucks(9, 4, [7, 2])] == [7, 2]
    assert study_trucks(9, 4, [7, 2])[0].to_dict() == whole[7].to_dict()
    assert study_trucks(30, 4)[5].to_dict() == whole[5].to_dict()
    with pytest.raises(CaseError) as err:
        study_trucks(9, 4, [9])
    assert err.value.field == "trucks"


def test_study_rows_in_chunks_out_of_order_give_the_serial_study():
    setting = baseline_setting()  # realistic: calibrated model, detectors, noise seeded per truck
    serial = run_study(setting, 5, seed=2)
    prepared = pickle.loads(pickle.dumps(prepare_study(setting, seed=2)))  # as it travels to a worker
    rows = []
    for chunk in ([3, 4], [0], [1, 2]):
        rows += study_rows(setting, prepared, 5, 2, chunk)
    rows.sort(key=lambda r: r["truck"]["index"])
    joined = summarise_study(setting, prepared, 5, 2, rows)
    assert json.dumps(joined, sort_keys=True) == json.dumps(serial, sort_keys=True)
    # A partial result (the trucks done so far) still says how many were asked for.
    partial = summarise_study(setting, prepared, 5, 2, rows[:2])
    assert partial["setting"]["trucks"] == 5 and partial["cost323"]["gross_vehicle_weight"]["n"] == 2


def test_a_layout_with_fewer_stations_than_axles_is_refused_before_any_truck_runs(monkeypatch):
    setting = baseline_setting(realistic=False)
    one = replace(setting, settings=replace(setting.settings, stations=("S1",), method="paper",
                                            accelerometers=(), inertia="none"))

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated before the layout was checked")

    monkeypatch.setattr(accuracy, "simulate", no_simulation)
    monkeypatch.setattr(accuracy, "prepare_study", no_simulation)
    with pytest.raises(CaseError) as err:
        run_study(one, 4, seed=1)
    assert err.value.field == "identification.stations"
    assert "alone puts up to" in err.value.message and "1 station(s)" in err.value.message
