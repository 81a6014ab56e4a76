"""Axles, speed and lane of each vehicle: from unlabelled detector hits (core.wim.axles) and from
the bridge's own records (core.wim.record_axles).

The records are built by ``build_record`` of ``test_wim_events.py`` (the engine's simulation of
chosen clusters of vehicles on the default installation). ``python tests/core/test_wim_axles.py``
prints the accuracy of both kinematics sources on 40 isolated trucks of population seed 31 (road
classes and noise as stated), the figures docs/method.md quotes.
"""
from __future__ import annotations

import runpy
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from core.errors import CaseError
from core.field.detectors import DetectorSpec, simulate_hits
from core.vehicles.traffic import core_vehicle, draw_trucks
from core.wim.axles import MAX_AXLE_SPACING_M, _align, assign_hits, check_hits, split_long
from core.wim.events import find_vehicles
from core.wim.installation import Installation, default_installation
from core.wim.record import hits_array


#: ``test_wim_events.py``'s module namespace, where the test records are built.
records = SimpleNamespace(**runpy.run_path(str(Path(__file__).with_name("test_wim_events.py")),
                                           run_name="wim_test_records"))


@pytest.fixture(scope="module")
def detectors():
    return default_installation("detectors")


@pytest.fixture(scope="module")
def two_lane(detectors):
    return records.build_record(detectors, records.two_lane_clusters(), 52.0)


def test_hits_assigned_to_the_right_vehicles_two_lanes_following_truck(two_lane, detectors):
    """Every hit of the two-lane record (side by side, a following pair in lane 0 with a truck in
    lane 1 between them, cars) goes to the vehicle that made it."""
    found = assign_hits(two_lane.record.hits, detectors)
    truth = two_lane.truth
    assert len(found) == len(truth) == 11
    for kin, t in zip(found, truth):
        assert set(kin.hit_index.tolist()) == set(t.hit_rows)
        assert kin.lane == t.lane and kin.n_axles == len(t.spacings_m) + 1
        assert abs(kin.arrival_s - t.arrival_s) < 0.005
        # detectors 3 m apart, hits to 1 ms: speed within v²·1 ms / 3 m, spacings within v·1 ms
        assert abs(kin.speed_m_s - t.speed_m_s) < t.speed_m_s**2 * 0.001 / 3.0
        assert np.all(np.abs(kin.spacings_m - np.array(t.spacings_m)) < t.speed_m_s * 0.001)
        assert kin.acceleration_m_s2 == 0.0  # two detectors: not observable


def test_a_missed_hit_does_not_shift_the_others(two_lane, detectors):
    hits = two_lane.record.hits
    following = two_lane.truth[4]  # the second truck of the following pair (lane 0)
    dropped = following.hit_rows[3]
    kept = np.delete(np.arange(hits.size), dropped)
    found = assign_hits(hits[kept], detectors)
    assert [k.n_axles for k in found] == [len(t.spacings_m) + 1 for t in two_lane.truth]
    for kin, t in zip(found, two_lane.truth):
        assert set(kept[kin.hit_index].tolist()) == set(t.hit_rows) - {dropped}
        assert np.all(np.abs(kin.spacings_m - np.array(t.spacings_m)) < 0.05)


def test_alignment_keeps_order_and_skips_a_missing_hit():
    a = np.array([0.0, 0.2, 0.5, 0.565, 0.63, 3.0, 3.1])
    b = a + 0.15
    assert _align(a, b, 0.06, 1.5) == [(i, i) for i in range(7)]
    assert _align(a, np.delete(b, 3), 0.06, 1.5) == [(0, 0), (1, 1), (2, 2), (4, 3), (5, 4), (6, 5)]
    assert _align(np.delete(a, 0), b, 0.06, 1.5) == [(i, i + 1) for i in range(6)]


def test_three_detectors_give_the_acceleration_of_following_vehicles():
    """Hits alone (no bridge): two accelerating trucks close behind each other in one lane and one
    braking in the other, on three detectors."""
    inst = replace(default_installation("detectors"), detector_positions_m=(-9.0, -5.0, -1.0))
    trucks = draw_trucks(3, seed=5)
    setups = [(0, -20.0, 0.6), (0, -55.0, 0.3), (1, -25.0, -0.8)]
    vehicles = [replace(core_vehicle(dict(t.vehicle, start_position=x0)), acceleration_m_s2=a)
                for t, (_, x0, a) in zip(trucks, setups)]
    lanes, xs, ts = [], [], []
    for (lane, _, _), h in zip(setups, simulate_hits(vehicles, DetectorSpec(positions_m=(-9.0, -5.0, -1.0),
                                                                          resolution_s=0.0))):
        for k, p in enumerate(h.positions_m):
            lanes += [lane] * h.times_s.shape[1]
            xs += [p] * h.times_s.shape[1]
            ts += h.times_s[k].tolist()
    found = assign_hits(hits_array(lanes, xs, ts), inst)
    assert sorted((k.lane, k.n_axles) for k in found) == sorted((lane, v.linear_model().n_axles)
                                                              for (lane, _, _), v in zip(setups, vehicles))
    for v, (lane, x0, a) in zip(vehicles, setups):
        kin = next(k for k in found if k.lane == lane and abs(k.arrival_s - v.time_to_travel(-x0)) < 0.01)
        assert kin.acceleration_m_s2 == pytest.approx(a, abs=1e-6)
        assert kin.speed_at(kin.arrival_s) == pytest.approx(v.speed_at(v.time_to_travel(-x0)), rel=1e-6)


