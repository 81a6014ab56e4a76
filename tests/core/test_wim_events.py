"""Finding vehicles in a continuous record (core.wim.baseline, core.wim.events).

The records are built here with the engine itself: clusters of vehicles (trucks of the population,
light cars) simulated together on the default installation's slab (``core.simulate``), placed at
chosen times on a longer zero record sampled at 500 Hz, with 0.2 µε of noise on every gauge
(0.002 m/s² on the accelerometers), a constant offset per channel, a drift on the strain gauges
and detector hits (``core.field.detectors.simulate_hits``, 1 ms resolution) labelled only by lane.
The drift is a few µε per minute, tens of times what temperature does, so that it shows.
``build_record`` is shared with the axle and lateral tests.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from core.errors import CaseError
from core.field.detectors import DetectorSpec, simulate_hits
from core.identification import IdentificationSettings, Measurements, identify
from core.simulation.solver import SolverSettings, simulate
from core.vehicles.roughness import RoughnessSpec, roughness_coefficient
from core.vehicles.traffic import LANES_Y_M, core_vehicle, draw_trucks, truck_vehicle
from core.wim.baseline import noise_level, track_baseline
from core.wim.events import LIGHT_GROSS_N, find_vehicles
from core.wim.installation import default_installation
from core.wim.record import StreamRecord, hits_array

DT_S = 0.002  # 500 Hz, as an installation records
STRAIN_NOISE, ACCELERATION_NOISE = 0.2e-6, 0.002


@dataclass(frozen=True)
class Truth:
    """One simulated vehicle: what it was, and the rows of the record's hits it made."""

    kind: str
    lane: int
    lateral_position_m: float
    speed_m_s: float
    arrival_s: float
    spacings_m: tuple[float, ...]
    loads_n: tuple[float, ...]
    hit_rows: tuple[int, ...]


@dataclass(frozen=True)
class Built:
    record: StreamRecord  # noise, offsets and drift
    noisy: StreamRecord  # the same noise, no offset or drift
    clean: StreamRecord  # the vehicles' responses alone
    truth: list[Truth]


def truck(index: int, lane: int, delay_s: float = 0.0, population_seed: int = 11, wander_m: float | None = None):
    """Truck ``index`` of a population, put in ``lane`` (keeping its wander, or at ``wander_m`` from
    the lane's centre), entering ``delay_s`` later."""
    t = draw_trucks(index + 1, seed=population_seed)[index]
    wander = t.lateral_position_m - LANES_Y_M[t.lane] if wander_m is None else wander_m
    v = dict(t.vehicle, lateral_position=LANES_Y_M[lane] + wander, start_position=-10.0 - delay_s * t.speed_m_s)
    return core_vehicle(v), "truck", lane


def car(lane: int, speed_m_s: float, delay_s: float = 0.0, wander_m: float = 0.0):
    """A 1.4 t car (axles 7.5 and 6 kN, 2.6 m apart)."""
    v = truck_vehicle((7500.0, 6000.0), (2.6,), speed_m_s, LANES_Y_M[lane] + wander_m,
                      start_position_m=-10.0 - delay_s * speed_m_s)
    return core_vehicle(v), "car", lane


