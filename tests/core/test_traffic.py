"""The truck population: reproducible, exact static axle loads, documented configurations."""
import numpy as np
import pytest

from core.vehicles import traffic
from core.vehicles.kinematics import max_axles_on_span


def _core_vehicle(v: dict):
    return traffic.core_vehicle(v)


def test_seeded_and_reproducible():
    a = [t.to_dict() for t in traffic.draw_trucks(20, seed=3)]
    b = [t.to_dict() for t in traffic.draw_trucks(20, seed=3)]
    c = [t.to_dict() for t in traffic.draw_trucks(20, seed=4)]
    assert a == b and a != c


def test_static_axle_loads_are_the_drawn_ones():
    # The vehicle's own static equilibrium (bounce, pitch, unsprung masses) gives the drawn loads.
    for t in traffic.draw_trucks(12, seed=11):
        loads = _core_vehicle(t.vehicle).linear_model().static_loads_n
        np.testing.assert_allclose(loads, t.axle_loads_n, rtol=1e-9)
        assert len(t.axle_loads_n) == traffic.BY_CODE[t.configuration].n_axles


def test_population_statistics():
    trucks = traffic.draw_trucks(2000, seed=1)
    codes = [t.configuration for t in trucks]
    # Configuration shares as documented (binomial σ ≈ 1 % at n = 2000).
    assert codes.count("113") / 2000 == pytest.approx(0.45, abs=0.035)
    assert codes.count("11") / 2000 == pytest.approx(0.20, abs=0.03)
    five = [t for t in trucks if t.configuration == "113"]
    gvw_t = np.array([t.gross_weight_n for t in five]) / 9810
    assert 15 - 2.5 * 1.5 <= gvw_t.min() and gvw_t.max() <= 38 + 2.5 * 2.5  # truncated at ±2.5 σ
    steer = np.array([t.axle_loads_n[0] / t.gross_weight_n for t in five])
    assert np.mean(steer) == pytest.approx(0.17, abs=0.005)
    lanes = np.array([t.lane for t in trucks])
    assert np.mean(lanes == 0) == pytest.approx(0.7, abs=0.035)
    speeds = np.array([t.speed_m_s for t in trucks])
    assert speeds.min() >= 12 and speeds.max() <= 27 and np.mean(speeds) == pytest.approx(20, abs=0.3)


def test_at_most_four_axles_on_the_baseline_span():
    # Four stations measure the baseline slab: no configuration may put five axles on its 12 m at once.
    for t in traffic.draw_trucks(200, seed=5):
        assert max_axles_on_span([_core_vehicle(t.vehicle)], 12.0) <= 4


def test_bad_count():
    with pytest.raises(ValueError, match="trucks"):
        traffic.draw_trucks(0)
