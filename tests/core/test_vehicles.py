"""Vehicle models: static loads, equilibrium start, the sign of the road input, loss of contact."""
import numpy as np
import pytest

from core.bridge.beam import BeamSpec
from core.vehicles.road import profile_from_samples
from core import SolverSettings, Station, simulate
from core.vehicles.vehicle import (DEFAULT_HALF_CAR, DEFAULT_TRUCK, GRAVITY_M_S2, MovingForce, QuarterCar,
    RigidBodyVehicle, SDOFVehicle)


def all_kinds(**placement):
    return [
        MovingForce(load_n=80e3, **placement),
        SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, **placement),
        QuarterCar(sprung_mass_kg=4500.0, unsprung_mass_kg=500.0, suspension_stiffness_n_m=1e6,
                   suspension_damping_ns_m=1e4, tyre_stiffness_n_m=3.5e6, tyre_damping_ns_m=2e3, **placement),
        RigidBodyVehicle(kind="half_car", **DEFAULT_HALF_CAR, **placement),
        RigidBodyVehicle(kind="truck", **DEFAULT_TRUCK, **placement),
    ]


def total_mass(vehicle):
    m = vehicle.linear_model().mass
    return m[0, 0] + np.trace(m[2:, 2:]) if isinstance(vehicle, RigidBodyVehicle) else np.trace(m)


@pytest.mark.parametrize("vehicle", all_kinds(speed_m_s=10.0)[1:], ids=lambda v: v.kind)
def test_static_loads_sum_to_weight(vehicle):
    loads = vehicle.linear_model().static_loads_n
    assert loads.sum() == pytest.approx(total_mass(vehicle) * GRAVITY_M_S2, rel=1e-12)
    assert np.all(loads > 0)


def test_two_axle_static_loads_follow_lever_rule():
    v = RigidBodyVehicle(kind="half_car", speed_m_s=10.0, **DEFAULT_HALF_CAR)
    loads = v.linear_model().static_loads_n
    d, s = DEFAULT_HALF_CAR["cg_from_front_m"], DEFAULT_HALF_CAR["axle_spacings_m"][0]
    body = DEFAULT_HALF_CAR["body_mass_kg"] * GRAVITY_M_S2
    mu = np.array(DEFAULT_HALF_CAR["unsprung_masses_kg"]) * GRAVITY_M_S2
    assert loads == pytest.approx([body * (s - d) / s + mu[0], body * d / s + mu[1]], rel=1e-12)


RIGID = BeamSpec(length_m=20.0, flexural_rigidity_nm2=1e18, mass_per_length_kg_m=1e4, n_modes=1).build()


@pytest.mark.parametrize("track", [None, 1.8])
@pytest.mark.parametrize("vehicle_index", range(5))
def test_static_load_preserved_on_smooth_rigid_deck(vehicle_index, track):
    vehicle = all_kinds(speed_m_s=15.0, start_position_m=-8.0, track_m=track)[vehicle_index]
    res = simulate(RIGID, [vehicle], None, [Station("m", 10.0)],
                   SolverSettings(time_step_s=0.001, integrator="newmark"))
    for ax in res.axles:
        # The deck deflects ~1e-12 m under these loads, so the force may move by k·w ~ 1e-6 N.
        assert np.max(np.abs(ax.true_force_n - ax.static_load_n)) < 1e-6 * ax.static_load_n


def test_bump_raises_the_force_and_equilibrium_start():
    """A ramp up (r rising) compresses the spring: P rises above the static load."""
    x = np.array([-50.0, 2.0, 2.5, 100.0])
    elevation = np.array([0.01, 0.01, 0.03, 0.03])  # 2 cm step up over 0.5 m, starting 1 cm high
    road = profile_from_samples(x, elevation)
    vehicle = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=0.0, speed_m_s=5.0,
                          start_position_m=-5.0)
    res = simulate(RIGID, [vehicle], road, [], SolverSettings(time_step_s=0.001, integrator="newmark"))
    f = res.axles[0].true_force_n
    static = res.axles[0].static_load_n
    x_ax = res.axles[0].position_x_m
    # Starting in equilibrium on the raised road: no transient before the ramp.
    assert np.max(np.abs(f[x_ax < 2.0] - static)) < 1e-6 * static
    ramp = (x_ax > 2.0) & (x_ax < 2.5)
    assert f[ramp].max() > static + 1e3


def test_loss_of_contact_releases_wheel():
    """A sharp 5 cm drop launches a stiff light vehicle: the force is clipped at zero, never negative."""
    road = profile_from_samples(np.array([-50.0, 3.0, 3.02, 60.0]), np.array([0.0, 0.0, -0.05, -0.05]))
    vehicle = SDOFVehicle(mass_kg=1000.0, stiffness_n_m=5e6, damping_ns_m=0.0, speed_m_s=20.0,
                          start_position_m=-2.0)
    res = simulate(RIGID, [vehicle], road, [], SolverSettings(time_step_s=0.0005, integrator="newmark"))
    f = res.axles[0].true_force_n
    assert f.min() >= 0.0
    assert res.axles[0].wheel_released.sum() > 0
    assert np.isclose(f[res.axles[0].wheel_released], 0.0).all()
    # Without the release the linear model pulls the wheel down: negative force.
    res2 = simulate(RIGID, [vehicle], road, [], SolverSettings(time_step_s=0.0005, integrator="newmark",
                                                               loss_of_contact=False))
    assert res2.axles[0].true_force_n.min() < 0.0