def build_record(installation, clusters, duration_s: float, seed: int = 0, road: str | None = "average") -> Built:
    """A record of ``clusters``: ``(time (s), [(vehicle, kind, lane), ...], road seed)``, each
    simulated as one crossing whose t = 0 is placed at that time (vehicles start 10 m or more
    before the bridge, so each cluster's record starts at rest)."""
    from core.bridge.cache import modal_model

    model = modal_model(installation.bridge)
    n = int(round(duration_s / DT_S))
    accels = set(installation.accelerometers)
    names = [f"{s.name}.strain" for s in installation.stations]
    names += [f"{s.name}.acceleration" for s in installation.stations if s.name in accels]
    clean = {k: np.zeros(n) for k in names}
    hit_lane, hit_x, hit_t, hit_owner, truth = [], [], [], [], []
    detectors = DetectorSpec(positions_m=installation.detector_positions_m or (-4.0, -1.0), resolution_s=0.001,
                             seed=seed)
    for t_place, members, road_seed in clusters:
        vehicles = [v for v, _, _ in members]
        profile = None if road is None else RoughnessSpec(phi0_m3=roughness_coefficient(road), seed=road_seed)
        res = simulate(model, vehicles, profile, installation.stations, SolverSettings(free_vibration_s=2.0))
        step = int(round(DT_S / 0.001))
        i0 = int(round(t_place / DT_S))
        for s in installation.stations:
            st = res.stations[s.name]
            for key, values in ((f"{s.name}.strain", st.strain), (f"{s.name}.acceleration", st.acceleration_m_s2)):
                if key in clean:
                    part = values[::step][:n - i0]
                    clean[key][i0:i0 + part.size] += part
        for (veh, kind, lane), hits in zip(members, simulate_hits(vehicles, detectors)):
            for k, p in enumerate(hits.positions_m):
                for time in hits.times_s[k]:
                    if np.isfinite(time):
                        hit_lane.append(lane), hit_x.append(p), hit_t.append(t_place + time)
                        hit_owner.append(len(truth))
            lin = veh.linear_model()
            truth.append(Truth(kind, lane, veh.lateral_position_m, veh.speed_m_s,
                               t_place - veh.start_position_m / veh.speed_m_s,
                               tuple(np.diff(lin.axle_offsets_m)), tuple(lin.static_loads_n), ()))
    hits = hits_array(hit_lane, hit_x, hit_t) if installation.kinematics == "detectors" else hits_array([], [], [])
    if installation.kinematics == "detectors":
        owner = np.asarray(hit_owner)[np.argsort(np.asarray(hit_t), kind="stable")]
        truth = [replace(tr, hit_rows=tuple(np.flatnonzero(owner == i).tolist())) for i, tr in enumerate(truth)]
    rng = np.random.default_rng(seed)
    time = np.arange(n) * DT_S
    noisy, record = {}, {}
    for k, values in clean.items():
        strain = k.endswith(".strain")
        noisy[k] = values + (STRAIN_NOISE if strain else ACCELERATION_NOISE) * rng.standard_normal(n)
        offset = rng.uniform(-80e-6, 80e-6) if strain else rng.uniform(-0.05, 0.05)
        drift = (rng.uniform(-2e-6, 2e-6) * time / 60.0 + 0.5e-6 * np.sin(2 * np.pi * time / 60.0 + rng.uniform(0, 6))
                 if strain else 0.0)
        record[k] = noisy[k] + offset + drift
    make = lambda ch: StreamRecord(t0_s=0.0, dt_s=DT_S, channels=ch, hits=hits)  # noqa: E731
    return Built(make(record), make(noisy), make(clean), sorted(truth, key=lambda tr: tr.arrival_s))


def two_lane_clusters():
    """Seven clusters in 52 s: a truck alone, two side by side, a following pair in lane 0 with a
    third truck in lane 1 between them, a car alone, a truck in lane 1, a car following a truck."""
    return [(2.0, [truck(0, 0)], 1), (8.0, [truck(1, 0), truck(2, 1, 0.2)], 2),
            (15.0, [truck(3, 0), truck(4, 0, 1.6), truck(5, 1, 0.8)], 3), (24.0, [car(1, 22.0, wander_m=0.1)], 4),
            (30.0, [truck(6, 1)], 5), (36.0, [truck(7, 0), car(0, 19.0, 1.3, -0.1)], 6), (44.0, [truck(8, 0)], 7)]


@pytest.fixture(scope="module")
def installation():
    return default_installation("detectors")


@pytest.fixture(scope="module")
def built(installation):
    return build_record(installation, two_lane_clusters(), 52.0)


@pytest.fixture(scope="module")
def events(built, installation):
    return find_vehicles(built.record, installation)


def _event_of(events, arrival_s):
    return next(e for e in events if e.start_s <= arrival_s < e.end_s)


