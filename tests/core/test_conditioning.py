"""Near-singular identification is reported (condition number and instants), or refused when singular."""
import numpy as np
import pytest

from core.bridge.plate import PlateSpec
from core.errors import CaseError
from core.identification import IdentificationSettings, identify, measurements_from_simulation
from core.identification import conditioning
from core.vehicles.kinematics import axle_paths
from core.simulation.metrics import axle_errors
from core.vehicles.roughness import RoughnessSpec
from core.simulation.solver import SolverSettings, Station, simulate
from core.vehicles.vehicle import SDOFVehicle

SLAB = dict(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
            poisson_ratio=0.15, damping_ratio=0.02)
STATIONS = [Station("S4", 3.2, 4.0), Station("S5", 6.0, 4.0)]


@pytest.fixture(scope="module")
def slab():
    return PlateSpec(**SLAB, n_modes=20, nx=24, ny=16).build()


def _pair(slab, gap_m):
    """Two SDOF vehicles in one lane (route R1), the second ``gap_m`` behind the first."""
    vehicles = [SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0,
                            lateral_position_m=1.0, start_position_m=start) for start in (-10.0, -10.0 - gap_m)]
    res = simulate(slab, vehicles, RoughnessSpec(phi0_m3=64e-6, seed=1), STATIONS, SolverSettings())
    return vehicles, res


def _identify(slab, vehicles, res, method):
    settings = IdentificationSettings(stations=("S4", "S5"), method=method)
    ident = identify(slab, STATIONS, measurements_from_simulation(res, settings),
                     axle_paths(vehicles, res.time_s), settings)
    errors = [axle_errors(t.position_x_m, a.identified_force_n, t.true_force_n, 12.0)[0]
              for t, a in zip(res.axles, ident.axles)]
    return ident, errors


@pytest.mark.parametrize("method", ["paper", "crossing", "moses"])
def test_vehicles_5_cm_apart_in_one_lane_are_flagged(slab, method):
    vehicles, res = _pair(slab, 0.05)
    ident, errors = _identify(slab, vehicles, res, method)
    text = " ".join(ident.warnings)
    assert "Near-singular" in text and "condition number" in text
    assert "vehicle 0 axle 0 and vehicle 1 axle 0" in text
    assert ident.conditioning.whole_crossing > conditioning.WARN_CONDITION
    if method == "paper":
        assert "t = " in text  # the instants concerned
        assert max(errors) > 50  # what the warning is about (the issue measured 495 % and 469 %)


def test_paper_two_vehicles_4_m_apart_pass_quietly(slab):
    vehicles, res = _pair(slab, 4.0)
    ident, errors = _identify(slab, vehicles, res, "paper")
    assert ident.warnings == []
    assert 1 < ident.conditioning.whole_crossing < 100
    assert np.nanmax(ident.conditioning.per_step) < conditioning.WARN_CONDITION


def test_vehicles_on_top_of_each_other_are_refused(slab):
    vehicles, res = _pair(slab, 0.0)
    with pytest.raises(CaseError, match="not determined") as err:
        _identify(slab, vehicles, res, "crossing")
    assert err.value.field == "identification.stations"


@pytest.mark.parametrize("gram_last_singular_value", ["exactly zero", "rounded"])
def test_an_exactly_singular_gram_matrix_is_refused(gram_last_singular_value):
    """Two axles with the same influence history: the Gram matrix is singular on every machine. Its
    condition number is infinite (or, where an SVD rounds the last singular value away from zero,
    astronomically large); both are the most singular case and refused with the same message."""
    H = np.zeros((6, 2, 2))
    H[:, 0, :] = np.linspace(0.2, 1.0, 6)[:, None]  # both columns equal at every step
    H[:, 1, :] = np.linspace(1.0, 0.3, 6)[:, None]
    if gram_last_singular_value == "rounded":
        H[:, :, 1] *= 1.0 + 1e-15
    cond = conditioning.measure(H, np.ones((6, 2), dtype=bool))
    assert not cond.whole_crossing <= conditioning.SINGULAR_CONDITION
    with pytest.raises(CaseError, match="not determined") as err:
        conditioning.warnings_for(cond, np.arange(6.0), ["a", "b"], ["S1", "S2"], False)
    assert err.value.field == "identification.stations"


def test_per_step_condition_number_is_the_angle_between_columns():
    theta = 0.01
    H = np.zeros((3, 2, 2))
    H[:, :, 0] = [1.0, 0.0]
    H[:, :, 1] = [np.cos(theta), np.sin(theta)]
    H[0, :, 1] *= 1e-6  # the second axle just entering: left out, not ill-conditioned
    on = np.ones((3, 2), dtype=bool)
    cond = conditioning.measure(H, on)
    assert cond.per_step[0] == 1.0
    np.testing.assert_allclose(cond.per_step[1:], 1 / np.tan(theta / 2), rtol=1e-9)
    with pytest.raises(CaseError):
        conditioning.warnings_for(conditioning.measure(np.ones((4, 2, 2)), np.ones((4, 2), bool)),
                                  np.arange(4.0), ["a", "b"], ["S"], True)
