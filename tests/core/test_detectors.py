"""Axle detectors: hit times, and speed/acceleration/spacings estimated from them."""
import math

import numpy as np
import pytest

from core.errors import CaseError
from core.field.detectors import DetectorSpec, estimate, expected_speed_error, simulate_hits
from core.vehicles.vehicle import DEFAULT_TRUCK, RigidBodyVehicle


def _truck(speed=20.0, acc=0.0, spacings=(4.2, 1.3)):
    params = dict(DEFAULT_TRUCK, axle_spacings_m=spacings)
    return RigidBodyVehicle(speed_m_s=speed, acceleration_m_s2=acc, start_position_m=-20.0, **params)


def test_exact_hits_give_exact_kinematics():
    v = _truck(speed=17.0, acc=0.8)
    est = estimate(simulate_hits([v], DetectorSpec(positions_m=(-12.0, -6.0, 0.0), resolution_s=0.0))[0])
    assert est.speed_at(0.0) == pytest.approx(17.0, rel=1e-9)
    assert est.acceleration_m_s2 == pytest.approx(0.8, rel=1e-9)
    np.testing.assert_allclose(est.spacings_m, [4.2, 1.3], atol=1e-9)
    t = np.linspace(0.0, 2.5, 11)
    truth = v.front_position_m(t)[:, None] - np.array([0.0, 4.2, 5.5])[None, :]
    np.testing.assert_allclose(est.positions(t), truth, atol=1e-8)


@pytest.mark.parametrize("resolution", [0.001, 0.005])
def test_resolution_limits_the_estimates(resolution):
    # Detector distances and speed incommensurate with the resolution, 25 sub-sample phases of the hits.
    speed, positions = 19.37, (-10.0, -5.3, 0.7)
    span = positions[-1] - positions[0]
    # Worst case: the first and last hits rounded half a step in opposite directions.
    worst_v = speed**2 * resolution / span
    sigma_v = expected_speed_error(speed, positions, resolution) / math.sqrt(3)  # three axles share v
    errors_v = []
    for start in np.linspace(-20.0, -19.0, 25):
        v = RigidBodyVehicle(speed_m_s=speed, start_position_m=start, **DEFAULT_TRUCK)
        # Two detectors: constant speed assumed (acceleration not observable).
        est2 = estimate(simulate_hits([v], DetectorSpec(positions_m=positions[::2], resolution_s=resolution))[0])
        assert est2.acceleration_m_s2 == 0.0
        assert abs(est2.speed_m_s - speed) <= worst_v
        est = estimate(simulate_hits([v], DetectorSpec(positions_m=positions, resolution_s=resolution))[0])
        errors_v.append(est.speed_at(est.t_ref_s) - speed)
        # A spacing is the difference of two axles' hits: off by at most v·resolution.
        assert np.all(np.abs(est.spacings_m - [4.2, 1.3]) <= speed * resolution)
        assert np.all(np.abs(est2.spacings_m - [4.2, 1.3]) <= speed * resolution)
    errors_v = np.array(errors_v)
    assert np.max(np.abs(errors_v)) <= worst_v
    assert np.sqrt(np.mean(errors_v**2)) <= 2.0 * sigma_v  # rounding as uniform noise of variance s²/12


def test_jitter_is_seeded():
    v = _truck()
    a = simulate_hits([v], DetectorSpec(positions_m=(-5.0, 0.0), resolution_s=0.0, jitter_s=1e-3, seed=2))[0]
    b = simulate_hits([v], DetectorSpec(positions_m=(-5.0, 0.0), resolution_s=0.0, jitter_s=1e-3, seed=2))[0]
    c = simulate_hits([v], DetectorSpec(positions_m=(-5.0, 0.0), resolution_s=0.0, jitter_s=1e-3, seed=3))[0]
    np.testing.assert_array_equal(a.times_s, b.times_s)
    assert not np.allclose(a.times_s, c.times_s)


def test_bad_specs():
    with pytest.raises(CaseError, match="at least two"):
        DetectorSpec(positions_m=(0.0,))
    with pytest.raises(CaseError, match="distinct"):
        DetectorSpec(positions_m=(1.0, 1.0))
    with pytest.raises(CaseError, match="resolution"):
        DetectorSpec(positions_m=(0.0, 1.0), resolution_s=-1.0)
