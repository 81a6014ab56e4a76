"""Axles and speed from the records (core.wim.record_axles): constructed records that failed.

The records are built by ``build_record`` of ``test_wim_events.py`` (the engine's simulation of
each cluster of vehicles, noise, offsets and drift added), as in ``test_wim_axles.py``.
"""
from __future__ import annotations

import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from core.vehicles.traffic import LANES_Y_M, core_vehicle, truck_vehicle
from core.wim.events import find_vehicles

records = SimpleNamespace(**runpy.run_path(str(Path(__file__).with_name("test_wim_events.py")),
                                           run_name="wim_test_records"))


def _truck(loads_kn, spacings_m, speed_m_s: float, lane: int, arrival_s: float, wander_m: float = 0.1):
    """A truck of ``lane`` whose front axle is at x = 0 at ``arrival_s`` of its cluster's clock."""
    v = truck_vehicle(np.asarray(loads_kn) * 1e3, spacings_m, speed_m_s, LANES_Y_M[lane] + wander_m,
                      start_position_m=-speed_m_s * arrival_s)
    return core_vehicle(v), "truck", lane


@pytest.fixture(scope="module")
def fast_tridem_then_slow_truck():
    """Lane 0: a 5-axle truck with a tridem (1.31 m) at 26.6 m/s, a 3-axle truck at 13.7 m/s
    arriving 2.15 s after it (both in one event window). As on the stream study's seed 4 (t = 231 s),
    where the lane's entries, searched as one vehicle, got a speed between the two (14 m/s): the
    tridem's entries, 0.05 s apart, were merged as closer than 1 m at that speed and its axles fitted
    light and dropped; the truck was found with 2 axles (then 4, 1.3 m off, with the speed right).
    Found now with its 5 axles, the speed within 2 % and the wheelbase within 0.15 m (the tridem's
    middle axle within 0.3 m: 0.21 m off on the clean record, 0.26 m with noise, a limit)."""
    inst = records.default_installation("records")
    cluster = [_truck((68, 105, 61, 61, 60), (3.94, 7.47, 1.31, 1.31), 26.6, 0, 0.4),
               _truck((79, 102, 98), (4.59, 1.35), 13.7, 0, 2.55)]
    return inst, records.build_record(inst, [(1.0, cluster, 1)], 8.0, road="good")


@pytest.mark.parametrize("which", ["clean", "record"])
def test_two_trucks_of_a_lane_at_different_speeds_keep_their_axles(fast_tridem_then_slow_truck, which):
    inst, built = fast_tridem_then_slow_truck
    found = [v for e in find_vehicles(getattr(built, which), inst) for v in e.vehicles if v.kind == "truck"]
    assert len(found) == 2
    for v, t in zip(sorted(found, key=lambda v: v.arrival_s), built.truth):
        assert v.n_axles == len(t.spacings_m) + 1
        assert abs(v.speed_m_s / t.speed_m_s - 1) < 0.02
        assert abs(sum(v.spacings_m) - sum(t.spacings_m)) < 0.15  # the wheelbase
        assert np.all(np.abs(np.array(v.spacings_m) - t.spacings_m) < 0.3)  # a tridem's middle axle: 0.2-0.26 m off


def test_the_records_fit_columns_are_the_response_tables():
    """The records fit's columns (its axle lines interpolated over each trial's band of samples)
    and their x and y derivatives equal ResponseTables.columns of the same axle positions, times
    the stations' weights, for trials on, across and off the span (10 random ones)."""
    from core.bridge.cache import modal_model
    from core.wim.lateral import response_tables
    from core.wim.record_fit import RecordsFit

    inst = records.default_installation("records")
    names = list(inst.weigh_stations) + [n for n in inst.axle_stations if n not in inst.weigh_stations]
    tables = response_tables(modal_model(inst.bridge), [inst.station(n) for n in names], inst.response)
    rng = np.random.default_rng(3)
    fit = RecordsFit(rng.standard_normal((1500, len(names))), 0.002, tables, 1.8, {0: len(names) - 2, 1: len(names) - 1},
                     step=2)
    for _ in range(10):
        trial = {"lane": int(rng.integers(2)), "y": float(rng.uniform(0.5, 7.5)), "v": float(rng.uniform(5.0, 35.0)),
                 "t": float(rng.uniform(-1.0, 2.5)), "s": list(rng.uniform(1.0, 8.0, int(rng.integers(1, 5))))}
        arrival, offsets = fit.offsets(trial)
        x = (fit.time - arrival)[:, None] * trial["v"] - offsets[None, :]
        expected = [(c * fit.weights[:, None, None]).reshape(fit.n_s * fit.n_t, -1)
                    for c in tables.columns(x, trial["y"], 1.8, derivatives=True)]
        for got, want in zip(fit.columns(trial, derivatives=True), expected):
            assert got.shape == want.shape
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(np.abs(want).max(), 1e-300))
        np.testing.assert_allclose(fit.columns(trial), expected[0], rtol=0, atol=1e-12 * max(np.abs(expected[0]).max(), 1e-300))


