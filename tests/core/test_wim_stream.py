"""A simulated traffic stream (core.wim.stream, core.wim.traffic): the pieces it is simulated in equal one
coupled run, the traffic's flows, headways and multiple presence, the truth, hits, noise, offsets and drift."""
import json
from dataclasses import replace

import numpy as np
import pytest

from core.bridge.cache import modal_model
from core.bridge.plate import PlateSpec
from core.errors import CaseError
from core.simulation.solver import InitialState, SolverSettings, simulate
from core.vehicles.traffic import draw_trucks
from core.wim.installation import Lane, default_installation
from core.wim.stream import SensorNoise, force_history, simulate_stream, write_forces
from core.wim.traffic import TrafficSpec, draw_traffic

#: A coarse slab (8 modes) for the long comparisons; the installation's own slab for the rest.
COARSE = PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                   poisson_ratio=0.15, damping_ratio=0.02, n_modes=8, nx=24, ny=16)
#: Heavy traffic (more multiple presence than the default) for short streams that still hold several clusters.
BUSY = TrafficSpec(trucks_per_h=(500.0, 300.0), cars_per_h=(300.0, 300.0), platoon_share=0.3, seed=2)


@pytest.fixture(scope="module")
def coarse():
    return modal_model(COARSE)


@pytest.fixture(scope="module")
def installation():
    return default_installation()


def test_a_run_continued_from_its_state_is_the_same_run(coarse):
    """simulate(initial_state=...) carries the whole state: a crossing split in two equals the crossing."""
    truck = draw_trucks(1, seed=3, start_position_m=-10.0)[0].core_vehicle()
    stations = default_installation().stations
    settings = SolverSettings()
    whole = simulate(coarse, [truck], None, stations, settings)
    k = 700  # the truck on the span
    state = InitialState(whole.modal_displacement[k], whole.modal_velocity[k],
                         ((whole.vehicle_displacement[k], whole.vehicle_velocity[k]),))
    rest = simulate(coarse, [replace(truck, start_position_m=float(truck.front_position_m(k * 0.001)))], None,
                    stations, settings, initial_state=state)
    n = rest.time_s.size
    for name in ("G4", "A2"):
        a, b = whole.stations[name].strain, rest.stations[name].strain
        assert np.max(np.abs(a[k:k + n] - b)) <= 1e-12 * np.max(np.abs(a))
    assert np.max(np.abs(whole.axles[1].true_force_n[k:k + n] - rest.axles[1].true_force_n)) < 1e-6


def test_clusters_and_cuts_equal_one_coupled_run(coarse, installation):
    """The stream in clusters (free vibration carried between them) and segments (the whole state carried
    across a cut) is the single coupled run over the whole record, to round-off."""
    pieces, truth = simulate_stream(coarse, installation, BUSY, 12.0, noise=SensorNoise.none(), max_segment_s=3.0)
    assert truth.clusters >= 2 and truth.segments > truth.clusters  # gaps between clusters, and cuts
    one, truth_one = simulate_stream(coarse, installation, BUSY, 12.0, noise=SensorNoise.none(), split=False)
    assert truth_one.segments == 1
    for name, values in one.channels.items():
        peak = np.max(np.abs(values))
        assert peak > 0
        assert np.max(np.abs(pieces.channels[name] - values)) <= 1e-10 * peak, name
    assert np.array_equal(truth.forces["axle_count"], truth_one.forces["axle_count"])
    assert np.max(np.abs(truth.forces["forces_n"] - truth_one.forces["forces_n"])) < 1e-5  # N, of ~1e4..1e5