def test_time_axis_runs_until_last_axle_leaves():
    v = RigidBodyVehicle(kind="truck", speed_m_s=10.0, start_position_m=-3.0, **DEFAULT_TRUCK)
    res = simulate(RIGID, [v], None, [], SolverSettings(time_step_s=0.001, integrator="newmark",
                                                        free_vibration_s=0.1))
    rear = res.axles[-1].position_x_m
    assert res.time_s[0] == 0.0
    leave = (20.0 + 3.0 + sum(DEFAULT_TRUCK["axle_spacings_m"])) / 10.0
    assert res.time_s[-1] == pytest.approx(leave + 0.1, abs=1e-3)
    assert rear[-1] >= 20.0
    # Axle spacing is kept along the path.
    assert res.axles[0].position_x_m - res.axles[1].position_x_m == pytest.approx(4.2)


def test_acceleration_moves_the_axles():
    v = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, speed_m_s=10.0, acceleration_m_s2=2.0)
    res = simulate(RIGID, [v], None, [], SolverSettings(time_step_s=0.001, integrator="newmark"))
    t = res.time_s
    assert res.axles[0].position_x_m == pytest.approx(10.0 * t + t**2)
    assert res.time_s[-1] == pytest.approx((-10 + np.sqrt(100 + 4 * 20)) / 2, abs=1e-3)


def test_independent_wheel_tracks():
    """Same profile under both wheels by default; independent tracks give each path its own road."""
    from core.vehicles.roughness import RoughnessSpec

    spec = dict(phi0_m3=20e-6, seed=4)
    vehicle = QuarterCar(sprung_mass_kg=4500.0, unsprung_mass_kg=500.0, suspension_stiffness_n_m=1e6,
                         suspension_damping_ns_m=1e4, tyre_stiffness_n_m=3.5e6, speed_m_s=10.0,
                         lateral_position_m=3.0, track_m=2.0, start_position_m=-5.0)
    settings = SolverSettings(time_step_s=0.001, integrator="newmark")
    same = simulate(RIGID, [vehicle], RoughnessSpec(**spec), [], settings)
    indep = simulate(RIGID, [vehicle], RoughnessSpec(**spec, independent_tracks=True), [], settings)
    assert not np.allclose(same.axles[0].true_force_n, indep.axles[0].true_force_n)
    assert indep.extra["road"]["independent_tracks"] and same.extra["road"]["seed"] == 4
    # A path keeps its road whatever else is on the deck: a second vehicle in another lane changes nothing.
    other = SDOFVehicle(mass_kg=1000.0, stiffness_n_m=1e5, speed_m_s=10.0, lateral_position_m=15.0,
                        start_position_m=-30.0)
    both = simulate(RIGID, [vehicle, other], RoughnessSpec(**spec, independent_tracks=True), [], settings)
    n = indep.time_s.size
    assert np.allclose(both.axles[0].true_force_n[:n], indep.axles[0].true_force_n, rtol=1e-6, atol=1e-3)
    # The two wheels' spec seeds differ, and each is reproducible.
    s = RoughnessSpec(**spec, independent_tracks=True)
    assert s.for_track(2.0).seed != s.for_track(4.0).seed == s.for_track(4.0).seed


def test_a_decelerating_vehicle_stops_and_never_reverses():
    v = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, speed_m_s=10.0, acceleration_m_s2=-2.0)
    res = simulate(RIGID, [v], None, [], SolverSettings(time_step_s=0.001, integrator="newmark",
                                                        free_vibration_s=5.0))
    x = res.axles[0].position_x_m
    assert np.all(np.diff(x) >= -1e-12)
    assert x[-1] == pytest.approx(25.0)  # stopped after 5 s at 10·5 − 5² = 25 m
    assert v.speed_at(10.0) == 0.0


def test_max_axles_on_span_counts_overlaps():
    from core.vehicles.kinematics import max_axles_on_span

    truck = RigidBodyVehicle(kind="truck", speed_m_s=10.0, start_position_m=0.0, **DEFAULT_TRUCK)
    assert max_axles_on_span([truck], 20.0) == 3
    assert max_axles_on_span([truck], 1.0) == 1  # spacings 4.2 and 1.3 m exceed the span
    a = SDOFVehicle(mass_kg=1.0, stiffness_n_m=1.0, speed_m_s=10.0)
    b = SDOFVehicle(mass_kg=1.0, stiffness_n_m=1.0, speed_m_s=10.0, start_position_m=-12.0)
    assert max_axles_on_span([a, b], 12.0) == 1  # b enters exactly as a leaves
    assert max_axles_on_span([a, b], 12.5) == 2