def _moses_gross(event, record: StreamRecord, installation, kinds=("truck", "car")):
    """Static gross weight of every vehicle of an event by Moses' method on ``record``'s window."""
    from core.bridge.cache import modal_model

    i0 = int(round((event.start_s - record.t0_s) / record.dt_s))
    n = event.time_s.size
    responses = {s: np.asarray(record.channels[f"{s}.strain"])[i0:i0 + n] for s in installation.weigh_stations}
    settings = IdentificationSettings(response="strain", stations=installation.weigh_stations, method="moses",
                                      inertia="none")
    res = identify(modal_model(installation.bridge), installation.stations,
                   Measurements(time_s=event.time_s, responses=responses), event.paths(kinds), settings)
    gross = np.zeros(len([v for v in event.vehicles if v.kind in kinds]))
    for axle in res.axles:
        gross[axle.vehicle] += axle.static_weight_n
    return gross


def test_drift_and_offsets_removed_without_biasing_static_weights(built, installation, events):
    """The corrected record's static weights (Moses, on each event's own paths) are those of the same
    record without offsets and drift: within 3 times what the noise alone moves them, or 0.3 %
    (measured: 0.01-0.17 % for the trucks, the noise 0.01-0.18 %); a 0.05 Hz high-pass, the
    alternative, takes 8-27 % of them."""
    corrected = track_baseline(built.record, [f"{s}.strain" for s in installation.weigh_stations]).remove(built.record)
    # the baseline is measured where the bridge is quiet: there the corrected record is the noise
    for name in (f"G{i}.strain" for i in range(1, 8)):
        error = np.asarray(corrected.channels[name]) - np.asarray(built.noisy.channels[name])
        assert np.sqrt(np.mean(error**2)) < 0.05e-6, name
    from scipy.signal import butter, sosfiltfilt

    sos = butter(2, 0.05, btype="highpass", fs=1.0 / DT_S, output="sos")
    highpassed = StreamRecord(t0_s=0.0, dt_s=DT_S, hits=built.record.hits,
                              channels={k: sosfiltfilt(sos, v) for k, v in built.record.channels.items()})
    n_trucks = 0
    for event in events:
        if not any(v.kind == "truck" for v in event.vehicles):
            continue
        truth = _moses_gross(event, built.noisy, installation)
        ours = _moses_gross(event, corrected, installation)
        clean = _moses_gross(event, built.clean, installation)
        noise_effect = np.abs(truth - clean)
        high = _moses_gross(event, highpassed, installation)
        for k, v in enumerate(event.vehicles):
            if v.kind != "truck":
                continue
            n_trucks += 1
            assert abs(ours[k] - truth[k]) < max(3 * noise_effect[k], 0.003 * truth[k]), (event.index, k)
            assert abs(high[k] - truth[k]) > 0.01 * truth[k]
    assert n_trucks == 9


def test_events_group_overlapping_vehicles_and_start_at_rest(events, built, installation):
    truth = built.truth
    assert len(events) == 7
    assert [len(e.vehicles) for e in events] == [1, 2, 3, 1, 1, 2, 1]
    assert [e.lanes for e in events] == [(0,), (0, 1), (0, 1), (1,), (1,), (0,), (0,)]
    assert [e.multiple_presence for e in events] == [False, True, True, False, False, False, False]
    weigh = [f"{s}.strain" for s in installation.weigh_stations]
    for event in events:
        # the window starts before any vehicle is on the span, with the bridge at rest
        assert event.start_s < min(v.arrival_s for v in event.vehicles) - 0.3
        first = np.sum([np.asarray(event.record.channels[c])[:int(0.3 / DT_S)] for c in weigh], axis=0)
        assert np.max(np.abs(first)) < 6 * noise_level(first) + 0.5e-6
        # every vehicle of the record is in exactly one event
        for v in event.vehicles:
            assert sum(abs(v.arrival_s - t.arrival_s) < 0.01 for t in truth) == 1
        # its paths are on the window's time axis
        for p in event.paths():
            assert p.position_x_m.shape == event.time_s.shape
    assert sum(len(e.vehicles) for e in events) == len(truth)


