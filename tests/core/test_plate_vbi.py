"""Forward engine on the paper's slab: identities that must hold (superposition, reciprocity,
quasi-static limit), integrator agreement, and field-naming errors."""
import numpy as np
import pytest

from core.bridge.plate import PlateSpec
from core.errors import CaseError
from core.vehicles.roughness import RoughnessSpec
from core.vehicles.road import profile_from_samples
from core import SolverSettings, Station, simulate
from core.vehicles.vehicle import MovingForce, SDOFVehicle

SLAB = dict(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
            poisson_ratio=0.15, damping_ratio=0.02)


@pytest.fixture(scope="module")
def slab():
    return PlateSpec(**SLAB, n_modes=20, nx=24, ny=16).build()


@pytest.fixture(scope="module")
def slab_many_modes():
    return PlateSpec(**SLAB, n_modes=100, nx=24, ny=16).build()


STATIONS = [Station("S1", 3.2, 2.0), Station("S5", 6.0, 4.0)]


def test_superposition_of_two_moving_forces(slab):
    a = MovingForce(load_n=50e3, speed_m_s=10.0, lateral_position_m=1.0)
    b = MovingForce(load_n=30e3, speed_m_s=12.0, lateral_position_m=6.0, start_position_m=-3.0)
    settings = SolverSettings()
    both = simulate(slab, [a, b], None, STATIONS, settings)
    only_a = simulate(slab, [a], None, STATIONS, settings)
    only_b = simulate(slab, [b], None, STATIONS, settings)
    n = min(only_a.time_s.size, only_b.time_s.size)
    for name in ("S1", "S5"):
        for field in ("deflection_m", "strain", "acceleration_m_s2"):
            total = getattr(both.stations[name], field)[:n]
            parts = getattr(only_a.stations[name], field)[:n] + getattr(only_b.stations[name], field)[:n]
            assert np.max(np.abs(total - parts)) <= 1e-9 * np.max(np.abs(total))


def test_reciprocity_of_static_deflection(slab):
    fe = slab.fe
    rng = np.random.default_rng(0)
    pts = rng.uniform([0.5, 0.0], [11.5, 8.0], size=(6, 2))
    for (xa, ya), (xs, ys) in zip(pts[:3], pts[3:]):
        w_s_from_a = fe.evaluate(fe.solve_static(fe.point_load_vector(xa, ya)), xs, ys)
        w_a_from_s = fe.evaluate(fe.solve_static(fe.point_load_vector(xs, ys)), xa, ya)
        assert w_s_from_a == pytest.approx(w_a_from_s, rel=1e-9)


def test_quasi_static_limit_plate(slab_many_modes):
    """A force crawling along R2 gives, at each instant, deflection = P × static influence value."""
    bridge = slab_many_modes
    force = MovingForce(load_n=50e3, speed_m_s=0.3, lateral_position_m=2.0)
    res = simulate(bridge, [force], None, [Station("S5", 6.0, 4.0)],
                   SolverSettings(time_step_s=0.01, integrator="newmark", static_correction=False))
    corrected = simulate(bridge, [force], None, [Station("S5", 6.0, 4.0)],
                         SolverSettings(time_step_s=0.01, integrator="newmark"))
    x = res.axles[0].position_x_m
    on = (x > 0.0) & (x < 12.0)
    # Modal static flexibility: the exact quasi-static response of the modal model.
    phi_s = bridge.shapes(6.0, 4.0)[0]
    phi_path = bridge.shapes(x[on], np.full(on.sum(), 2.0))
    modal_static = 50e3 * phi_path @ (phi_s / bridge.omegas**2)
    peak = np.max(modal_static)
    got = res.stations["S5"].deflection_m[on]
    # Remaining dynamic part at v = 0.3 m/s (α ≈ 1e-3) is far below 0.3 % of the peak.
    assert np.max(np.abs(got - modal_static)) < 3e-3 * peak
    # And the modal sum converges to the FE static solution (the influence surface).
    fe = bridge.fe
    w_static = fe.evaluate(fe.solve_static(fe.point_load_vector(6.0, 4.0)), x[on], np.full(on.sum(), 2.0))
    assert np.max(np.abs(50e3 * w_static - modal_static)) < 0.01 * peak
    # With the static correction the response is the FE static one (up to the same dynamic part).
    assert corrected.static_correction
    assert np.max(np.abs(corrected.stations["S5"].deflection_m[on] - 50e3 * w_static)) < 3e-3 * peak


def test_rk4_and_newmark_agree_on_paper_case(slab):
    vehicle = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0,
                          lateral_position_m=2.0)
    road = RoughnessSpec(phi0_m3=20e-6, seed=1)
    rk = simulate(slab, [vehicle], road, STATIONS, SolverSettings(time_step_s=0.001, integrator="rk4"))
    nm = simulate(slab, [vehicle], road, STATIONS, SolverSettings(time_step_s=0.0002, integrator="newmark"))
    d_rk = rk.stations["S5"].deflection_m
    d_nm = nm.stations["S5"].deflection_m[::5]
    assert np.max(np.abs(d_rk - d_nm)) < 0.01 * np.max(np.abs(d_rk))
    f_rk, f_nm = rk.axles[0].true_force_n, nm.axles[0].true_force_n[::5]
    assert np.max(np.abs(f_rk - f_nm)) < 0.01 * rk.axles[0].static_load_n


