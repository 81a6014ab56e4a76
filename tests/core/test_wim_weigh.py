"""Weighing an event (core.wim.weigh): the 95 % intervals' coverage on records with known noise,
axle groups, and side-by-side trucks weighed together as two vehicles.

Coverage: the influence matrix of a 3-axle truck at 15 m/s over the paper's slab, seven strain
gauges across mid-span, 500 Hz; constant axle loads (so the static truth is exact) plus noise of
0.2 µε RMS, white or AR(1)-correlated, 300 realisations each (seed 1). The share of realisations
whose interval holds the true load is compared with 95 %: for white noise within three binomial
standard deviations of the sample; for correlated noise (ρ = 0.8 per sample) the pre-whitened HAC
interval under-covers slightly on a record this short (about 600 informative samples), so the
bound is looser, and the ordinary least-squares interval, which treats the samples as independent,
is shown to fail (that is what the HAC estimate is for). Beyond the pre-whitening filter's cap
(``MAX_PREWHITEN_ROOT`` = 0.9) the interval under-covers more: 0.82–0.87 at ρ = 0.9 (0.71–0.76
with a cap of 0.82).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core import (
    IdentificationSettings,
    Measurements,
    Station,
    build_problem,
    modal_model,
    presets,
)
from core.vehicles.kinematics import AxlePath, axle_paths
from core.wim.record import StreamRecord
from core.wim.weigh import (
    MAX_PREWHITEN_ROOT_SUMS,
    Z95,
    EventVehicle,
    axle_groups,
    model_scale_covariance,
    static_covariance,
    static_covariances,
    weigh_event,
)

W_TRUE = np.array([60e3, 90e3, 90e3])
N_REAL = 300


@pytest.fixture(scope="module")
def slab():
    return modal_model(presets.paper_slab())


@pytest.fixture(scope="module")
def gauges():
    return [Station(f"G{i}", 6.0, float(i)) for i in range(1, 8)]


@pytest.fixture(scope="module")
def problem(slab, gauges):
    fs, v = 500.0, 15.0
    t = np.arange(0.0, (12.0 + 10.0) / v, 1.0 / fs)
    offsets = (0.0, 4.5, 5.8)
    paths = [AxlePath(0, a, v * t - 1.0 - off, (1.0, 3.0)) for a, off in enumerate(offsets)]
    s = IdentificationSettings(response="strain", stations=tuple(g.name for g in gauges), inertia="none",
                               method="moses")
    meas = Measurements(time_s=t, responses={g.name: np.zeros_like(t) for g in gauges})
    return build_problem(slab, gauges, meas, paths, s)


def _coverage(problem, rho: float, seed: int = 1):
    clean = np.einsum("tsa,a->ts", problem.H * problem.on[:, None, :], W_TRUE)
    sigma = 0.2e-6 / problem.h_scale
    rng = np.random.default_rng(seed)
    A = (problem.H * problem.on[:, None, :]).reshape(-1, 3)
    hac, ols = np.zeros(3), np.zeros(3)
    for _ in range(N_REAL):
        e = rng.standard_normal(clean.shape)
        for i in range(1, e.shape[0]) if rho else ():
            e[i] = rho * e[i - 1] + math.sqrt(1.0 - rho ** 2) * e[i]
        R = clean + sigma * e
        W, C = static_covariance(replace(problem, R=R))
        hac += np.abs(W - W_TRUE) <= 1.96 * np.sqrt(np.diag(C))
        r = R.reshape(-1) - A @ W
        C_ols = np.linalg.inv(A.T @ A) * (r @ r) / (A.shape[0] - 3)
        ols += np.abs(W - W_TRUE) <= 1.96 * np.sqrt(np.diag(C_ols))
    return hac / N_REAL, ols / N_REAL


def test_intervals_cover_95_percent_with_white_noise(problem):
    hac, _ = _coverage(problem, 0.0)
    spread = 3.0 * math.sqrt(0.95 * 0.05 / N_REAL)
    assert np.all(np.abs(hac - 0.95) <= spread), hac


def test_intervals_stay_honest_with_correlated_noise_where_least_squares_is_not(problem):
    hac, ols = _coverage(problem, 0.8)
    assert np.all(ols < 0.6), ols  # independent samples assumed: the interval is far too narrow
    assert np.all((hac >= 0.85) & (hac <= 0.99)), hac  # measured 0.88, 0.92, 0.91 (seed 1)


def test_axle_groups_follow_the_spacings():
    assert axle_groups([3.6, 1.3, 1.3]) == ((0,), (1, 2, 3))
    assert axle_groups([4.0]) == ((0,), (1,))
    assert axle_groups([3.2, 1.3, 6.0, 1.3, 1.3]) == ((0,), (1, 2), (3, 4, 5))


@pytest.fixture(scope="module")
def side_by_side(slab):
    """Two 2-axle moving-force trucks side by side (lanes y = 2 and 6 m), exact paths, clean records."""
    from core import MovingForce, SolverSettings, simulate

    gauges = [Station(f"G{i}", 6.0, float(i)) for i in range(1, 8)]
    loads = [(50e3, 80e3), (40e3, 70e3)]
    vehicles = []
    for (front, rear), y, x0 in zip(loads, (2.0, 6.0), (-1.0, -2.0)):
        # a 2-axle truck as two forces 4 m apart, each shared by two wheels 1.8 m apart
        vehicles += [MovingForce(load_n=front, speed_m_s=15.0, lateral_position_m=y, start_position_m=x0, track_m=1.8),
                     MovingForce(load_n=rear, speed_m_s=15.0, lateral_position_m=y, start_position_m=x0 - 4.0,
                                 track_m=1.8)]
    res = simulate(slab, vehicles, None, gauges, SolverSettings(time_step_s=0.001))
    record = StreamRecord(t0_s=0.0, dt_s=float(res.time_s[1] - res.time_s[0]),
                          channels={f"{g.name}.strain": res.stations[g.name].strain for g in gauges})
    paths = axle_paths(vehicles, res.time_s)
    events = [EventVehicle(paths=(replace(paths[0], vehicle=0), replace(paths[1], vehicle=0, axle=1)),
                           axle_spacings_m=(4.0,)),
              EventVehicle(paths=(replace(paths[2], vehicle=1), replace(paths[3], vehicle=1, axle=1)),
                           axle_spacings_m=(4.0,))]
    return gauges, record, events, loads


def test_side_by_side_trucks_are_weighed_as_two_vehicles(slab, side_by_side):
    gauges, record, events, loads = side_by_side
    out = weigh_event(slab, gauges, record, events, response="strain", weigh_stations=[g.name for g in gauges])
    assert len(out.vehicles) == 2
    for veh, truth in zip(out.vehicles, loads):
        np.testing.assert_allclose(veh.axle_loads_n, truth, rtol=0.02)
        assert veh.gross_weight_n == pytest.approx(sum(truth), rel=0.01)
        assert veh.groups == ((0,), (1,))
        low, high = veh.gross_weight_interval_n
        assert low <= veh.gross_weight_n <= high
        assert np.all(np.isfinite(veh.forces_n[:, record.n_samples // 2]))


def test_an_event_with_more_axles_on_the_span_than_gauges_is_weighed_by_moses(slab, side_by_side):
    """Four axles on the span at once and three gauges: the time-varying forces are not determined,
    so the event's static weights come from Moses' method, with a warning, not a refusal."""
    gauges, record, events, loads = side_by_side
    three = [g.name for g in gauges[1::3]]
    out = weigh_event(slab, gauges, record, events, response="strain", weigh_stations=three)
    assert out.method == "moses"
    assert any("Moses' method alone" in w and "under-determined" in w for w in out.warnings)
    for veh, truth in zip(out.vehicles, loads):
        assert veh.gross_weight_n == pytest.approx(sum(truth), rel=0.01)
        np.testing.assert_allclose(veh.moses_axle_loads_n, veh.axle_loads_n)


def test_sums_of_axles_take_their_own_cap_and_the_model_scale_is_common_to_all_axles(slab, side_by_side):
    """Axle intervals from the covariance capped at MAX_PREWHITEN_ROOT, sums' from the one capped at
    MAX_PREWHITEN_ROOT_SUMS (the same for now); a model scale uncertainty u adds (u·W_a)² to an axle's
    variance and (u·gross)² to the gross weight's (a scale error moves every axle alike), not Σ (u·W_a)²."""
    w = np.array([50e3, 80e3, 40e3])
    S = model_scale_covariance(w, 0.02)
    assert S.sum() == pytest.approx((0.02 * w.sum()) ** 2) and np.diag(S) == pytest.approx((0.02 * w) ** 2)
    gauges, record, events, _ = side_by_side
    rng = np.random.default_rng(3)

    def red(n):  # AR(1) noise, ρ = 0.95 per sample: the fitted filter's root above both caps
        e = rng.standard_normal(n)
        for i in range(1, n):
            e[i] = 0.95 * e[i - 1] + math.sqrt(1.0 - 0.95 ** 2) * e[i]
        return 2e-6 * e

    noisy = replace(record, channels={k: v + red(v.size) for k, v in record.channels.items()})
    names = [g.name for g in gauges]
    plain = weigh_event(slab, gauges, noisy, events, response="strain", weigh_stations=names)
    scaled = weigh_event(slab, gauges, noisy, events, response="strain", weigh_stations=names, model_uncertainty=0.02)

    def var(iv):
        return ((iv[1] - iv[0]) / (2.0 * Z95)) ** 2

    for a, b in zip(plain.vehicles, scaled.vehicles):
        assert var(b.gross_weight_interval_n) - var(a.gross_weight_interval_n) == pytest.approx(
            (0.02 * a.gross_weight_n) ** 2, rel=1e-6)
        for k in range(2):
            assert var(b.axle_load_interval_n[k]) - var(a.axle_load_interval_n[k]) == pytest.approx(
                (0.02 * a.axle_loads_n[k]) ** 2, rel=1e-6)
    # the widths come from the two caps: the axles' from the first covariance, the gross from the second
    from core.identification import IdentificationSettings, Measurements, build_problem

    t = noisy.time_s()
    meas = Measurements(time_s=t, responses={n: np.asarray(noisy.channels[f"{n}.strain"]) for n in names})
    paths = [replace(p, vehicle=iv) for iv, veh in enumerate(events) for p in veh.paths]
    settings = IdentificationSettings(response="strain", stations=tuple(names), method="crossing", inertia="none")
    problem = build_problem(slab, gauges, meas, paths, replace(settings, influence="static"))
    _, C, C_sums = static_covariances(problem)
    assert np.allclose(C, static_covariance(problem)[1]) and np.allclose(C_sums, static_covariance(
        problem, MAX_PREWHITEN_ROOT_SUMS)[1])
    # the cap matters on such noise (not in one direction: a more strongly capped filter leaves wider
    # innovations)
    lower = static_covariance(problem, 0.82)[1]
    assert abs(lower[:2, :2].sum() - C[:2, :2].sum()) > 0.05 * C[:2, :2].sum()