def test_a_light_tridem_whose_middle_entry_is_hidden_keeps_its_three_axles():
    """Lane 1: an empty 5-axle truck (26 kN on each tridem axle), as on the stream study's seed 6
    (t = 105.2 s and 378.1 s) and seed 3 (t = 501.2 s): the slope of the tridem's first axle's
    entry response, falling by then, hid the middle axle's entry; the fit took the group as two
    axles about 2 m apart (here 2.06 m: 4 axles found). Tried as three (the middle one added and
    refined) the residual falls by 0.6-2 % on those windows; found now with its 5 axles and
    spacings within 0.15 m. A rear pair about 2 m apart that is one (a 4-axle truck, 2.2 m) stays
    two: the added middle axle is fitted negative."""
    inst = records.default_installation("records")
    tridem = records.build_record(inst, [(1.0, [_truck((26, 49, 26, 26, 26), (3.55, 7.23, 1.31, 1.31), 18.3, 1, 0.5,
                                                       wander_m=-0.04)], 1)], 6.0, seed=1, road="good")
    pair = records.build_record(inst, [(1.0, [_truck((60, 100, 80, 80), (3.6, 7.0, 2.2), 20.0, 0, 0.5)], 5)], 6.0,
                                road="good")
    for built in (tridem, pair):
        (v,) = [v for e in find_vehicles(built.record, inst) for v in e.vehicles if v.kind == "truck"]
        (t,) = built.truth
        assert v.n_axles == len(t.spacings_m) + 1
        assert np.all(np.abs(np.array(v.spacings_m) - t.spacings_m) < 0.15)
        assert abs(v.speed_m_s / t.speed_m_s - 1) < 0.02


def test_the_speed_search_picks_the_speed_a_fit_at_each_speed_picks():
    """RecordsFit.best_speed (the trial's columns built for a whole grid of speeds at once, the
    normal equations by blocks) returns the speed the same coarse-to-fine grid gives when each
    speed is scored by a plain least-squares fit of every trial (RecordsFit.solve): for trials
    given by their entry peaks and by arrival and spacings, with another vehicle held or alone,
    on records of two trucks with noise."""
    from core.bridge.cache import modal_model
    from core.wim.lateral import response_tables
    from core.wim.record_fit import SPEED_STEP_COARSE, SPEED_STEP_FINE, RecordsFit

    inst = records.default_installation("records")
    names = list(inst.weigh_stations) + [n for n in inst.axle_stations if n not in inst.weigh_stations]
    tables = response_tables(modal_model(inst.bridge), [inst.station(n) for n in names], inst.response)
    rng = np.random.default_rng(5)
    time = np.arange(2000) * 0.002
    signal = np.zeros((time.size, len(names)))
    for (t0, v, y, offsets, loads) in [(0.3, 17.0, 1.9, [0.0, 3.6, 10.6, 11.9], [60e3, 100e3, 80e3, 80e3]),
                                       (1.1, 23.0, 5.4, [0.0, 4.2, 5.5], [70e3, 90e3, 90e3])]:
        x = (time - t0)[:, None] * v - np.asarray(offsets)[None, :]
        signal += np.einsum("sta,a->ts", tables.columns(x, y, 1.8), np.asarray(loads))
    signal += 0.02 * np.abs(signal).max() * rng.standard_normal(signal.shape)
    fit = RecordsFit(signal, 0.002, tables, 1.8, {0: len(names) - 2, 1: len(names) - 1}, step=4)
    truck = {"lane": 0, "y": 1.9, "t": 0.31, "s": [3.5, 7.1, 1.3], "v": 15.0}
    other = {"lane": 1, "y": 5.4, "t": 1.12, "s": [4.2, 1.3], "v": 22.0}
    peaks = {"lane": 1, "y": 5.4, "peaks": np.array([1.2, 1.38, 1.44]), "heights": np.ones(3), "v": 20.0}
    speed_range = (2.0, 50.0)

    def reference(trials, k):
        def score(v):
            return fit.solve([dict(tr, v=float(v)) if i == k else tr for i, tr in enumerate(trials)])
        step = SPEED_STEP_COARSE
        grid = np.exp(np.arange(np.log(speed_range[0]), np.log(speed_range[1]) + 1e-12, step))
        while True:
            best = float(grid[int(np.argmin([score(v) for v in grid]))])
            if step <= SPEED_STEP_FINE * 1.0001:
                return best
            grid = best * np.exp(np.arange(-step, step + 1e-12, step / 5))
            grid = grid[(grid >= speed_range[0]) & (grid <= speed_range[1])]
            step /= 5

    for trials, k in [([truck, other], 0), ([truck, other], 1), ([truck], 0), ([truck, peaks], 1), ([peaks], 0)]:
        got = fit.best_speed(trials, k, speed_range)
        assert got == pytest.approx(reference(trials, k), rel=1e-12)
    assert abs(fit.best_speed([truck, other], 0, speed_range) / 17.0 - 1) < 0.02  # the truck's own speed