def test_strain_sign_and_three_node_option(slab):
    # Lane 2 m from the station: right under a point load the exact strain is nearly singular,
    # which the three-node average (over ±0.5 m here) smooths away.
    force = MovingForce(load_n=50e3, speed_m_s=0.5, lateral_position_m=2.0)
    exact = simulate(slab, [force], None, STATIONS, SolverSettings(time_step_s=0.01, integrator="newmark"))
    fd = simulate(slab, [force], None, STATIONS,
                  SolverSettings(time_step_s=0.01, integrator="newmark", strain_formula="three_node"))
    s_exact = exact.stations["S5"].strain
    assert s_exact.max() > 0 and s_exact.max() > -s_exact.min()  # sagging: bottom fibre in tension
    assert exact.stations["S5"].deflection_m.max() > 0  # downward positive
    s_fd = fd.stations["S5"].strain
    assert s_fd.max() == pytest.approx(s_exact.max(), rel=0.1)
    assert not np.allclose(s_fd, s_exact)


def test_bad_inputs_name_their_field(slab):
    v = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, speed_m_s=10.0, lateral_position_m=2.0)
    cases = [
        (dict(stations=[Station("X", 13.0, 4.0)]), "stations.0"),
        (dict(vehicles=[SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, speed_m_s=10.0, lateral_position_m=9.0)]),
         "vehicles.0.lateral_position"),
        (dict(vehicles=[SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, speed_m_s=10.0, start_position_m=20.0)]),
         "vehicles.0.start_position"),
        (dict(vehicles=[SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, speed_m_s=1.0, acceleration_m_s2=-1.0)]),
         "vehicles.0.acceleration"),
        (dict(settings=SolverSettings(time_step_s=0.0)), "solver.time_step"),
        # RK4 unstable at 0.02 s: its sub-steps exceed a limit the output steps keep within
        (dict(settings=SolverSettings(time_step_s=0.02, max_time_steps=200)), "solver.time_step"),
        (dict(road=profile_from_samples([0.0, 5.0], [0.0, 0.0])), "road.profile.x"),
    ]
    for override, field in cases:
        kwargs = dict(vehicles=[v], road=None, stations=STATIONS, settings=SolverSettings())
        kwargs.update(override)
        with pytest.raises(CaseError) as err:
            simulate(slab, **kwargs)
        assert err.value.field == field, (override, err.value)


@pytest.mark.parametrize("suffix", [".npz", ".json", ".csv"])
def test_modal_import_round_trip_gives_the_same_simulation(tmp_path, suffix):
    """Export the slab's modes on its node grid, import them as a user's FE modes, re-simulate."""
    from core.bridge.modal_file import read_modes, write_modes

    spec = PlateSpec(**SLAB, n_modes=20, nx=48, ny=32)
    plate = spec.build()
    path = write_modes(plate, tmp_path / f"modes{suffix}", x=np.linspace(0, 12, 49), y=np.linspace(0, 8, 33))
    imported = read_modes(path, damping_ratio=0.02)
    assert np.allclose(imported.frequencies_hz, plate.frequencies_hz, rtol=1e-12)
    vehicle = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0,
                          lateral_position_m=2.0)
    road = RoughnessSpec(phi0_m3=20e-6, seed=1)
    # Imported modes have no stiffness matrix, hence no static correction: compare modal responses.
    a = simulate(plate, [vehicle], road, STATIONS, SolverSettings(static_correction=False))
    b = simulate(imported, [vehicle], road, STATIONS, SolverSettings())
    assert not b.static_correction
    for name in ("S1", "S5"):
        da, db = a.stations[name].deflection_m, b.stations[name].deflection_m
        # Splines through mode shapes sampled every 0.25 m (measured: 2.5e-7 of the peak deflection;
        # strain, a second derivative between grid lines, 1.2e-3 at S1, off the grid).
        assert np.max(np.abs(da - db)) < 1e-5 * np.max(np.abs(da))
        sa, sb = a.stations[name].strain, b.stations[name].strain
        assert np.max(np.abs(sa - sb)) < 5e-3 * np.max(np.abs(sa))
    assert np.max(np.abs(a.axles[0].true_force_n - b.axles[0].true_force_n)) < 1e-6 * a.axles[0].static_load_n


def test_static_correction_converges_with_fewer_modes(slab, slab_many_modes):
    """Mode-acceleration correction: 20 modes + static remainder ≈ 100 modes, for strain above all."""
    force = MovingForce(load_n=50e3, speed_m_s=10.0, lateral_position_m=2.0)
    settings = SolverSettings(time_step_s=2e-4, integrator="newmark")
    ref = simulate(slab_many_modes, [force], None, STATIONS, settings)
    plain = simulate(slab, [force], None, STATIONS, SolverSettings(time_step_s=2e-4, integrator="newmark",
                                                                   static_correction=False))
    fixed = simulate(slab, [force], None, STATIONS, settings)
    for name in ("S1", "S5"):
        for field in ("deflection_m", "strain"):
            r = getattr(ref.stations[name], field)
            e_plain = np.max(np.abs(getattr(plain.stations[name], field) - r))
            e_fixed = np.max(np.abs(getattr(fixed.stations[name], field) - r))
            assert e_fixed < 0.3 * e_plain, (name, field, e_fixed, e_plain)
