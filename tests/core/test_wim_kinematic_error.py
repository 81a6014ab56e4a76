"""The weights' intervals when the kinematics come from the records (core.wim.kinematic_error).

A constructed record: a 2-axle truck (60 and 90 kN, 4.2 m apart, wheels 1.8 m apart, 2.3 m from
the edge) at 15 m/s over the paper's slab, seven strain gauges across mid-span, 200 Hz; the
records are the model's own response to it (constant loads: the static truth is exact) plus white
noise of 0.5 µε. In each of 80 realisations (seed 3) the truck's arrival, speed, spacing and
lateral position are estimated from that realisation's records by nonlinear least squares (the
loads projected out), as the weighing without detectors does, and the weights are fitted at the
estimate: their spread over the realisations is then the noise's part plus the kinematics' error,
a known amount. The interval with the kinematics' columns must match that spread, the one without
(what a vehicle timed by detectors gets) is narrower than it (and is what it was before the
kinematics were counted).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from core import (
    IdentificationSettings,
    Measurements,
    Station,
    build_problem,
    modal_model,
    presets,
)
from core.vehicles.kinematics import AxlePath
from core.wim.kinematic_error import (
    influence_derivatives,
    kinematic_columns,
    vehicle_speed,
)
from core.wim.record import StreamRecord
from core.wim.weigh import Z95, EventVehicle, static_covariances, weigh_event

W_TRUE = np.array([60e3, 90e3])
THETA_TRUE = np.array([0.1, 15.0, 4.2, 2.3])  # arrival (s), speed (m/s), spacing (m), lateral position (m)
FS, NOISE, N_REAL = 200.0, 0.5e-6, 80


@pytest.fixture(scope="module")
def setup():
    slab = modal_model(presets.paper_slab())
    gauges = [Station(f"G{i}", 6.0, float(i)) for i in range(1, 8)]
    t = np.arange(0.0, 1.6, 1.0 / FS)
    settings = IdentificationSettings(response="strain", stations=tuple(g.name for g in gauges), inertia="none",
                                      method="moses")
    return slab, gauges, t, settings


def _paths(theta, t):
    t0, v, spacing, y = theta
    return [AxlePath(0, a, v * (t - t0) - off, (y - 0.9, y + 0.9)) for a, off in enumerate((0.0, spacing))]


def _problem(setup, theta, records=None):
    slab, gauges, t, settings = setup
    responses = {g.name: (np.zeros_like(t) if records is None else records[:, k]) for k, g in enumerate(gauges)}
    return build_problem(slab, gauges, Measurements(time_s=t, responses=responses), _paths(theta, t), settings)


def _columns(setup, problem, theta):
    slab, gauges, t, settings = setup
    meas = Measurements(time_s=t, responses={g.name: problem.R[:, k] * problem.h_scale for k, g in enumerate(gauges)})
    paths = _paths(theta, t)
    d_x, d_y = influence_derivatives(lambda p: build_problem(slab, gauges, meas, p, settings), paths, problem.h_scale)
    front = np.asarray(paths[0].position_x_m)
    return lambda W: kinematic_columns(d_x, d_y, W, [[0, 1]], [front], [vehicle_speed(front, t)])


def _fit_kinematics(setup, records):
    """Arrival, speed, spacing and lateral position by least squares of the records (loads projected out)."""
    def residual(theta):
        p = _problem(setup, theta)
        A = (p.H * p.on[:, None, :]).reshape(-1, 2) * p.h_scale
        w = np.linalg.lstsq(A, records.ravel(), rcond=None)[0]
        return (A @ w - records.ravel()) / NOISE

    return least_squares(residual, THETA_TRUE + [0.002, 0.05, 0.02, 0.02], x_scale=[0.002, 0.05, 0.02, 0.05],
                         diff_step=1e-4, xtol=1e-8).x


@pytest.fixture(scope="module")
def realisations(setup):
    clean = np.einsum("tsa,a->ts", _problem(setup, THETA_TRUE).H * _problem(setup, THETA_TRUE).on[:, None, :],
                      W_TRUE) * _problem(setup, THETA_TRUE).h_scale
    rng = np.random.default_rng(3)
    W, sd_det, sd_rec, gross_det, gross_rec, thetas = [], [], [], [], [], []
    for _ in range(N_REAL):
        records = clean + NOISE * rng.standard_normal(clean.shape)
        theta = _fit_kinematics(setup, records)
        problem = _problem(setup, theta, records)
        w, c_det, _ = static_covariances(problem)
        w_rec, c_rec, _ = static_covariances(problem, _columns(setup, problem, theta))
        assert np.array_equal(w, w_rec)
        W.append(w)
        thetas.append(theta)
        sd_det.append(np.sqrt(np.diag(c_det)))
        sd_rec.append(np.sqrt(np.diag(c_rec)))
        gross_det.append(np.sqrt(c_det.sum()))
        gross_rec.append(np.sqrt(c_rec.sum()))
    return tuple(np.array(x) for x in (W, sd_det, sd_rec, gross_det, gross_rec, thetas))


def test_the_kinematics_estimated_from_the_records_are_off_by_a_real_amount(realisations):
    thetas = realisations[5]
    spread = thetas.std(axis=0)
    # measured (seed 3): speed 0.062 m/s (0.4 %), arrival 1.8 ms, spacing 0.032 m, lateral position 0.020 m
    assert 0.02 < spread[1] < 0.2 and 2e-4 < spread[0] < 5e-3 and 5e-3 < spread[2] < 0.1 and 5e-3 < spread[3] < 0.1
    assert np.all(np.abs(thetas.mean(axis=0) - THETA_TRUE) < 4.0 * spread / np.sqrt(N_REAL))  # unbiased


def test_the_interval_widens_by_the_kinematics_error(realisations):
    """The interval with the kinematics' columns matches the weights' spread (their error with the
    kinematics estimated, a known amount); without them it is narrower than that spread."""
    W, sd_det, sd_rec, gross_det, gross_rec, _ = realisations
    spread, gross_spread = W.std(axis=0), W.sum(axis=1).std()
    # measured (seed 3): the axles' spread 461 / 425 N, the intervals' σ 480 / 442 N with the
    # kinematics' columns, 248 / 246 N without; gross 563 N, 579 and 245 N; the gross interval
    # holds the truth in 96 % of the realisations with them, 53 % without
    np.testing.assert_allclose(sd_rec.mean(axis=0), spread, rtol=0.2)
    assert gross_rec.mean() == pytest.approx(gross_spread, rel=0.2)
    assert np.all(sd_det.mean(axis=0) < 0.85 * spread)
    assert gross_det.mean() < 0.75 * gross_spread
    inside = np.abs(W.sum(axis=1) - W_TRUE.sum()) <= Z95 * gross_rec
    assert 0.85 <= inside.mean() <= 1.0, inside.mean()


def test_weigh_event_widens_only_a_vehicle_whose_kinematics_are_from_the_records(setup):
    """Through weigh_event: the same record weighed with the truck marked as timed from the
    records and as timed by detectors; the latter's interval is the HAC one of the weights alone."""
    slab, gauges, t, _ = setup
    rng = np.random.default_rng(5)
    p = _problem(setup, THETA_TRUE)
    records = np.einsum("tsa,a->ts", p.H * p.on[:, None, :], W_TRUE) * p.h_scale
    records = records + NOISE * rng.standard_normal(records.shape)
    record = StreamRecord(t0_s=0.0, dt_s=1.0 / FS, channels={f"{g.name}.strain": records[:, k]
                                                               for k, g in enumerate(gauges)})
    names = [g.name for g in gauges]
    paths = tuple(_paths(THETA_TRUE, t))
    out = {}
    for flag in (False, True):
        ev = EventVehicle(paths=paths, axle_spacings_m=(4.2,), kinematics_from_records=flag)
        out[flag] = weigh_event(slab, gauges, record, [ev], response="strain", weigh_stations=names).vehicles[0]
    det, rec = out[False], out[True]
    np.testing.assert_array_equal(det.axle_loads_n, rec.axle_loads_n)
    # the detectors' interval: the weights' own HAC covariance, as before the kinematics were counted
    _, c, c_sums = static_covariances(_problem(setup, THETA_TRUE, records))
    half = 0.5 * (det.gross_weight_interval_n[1] - det.gross_weight_interval_n[0])
    assert half == pytest.approx(Z95 * np.sqrt(c_sums.sum()), rel=1e-9)
    np.testing.assert_allclose(det.std_n, np.sqrt(np.diag(c)), rtol=1e-9)
    half_rec = 0.5 * (rec.gross_weight_interval_n[1] - rec.gross_weight_interval_n[0])
    assert half_rec > 1.2 * half
    assert np.all(rec.std_n > det.std_n)