def test_flows_headways_lanes_and_speeds():
    spec = TrafficSpec(seed=4)
    vehicles = draw_traffic(spec, (2.0, 6.0), 3600.0, 12.0, 8.0)
    counts = {(k, lane): sum(v.kind == k and v.lane == lane for v in vehicles)
              for k in ("truck", "car") for lane in (0, 1)}
    for (kind, lane), n in counts.items():
        expected = (spec.trucks_per_h if kind == "truck" else spec.cars_per_h)[lane]
        assert abs(n - expected) < 4 * np.sqrt(expected), (kind, lane, n)
    assert [v.index for v in vehicles] == list(range(len(vehicles)))
    assert all(a.arrival_s <= b.arrival_s for a, b in zip(vehicles, vehicles[1:]))
    for lane in (0, 1):
        in_lane = [v for v in vehicles if v.lane == lane]
        for lead, follow in zip(in_lane, in_lane[1:]):
            gap = follow.arrival_s - lead.arrival_s
            assert gap >= 1.0 - 1e-9 and follow.speed_m_s * gap >= lead.wheelbase_m + 3.0 - 1e-6
            x_end = 12.0 + 5.0 + follow.wheelbase_m  # no catching up over the simulated stretch
            assert follow.time_at(x_end) - lead.time_at(x_end) >= 1.0 - 1e-9
        wheels = [(v.lateral_position_m, v.vehicle.track_m) for v in in_lane]
        assert all(0.0 < y - t / 2 and y + t / 2 < 8.0 for y, t in wheels)
        assert abs(np.mean([v.lateral_position_m for v in in_lane]) - (2.0, 6.0)[lane]) < 0.04
    speeds = np.array([v.speed_m_s for v in vehicles])
    assert speeds.min() >= 12.0 and speeds.max() <= 33.0
    cars = [v for v in vehicles if v.kind == "car"]
    gross_t = np.array([sum(v.static_axle_loads_n) for v in cars]) / 9810.0
    assert 0.9 - 1e-9 <= gross_t.min() and gross_t.max() <= 2.2 + 1e-9 and all(len(v.spacings_m) == 1 for v in cars)


def _trucks_together(vehicles) -> float:
    """Share of trucks with another truck arriving within 1.5 s (a proxy for multiple presence)."""
    t = np.array([v.arrival_s for v in vehicles if v.kind == "truck"])
    near = (np.diff(t, prepend=-np.inf) < 1.5) | (np.diff(t, append=np.inf) < 1.5)
    return float(near.mean())


def test_platoon_share_raises_multiple_presence():
    alone = draw_traffic(TrafficSpec(platoon_share=0.0, seed=5), (2.0, 6.0), 3600.0, 12.0, 8.0)
    grouped = draw_traffic(TrafficSpec(platoon_share=0.5, seed=5), (2.0, 6.0), 3600.0, 12.0, 8.0)
    assert _trucks_together(grouped) > _trucks_together(alone) + 0.2
    kinds = {v.platoon for v in grouped}
    assert {"side", "follow"} <= kinds
    n_trucks = sum(v.kind == "truck" for v in grouped)
    assert abs(n_trucks - sum(v.kind == "truck" for v in alone)) < 4 * np.sqrt(n_trucks)


def test_traffic_spec_is_checked():
    with pytest.raises(CaseError, match="traffic.trucks_per_h"):
        draw_traffic(TrafficSpec(trucks_per_h=(1.0, 2.0, 3.0)), (2.0, 6.0), 10.0, 12.0, 8.0)
    with pytest.raises(CaseError, match="traffic.min_headway_s"):
        draw_traffic(TrafficSpec(trucks_per_h=3000.0, cars_per_h=1000.0, min_headway_s=1.0), (2.0,), 10.0, 12.0, 8.0)
    with pytest.raises(CaseError, match="traffic.platoon_share"):
        TrafficSpec(platoon_share=1.5)
    with pytest.raises(CaseError, match="traffic.road"):
        TrafficSpec(road="bumpy")


@pytest.fixture(scope="module")
def stream(installation):
    """40 s of default traffic over the default installation, default noise."""
    return simulate_stream(modal_model(installation.bridge), installation, TrafficSpec(seed=7), 40.0)


def test_record_channels_hits_and_truth(stream, installation, tmp_path):
    record, truth = stream
    assert record.dt_s == pytest.approx(0.002) and record.n_samples == 20000
    assert list(record.channels) == [f"G{i}.strain" for i in range(1, 8)] + ["E1.strain", "E2.strain"] + \
        [f"A{i}.acceleration" for i in range(1, 4)]
    doc = json.loads(json.dumps(truth.to_dict()))  # strict JSON
    assert doc["trucks"] >= 1 and doc["cars"] >= 1
    v = doc["vehicles"][0]
    assert set(v) >= {"kind", "configuration", "axle_count", "groups", "lane", "lateral_position_m", "speed_m_s",
                      "arrival_s", "axle_spacings_m", "static_axle_loads_n", "complete", "with"}
    # Every axle of a fully recorded vehicle hits each detector of its lane once, at arrival + (x + offset)/v.
    hits = record.hits
    assert np.all(np.diff(hits["t_s"]) >= 0)
    for veh in truth.vehicles:
        if not doc["vehicles"][veh.index]["complete"]:
            continue
        for x in installation.detector_positions_m:
            for o in veh.axle_offsets_m():
                t = veh.time_at(x, o)
                match = (hits["lane"] == veh.lane) & (hits["x_m"] == x) & (np.abs(hits["t_s"] - t) <= 0.0005 + 1e-9)
                assert match.sum() == 1
    n_axles = sum(len(v.spacings_m) + 1 for v in truth.vehicles if doc["vehicles"][v.index]["complete"])
    assert hits.size >= 2 * n_axles
    # Forces: each axle while on the deck, its mean near its static load; the NPZ reads back.
    write_forces(truth, tmp_path / "forces.npz")
    with np.load(tmp_path / "forces.npz") as data:
        arrays = {k: data[k] for k in data.files}
    for veh in truth.vehicles:
        if doc["vehicles"][veh.index]["complete"]:
            for a, load in enumerate(veh.static_axle_loads_n):
                t, f = force_history(arrays, veh.index, a, float(arrays["t0_s"]), float(arrays["dt_s"]))
                assert t.size >= int(12.0 / veh.speed_m_s / 0.002) - 1
                assert abs(f.mean() / load - 1.0) < 0.15
                assert np.array_equal(f, truth.force_history(veh.index, a)[1])