def test_side_by_side_event_found_as_two_vehicles(events, built):
    event = _event_of(events, 8.5)
    assert [(v.lane, v.kind, v.n_axles) for v in event.vehicles] == [(0, "truck", 3), (1, "truck", 3)]
    truth = [t for t in built.truth if 8.0 < t.arrival_s < 10.0]
    for v, t in zip(event.vehicles, truth):
        assert abs(v.arrival_s - t.arrival_s) < 0.005
        assert abs(v.lateral_position_m - t.lateral_position_m) < 0.1
    assert event.multiple_presence


def test_car_left_unweighed(events, built):
    alone = _event_of(events, 24.5)
    assert [(v.kind, v.lane) for v in alone.vehicles] == [("car", 1)]
    assert alone.vehicles[0].gross_weight_estimate_n < LIGHT_GROSS_N
    following = _event_of(events, 36.5)
    assert [v.kind for v in following.vehicles] == ["truck", "car"]
    assert [len(following.paths(("truck",))), len(following.paths())] == [5, 7]
    # every truck is recognised as one, whatever its weight
    assert sum(v.kind == "truck" for e in events for v in e.vehicles) == 9


def test_a_truck_the_weighing_finds_light_is_counted_as_a_car(events, installation):
    """The kind is first told from the lateral fit's rough loads (a heavy truck beside a car can
    lend it weight); a vehicle the weighing then finds lighter than the threshold is a car: counted,
    not weighed, and its event no longer a multiple presence on its account."""
    from core.bridge.cache import modal_model
    from core.wim.pipeline import weigh_events

    alone = _event_of(events, 24.5)  # the car alone, its kind forced to "truck"
    forced = replace(alone, vehicles=tuple(replace(v, kind="truck") for v in alone.vehicles))
    out = weigh_events([forced], installation, modal_model(installation.bridge))
    assert out["vehicles"] == [] and out["cars"] == 1
    assert out["events"][0]["trucks"] == 0 and not out["events"][0]["multiple_presence"]
    truck = _event_of(events, 2.5)  # a truck alone stays one
    assert len(weigh_events([truck], installation, modal_model(installation.bridge))["vehicles"]) == 1


def test_an_event_is_identified_on_its_paths(events, built, installation):
    """What a later step does with an event: its vehicles' static weights by Moses' method on the
    corrected window (static gross weights within a few % of the truth on this rough road)."""
    event = _event_of(events, 8.5)
    gross = _moses_gross(event, event.record, installation)
    truth = [sum(t.loads_n) for t in built.truth if 8.0 < t.arrival_s < 10.0]
    assert np.all(np.abs(gross / truth - 1) < 0.1)


def test_bad_records_refused_naming_the_field(built, installation):
    rec = built.record
    missing = {k: v for k, v in rec.channels.items() if k != "G4.strain"}
    with pytest.raises(CaseError) as err:
        find_vehicles(replace(rec, channels=missing), installation)
    assert err.value.field == "measurements" and "G4.strain" in err.value.message
    broken = dict(rec.channels)
    broken["G3.strain"] = np.array(broken["G3.strain"])
    broken["G3.strain"][1000] = np.nan
    with pytest.raises(CaseError) as err:
        find_vehicles(replace(rec, channels=broken), installation)
    assert err.value.field == "measurements.G3.strain" and "sample 1000" in err.value.message
    hits = rec.hits.copy()
    hits["lane"][7] = 2
    with pytest.raises(CaseError) as err:
        find_vehicles(replace(rec, hits=hits), installation)
    assert err.value.field == "hits.7.lane" and "lane 2 does not exist" in err.value.message
    hits = rec.hits.copy()
    hits["x_m"][3] = -2.5
    with pytest.raises(CaseError) as err:
        find_vehicles(replace(rec, hits=hits), installation)
    assert err.value.field == "hits.3.x_m"
