"""Lateral position of each vehicle from the transverse distribution across the mid-span gauges
(core.wim.lateral), and the influence tables and quasi-static records it and the records'
kinematics rest on. Records built by ``build_record`` of ``test_wim_events.py``."""
from __future__ import annotations

import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from core.bridge.cache import modal_model
from core.responses.influence import influence_surface
from core.simulation.solver import SolverSettings, simulate
from core.vehicles.kinematics import axle_paths
from core.vehicles.roughness import RoughnessSpec, roughness_coefficient
from core.vehicles.traffic import draw_trucks
from core.wim.events import find_vehicles
from core.wim.installation import default_installation
from core.wim.lateral import _StaticFit, fit_lateral, lane_bands, quasi_static, response_tables


#: ``test_wim_events.py``'s module namespace, where the test records are built.
records = SimpleNamespace(**runpy.run_path(str(Path(__file__).with_name("test_wim_events.py")),
                                           run_name="wim_test_records"))


@pytest.fixture(scope="module")
def installation():
    return default_installation("detectors")


@pytest.fixture(scope="module")
def model(installation):
    return modal_model(installation.bridge)


@pytest.fixture(scope="module")
def wandering(installation):
    """Trucks 0.4 m either side of their lane's centre and between, alone, side by side and
    following; average road (the vehicles bounce), no noise, offset or drift in ``clean``."""
    truck = records.truck
    clusters = [(1.0, [truck(0, 0, wander_m=-0.4)], 1), (6.0, [truck(6, 1, wander_m=0.4)], 2),
                (11.0, [truck(1, 0, wander_m=0.25), truck(14, 1, 0.1, wander_m=-0.3)], 3),
                (17.0, [truck(3, 1, wander_m=-0.1), truck(7, 1, 1.7, wander_m=0.15)], 4),
                (24.0, [truck(2, 0, wander_m=0.4), truck(9, 1, 0.5, wander_m=0.0)], 5)]
    return records.build_record(installation, clusters, 30.0)


@pytest.mark.parametrize("which", ["clean", "record"])
def test_lateral_position_recovered_within_0_1_m(wandering, installation, which):
    """Within 0.1 m RMS on the clean record (measured: 0.03 m), every truck within 0.15 m and in
    its lane; also on the same record with noise, offsets and drift."""
    events = find_vehicles(getattr(wandering, which), installation)
    found = [v for e in events for v in e.vehicles]
    assert len(found) == len(wandering.truth) == 8
    errors = np.array([v.lateral_position_m - t.lateral_position_m for v, t in zip(found, wandering.truth)])
    assert np.sqrt(np.mean(errors**2)) < 0.1
    assert np.all(np.abs(errors) < 0.15)
    assert [installation.lane_of(v.lateral_position_m) for v in found] == [t.lane for t in wandering.truth]


def test_fit_lateral_recovers_synthetic_positions(installation, model):
    """Two trucks side by side, records made by the tables themselves with constant loads: their
    positions to the refinement's tolerance, their loads exactly."""
    gauges = [installation.station(n) for n in installation.weigh_stations]
    tables = response_tables(model, gauges, "strain")
    time = np.arange(0.0, 2.5, 0.002)
    trucks = draw_trucks(2, seed=3)
    positions, records_, loads = [], np.zeros((time.size, len(gauges))), []
    for t, y, lag in zip(trucks, (2.27, 5.64), (0.0, 0.15)):
        x = (time - 0.3 - lag)[:, None] * t.speed_m_s - np.concatenate([[0.0], np.cumsum(t.spacings_m)])[None, :]
        cols = tables.columns(x, y, 1.8)  # (n_s, n_t, n_axles)
        records_ += np.einsum("stA,A->ts", cols, np.asarray(t.axle_loads_n))
        positions.append(x)
        loads.append(np.asarray(t.axle_loads_n))
    bands = lane_bands([2.0, 6.0], model.width_m)
    fit = fit_lateral(records_, 0.002, tables, positions, [2.0, 6.0], bands, 1.8, float(model.frequencies_hz[0]))
    assert fit.lateral_position_m == pytest.approx([2.27, 5.64], abs=0.01)
    for got, want in zip(fit.axle_loads_n, loads):
        assert got == pytest.approx(want, rel=0.02)


def test_static_fit_normal_equations_match_full_least_squares(installation, model):
    """The lateral fit's solve (normal equations assembled from cached products of each vehicle's
    band of rows) gives the coefficients and residual of the full least-squares problem, for two
    vehicles whose bands overlap in part and a third alone, on noisy records."""
    gauges = [installation.station(n) for n in installation.weigh_stations]
    tables = response_tables(model, gauges, "strain")
    time = np.arange(0.0, 6.0, 0.002)
    trucks = draw_trucks(3, seed=5)
    positions = [(time - t0)[:, None] * t.speed_m_s - np.concatenate([[0.0], np.cumsum(t.spacings_m)])[None, :]
                 for t, t0 in zip(trucks, (0.2, 0.6, 3.5))]
    rng = np.random.default_rng(0)
    recs = rng.normal(0.0, 1e-6, (time.size, len(gauges)))
    fit = _StaticFit(recs, tables, positions, 1.8, 60, 500)
    ys = [2.1, 5.7, 3.3]
    coef, rss = fit.solve(ys)
    A = np.zeros((fit.b.size, coef.size))
    c = 0
    for k, y in enumerate(ys):
        lo, rows = fit.block(k, y)
        A[lo:lo + rows.shape[0], c:c + rows.shape[1]] = rows
        c += rows.shape[1]
    want, *_ = np.linalg.lstsq(A, fit.b, rcond=None)
    assert coef == pytest.approx(want, rel=1e-6, abs=1e-9 * np.abs(want).max())
    r = A @ want - fit.b
    assert rss == pytest.approx(float(r @ r), rel=1e-8)