def test_truck_loads_are_the_population_s():
    vehicles = draw_traffic(TrafficSpec(cars_per_h=0.0, seed=8), (2.0, 6.0), 600.0, 12.0, 8.0)
    for v in vehicles[:10]:
        assert v.kind == "truck" and v.configuration in ("11", "12", "112", "113")
        assert len(v.static_axle_loads_n) == len(v.spacings_m) + 1 == sum(len(g) for g in v.groups)
        assert 3e4 < sum(v.static_axle_loads_n) < 5e5


def test_noise_offsets_and_drift_in_absolute_units(installation):
    """With no traffic the record is the sensors alone: offset + drift + white noise of the stated RMS."""
    quiet = TrafficSpec(trucks_per_h=0.0, cars_per_h=0.0)
    noise = SensorNoise(strain_drift_per_h=360e-6, seed=3)  # 0.1 µε/s, visible in 20 s
    record, truth = simulate_stream(modal_model(installation.bridge), installation, quiet, 20.0, noise=noise)
    t = record.time_s()
    drift = truth.drift
    for name, x in record.channels.items():
        kind = name.rsplit(".", 1)[1]
        meta = truth.channels[name]
        expected = meta["offset"] + meta["drift_gain"] * noise.strain_drift_per_h / 3600.0 * drift["period_s"] / (
            2 * np.pi) * (np.sin(2 * np.pi * t / drift["period_s"] + drift["phase_rad"]) - np.sin(drift["phase_rad"]))
        resid = x - expected
        assert abs(np.std(resid) / noise.rms(kind) - 1.0) < 0.05, name
        assert abs(np.mean(resid)) < 5 * noise.rms(kind) / np.sqrt(x.size)
        if kind == "strain":
            assert meta["drift_gain"] != 0.0 and abs(meta["offset"]) < 6 * noise.strain_offset_std
        else:
            assert meta["drift_gain"] == 0.0
    offsets = [truth.channels[n]["offset"] for n in record.channels if n.endswith(".strain")]
    assert 5e-6 < np.std(offsets) < 100e-6  # tens of µε


def test_a_seed_gives_the_same_stream(coarse, installation):
    a, _ = simulate_stream(coarse, installation, replace(BUSY, seed=3), 6.0)
    b, _ = simulate_stream(coarse, installation, replace(BUSY, seed=3), 6.0)
    c, _ = simulate_stream(coarse, installation, replace(BUSY, seed=4), 6.0)
    assert all(np.array_equal(a.channels[n], b.channels[n]) for n in a.channels)
    assert np.array_equal(a.hits, b.hits)
    assert not np.array_equal(a.channels["G4.strain"], c.channels["G4.strain"])


def test_bad_inputs_name_the_field(coarse, installation):
    with pytest.raises(CaseError, match="sample_rate"):
        simulate_stream(coarse, installation, BUSY, 5.0, sample_rate_hz=300.0)
    with pytest.raises(CaseError, match="duration"):
        simulate_stream(coarse, installation, BUSY, 0.0)
    one_lane = replace(installation, lanes=(Lane(2.0),))
    with pytest.raises(CaseError, match="traffic.trucks_per_h"):
        simulate_stream(coarse, one_lane, BUSY, 5.0)
    with pytest.raises(CaseError, match="noise.strain_rms"):
        SensorNoise(strain_rms=-1.0)