@pytest.mark.parametrize("offsets, vehicles", [
    ((0, 3.7, 10.7, 12.0, 16.2, 19.9, 26.9, 28.2), [4, 4]),  # a 4-axle articulated truck 4.2 m behind another
    ((0, 3.68, 10.81, 12.12, 13.44, 18.0, 20.68), [5, 2]),  # a car 4.6 m behind a 5-axle truck
    ((0, 2.6, 7.6, 11.2, 18.2, 19.5), [2, 4]),  # a car 5 m ahead of a 4-axle truck
    ((0, 3.6, 10.6, 11.9, 13.2), [5]),  # one 5-axle truck, within the wheelbase limit
])
def test_a_run_of_axles_longer_than_a_vehicle_is_split_where_a_vehicle_can_start(offsets, vehicles):
    assert [part.size for part in split_long(offsets)] == vehicles
    assert np.concatenate(split_long(offsets)).tolist() == list(range(len(offsets)))


def test_a_truck_close_behind_another_in_its_lane_is_a_vehicle_of_its_own(detectors):
    """Two 4-axle trucks in lane 0 at 14.6 m/s, the second's front axle 4.2 m behind the first's rear
    axle (within the largest axle spacing, so the gap alone does not part them), and a car 4.6 m
    behind a 5-axle truck in lane 1: four vehicles, each with its own axles."""
    v0, v1 = 14.6, 15.5
    lane0 = [0.0, 3.7, 10.7, 12.0, 16.2, 19.9, 26.9, 28.2]
    lane1 = [0.0, 3.68, 10.81, 12.12, 13.44, 18.0, 20.68]
    assert max(np.diff(lane0).max(), np.diff(lane1).max()) < MAX_AXLE_SPACING_M
    lanes, xs, ts = [], [], []
    for lane, v, t0, offsets in ((0, v0, 10.0, lane0), (1, v1, 10.3, lane1)):
        for x in detectors.detector_positions_m:
            for o in offsets:
                lanes.append(lane)
                xs.append(x)
                ts.append(t0 + (x + o) / v)
    found = assign_hits(hits_array(lanes, xs, ts), detectors)
    assert sorted((k.lane, k.n_axles) for k in found) == [(0, 4), (0, 4), (1, 2), (1, 5)]
    rear = next(k for k in found if k.lane == 0 and k.arrival_s > 11.0)
    assert rear.arrival_s == pytest.approx(10.0 + 16.2 / v0, abs=1e-6)
    np.testing.assert_allclose(rear.spacings_m, np.diff(lane0[4:]), atol=1e-6)


def test_hits_that_are_not_the_installations_are_refused(detectors):
    hits = hits_array([0, 1, 2], [-4.0, -1.0, -1.0], [1.0, 1.1, 1.2])
    with pytest.raises(CaseError) as err:
        check_hits(hits, detectors)
    assert err.value.field == "hits.2.lane"
    with pytest.raises(CaseError) as err:
        check_hits(hits_array([0, 0], [-4.0, -3.0], [1.0, np.inf]), detectors)
    assert err.value.field == "hits.1.t_s"
    bare = Installation(bridge=detectors.bridge, stations=detectors.stations, lanes=detectors.lanes,
                        weigh_stations=detectors.weigh_stations, kinematics="records", axle_stations=("E1", "E2"))
    with pytest.raises(CaseError) as err:
        check_hits(hits_array([0], [-4.0], [1.0]), bare)
    assert err.value.field == "hits"


def test_a_lane_without_an_axle_station_is_refused(two_lane, detectors):
    one_gauge = Installation(bridge=detectors.bridge, stations=detectors.stations, lanes=detectors.lanes,
                             weigh_stations=detectors.weigh_stations, accelerometers=detectors.accelerometers,
                             kinematics="records", axle_stations=("E1",))
    with pytest.raises(CaseError) as err:
        find_vehicles(two_lane.record, one_gauge)
    assert err.value.field == "kinematics.stations" and "[1]" in err.value.message


@pytest.fixture(scope="module")
def smooth_two_lane():
    """The two-lane record on a smooth road, for an installation without detectors: the clean
    record is then the quasi-static response and the bridge's vibration."""
    inst = default_installation("records")
    return inst, records.build_record(inst, records.two_lane_clusters(), 52.0, road=None)