def test_static_fit_blocks_are_the_smoothed_columns(installation, model):
    """A block (each vehicle's design folded once, times the tables' line at y) is the smoothing of
    the influence columns times the load bases at that y, as the fit defines it, to rounding; also
    for a truck already on the span when the window opens (the smoothing's edge) and one leaving
    as it closes."""
    gauges = [installation.station(n) for n in installation.weigh_stations]
    tables = response_tables(model, gauges, "strain")
    time = np.arange(0.0, 3.0, 0.002)
    trucks = draw_trucks(3, seed=5)
    positions = [(time - t0)[:, None] * t.speed_m_s - np.concatenate([[0.0], np.cumsum(t.spacings_m)])[None, :]
                 for t, t0 in zip(trucks, (-0.2, 0.6, 2.5))]
    recs = np.random.default_rng(0).normal(0.0, 1e-6, (time.size, len(gauges)))
    fit = _StaticFit(recs, tables, positions, 1.8, 55, 500)
    assert fit.bands[0][0] == 0 and fit.bands[2][1] == time.size  # cut by the window at both ends
    for k in range(3):
        for y in (0.9, 2.03, 4.4, 6.77, 8.1):
            cols = tables.columns(fit.positions[k], y, 1.8)  # (n_s, n_t, n_axles)
            cols = np.concatenate([cols[:, :, a, None] * basis[None] for a, basis in enumerate(fit.bases[k])], axis=2)
            n_s, n_t, n_c = cols.shape
            first = fit.bands[k][0] // fit.step
            want = fit.smooth(cols.transpose(1, 0, 2).reshape(n_t, n_s * n_c)).reshape(-1, n_s, n_c)
            want = want[:fit.n_out - first].reshape(-1, n_c)
            lo, got = fit.block(k, y)
            assert lo == first * n_s and got.shape == want.shape
            assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def test_response_tables_interpolate_the_influence_surfaces(installation, model):
    stations = [installation.station(n) for n in ("G1", "G4", "E2")]
    tables = response_tables(model, stations, "strain")
    rng = np.random.default_rng(4)
    x, y = rng.uniform(0.0, 12.0, 400), rng.uniform(0.0, 8.0, 400)
    for k, st in enumerate(stations):
        surface = influence_surface(model, st, "strain", "static")
        want = surface(x, y)
        got = np.array([tables.wheel(x[i:i + 1], y[i])[0, k] for i in range(x.size)])
        assert np.max(np.abs(got - want)) < 0.003 * np.max(np.abs(want))
    assert response_tables(model, stations, "strain") is tables  # cached


def test_lane_bands_split_the_deck_between_lanes():
    assert lane_bands([2.0, 6.0], 8.0, margin_m=0.0) == [(0.0, 4.0), (4.0, 8.0)]
    assert lane_bands([6.0, 2.0, 4.0], 8.0, margin_m=0.5) == [(4.5, 8.5), (-0.5, 3.5), (2.5, 5.5)]


def test_quasi_static_takes_the_bridge_vibration_out(installation, model):
    """The records less the inertia and damping responses estimated from the three accelerometers
    are close to the quasi-static response of the true (bouncing) axle forces: the difference falls
    more than fifteenfold on the mid-span gauges (measured 20-35×), fivefold on the entry gauges (8-17×)."""
    truck = draw_trucks(1, seed=3)[0]
    names = list(installation.weigh_stations) + ["E1", "E2"]
    stations = [installation.station(n) for n in names]
    res = simulate(model, [truck.core_vehicle()], RoughnessSpec(phi0_m3=roughness_coefficient("average"), seed=2),
                   installation.stations, SolverSettings(free_vibration_s=1.0))
    tables = response_tables(model, stations, "strain")
    static = np.zeros((res.time_s.size, len(names)))
    for ax, path in zip(res.axles, axle_paths([truck.core_vehicle()], res.time_s)):
        static += ax.true_force_n[:, None] * tables.axle(path.position_x_m, truck.lateral_position_m, 1.8)
    rec = np.stack([res.stations[n].strain for n in names], axis=1)
    acc = np.stack([res.stations[n].acceleration_m_s2 for n in installation.accelerometers], axis=1)
    qs = quasi_static(rec, float(res.time_s[1]), model, stations, "strain", acc,
                      [installation.station(n) for n in installation.accelerometers])
    before = np.sqrt(np.mean((rec - static) ** 2, axis=0))
    after = np.sqrt(np.mean((qs - static) ** 2, axis=0))
    assert np.all(after[:7] < before[:7] / 15) and np.all(after[7:] < before[7:] / 5)