@pytest.mark.parametrize("which", ["clean", "record"])
def test_axles_and_speed_from_records_without_detectors(smooth_two_lane, which):
    """No detectors: every truck (alone, side by side, following) with its axle count, spacings
    within 0.15 m and speed within 2 % (measured on the clean record: 1 cm, 0.3 %), lane right, and
    the cars as cars; on the clean record and on the same record with noise, offsets and drift."""
    inst, built = smooth_two_lane
    events = find_vehicles(getattr(built, which), inst)
    assert [e.lanes for e in events] == [(0,), (0, 1), (0, 1), (1,), (1,), (0,), (0,)]
    found = [v for e in events for v in e.vehicles]
    assert len(found) == len(built.truth)
    for v, t in zip(found, built.truth):
        assert (v.kind, v.lane, v.n_axles) == (t.kind, t.lane, len(t.spacings_m) + 1)
        assert v.kinematics.source == "records"
        if t.kind == "truck":
            assert abs(v.speed_m_s / t.speed_m_s - 1) < 0.02
            assert np.all(np.abs(np.array(v.spacings_m) - t.spacings_m) < 0.15)
            assert abs(v.arrival_s - t.arrival_s) < 0.01


def accuracy(kinematics: str, road: str | None, n: int = 40, seed: int = 31) -> dict:
    """Detection, false detections, axle count, lane, speed, spacing and lateral errors of ``n``
    isolated trucks (one every 5 s, population ``seed``) with noise, offsets and drift."""
    inst = default_installation(kinematics)
    trucks = draw_trucks(n, seed=seed)
    clusters = []
    for i, t in enumerate(trucks):
        clusters.append((1.0 + 5.0 * i, [(core_vehicle(t.vehicle), "truck", t.lane)], 200 + i))
    built = records.build_record(inst, clusters, 5.0 * n + 2.0, road=road)
    found = [v for e in find_vehicles(built.record, inst) for v in e.vehicles]
    speed, spacing, lateral, axles_right, lane_right, detected = [], [], [], 0, 0, 0
    for t in built.truth:
        match = [v for v in found if abs(v.arrival_s - t.arrival_s) < 0.15]
        if not match:
            continue
        v = max(match, key=lambda x: x.gross_weight_estimate_n)  # not a lighter echo arriving with it
        detected += 1
        lane_right += v.lane == t.lane
        lateral.append(v.lateral_position_m - t.lateral_position_m)
        speed.append(abs(v.speed_m_s / t.speed_m_s - 1) * 100)
        if v.n_axles == len(t.spacings_m) + 1:
            axles_right += 1
            spacing += np.abs(np.array(v.spacings_m) - t.spacings_m).tolist()
    return {"kinematics": kinematics, "road": road or "smooth", "trucks": n, "detected": detected,
            "false_detections": len(found) - detected, "axle_count_correct": axles_right, "lane_correct": lane_right,
            "speed_error_percent_p95": float(np.percentile(speed, 95)),
            "speed_within_2_percent": float(np.mean(np.array(speed) < 2.0)),
            "spacing_error_m_p95": float(np.percentile(spacing, 95)),
            "spacing_within_0_15_m": float(np.mean(np.array(spacing) < 0.15)),
            "lateral_rms_m": float(np.sqrt(np.mean(np.square(lateral))))}


if __name__ == "__main__":
    for kinematics, road in (("detectors", "average"), ("records", None), ("records", "good"), ("records", "average")):
        print(accuracy(kinematics, road))


def test_a_car_beside_a_truck_is_found_from_the_records():
    """No detectors: a car in lane 1 entering 0.3 s after an empty 2-axle truck (25 + 43 kN) in lane
    0. The car's rear axle does not show at its entry gauge, and the truck is on the span
    throughout, so only its front axle's lone entry tells it is there: found as a car in lane 1
    beside the truck, not left for the truck to carry (the truck's Moses gross weight within 3 % of
    its static one). Beside a loaded truck the car's entry is below the entry threshold (10 % of the
    window's largest) and the car is not found (a limit)."""
    inst = default_installation("records")
    built = records.build_record(inst, [(1.0, [records.truck(10, 0), records.car(1, 26.0, 0.3)], 1)], 8.0, road=None)
    events = find_vehicles(built.record, inst)
    found = [v for e in events for v in e.vehicles]
    assert sorted((v.kind, v.lane) for v in found) == [("car", 1), ("truck", 0)]
    event = next(e for e in events if len(e.vehicles) == 2)
    truck = next(t for t in built.truth if t.kind == "truck")
    gross = records._moses_gross(event, built.clean, inst)
    assert gross[[v.kind for v in event.vehicles].index("truck")] == pytest.approx(sum(truck.loads_n), rel=0.03)
