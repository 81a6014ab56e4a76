"""Engine edge cases: coupled RK4 stability, divergence, vehicles that start on the span."""
import numpy as np
import pytest

from core import BeamSpec, CaseError, MovingForce, SDOFVehicle, SolverSettings, Station, simulate
from core.simulation import stability


def _light_beam():
    # 10 m beam, EI 1e7 N·m², 100 kg/m: ω1 = (π/L)²·√(EI/m) ≈ 31 rad/s.
    return BeamSpec(length_m=10.0, flexural_rigidity_nm2=1e7, mass_per_length_kg_m=100.0, n_modes=1).build()


def _stiff_tyre_vehicle():
    # 5 t on a 2e7 N/m tyre: ≈ 63 rad/s on a rigid road; on this light deck it couples at ≈ 200 rad/s.
    return SDOFVehicle(mass_kg=5000.0, stiffness_n_m=2e7, speed_m_s=10.0)


def test_rk4_sub_steps_when_only_the_coupled_system_is_unstable():
    beam, veh = _light_beam(), _stiff_tyre_vehicle()
    dt = 0.02
    # Apart, both pass the modes' check (ω·dt = 0.62 and 1.26 < 2.8) ...
    assert float(np.max(beam.omegas)) * dt < 2.8
    assert veh.linear_model().max_circular_frequency() * dt < 2.8
    # ... together they do not: the coupled check asks for sub-steps, and the output keeps dt.
    res = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=dt))
    n_sub = res.extra["rk4_substeps"]
    assert 2 <= n_sub <= 8
    assert np.allclose(np.diff(res.time_s), dt)
    lam = stability.coupled_eigenvalues(beam.omegas**2, 2 * beam.damping_ratios * beam.omegas,
                                        *_frozen_tables(beam), veh.linear_model().axle_dof,
                                        veh.linear_model().tyre_stiffness_n_m, veh.linear_model().tyre_damping_ns_m,
                                        np.linalg.inv(veh.linear_model().mass), veh.linear_model().damping,
                                        veh.linear_model().stiffness, n_samples=101)
    assert dt / n_sub <= stability.largest_stable_rk4_step(lam)  # the internal step is stable
    ref = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=dt / 40, integrator="newmark"))
    peak, peak_ref = res.stations["mid"].deflection_m.max(), ref.stations["mid"].deflection_m.max()
    assert peak == pytest.approx(peak_ref, rel=0.02)
    # the same run at the internal step, without sub-steps, sampled at dt: the same numbers
    fine = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=dt / n_sub))
    assert "rk4_substeps" not in fine.extra
    assert np.allclose(fine.stations["mid"].deflection_m[::n_sub], res.stations["mid"].deflection_m,
                       rtol=1e-9, atol=1e-15)
    assert np.allclose(fine.axles[0].true_force_n[::n_sub], res.axles[0].true_force_n, rtol=1e-9)


def _frozen_tables(beam, speed=10.0):
    x = np.linspace(0.0, beam.length_m, 201)
    phi = beam.shapes(x, np.zeros_like(x))[:, None, :]
    return phi, beam.shapes(x, np.zeros_like(x), dx_order=1)[:, None, :] * speed


def test_sub_steps_count_against_the_step_limit():
    beam, veh = _light_beam(), _stiff_tyre_vehicle()
    # 1 s crossing at dt = 0.02: 50 output steps, but RK4 takes more
    with pytest.raises(CaseError, match="sub-steps") as err:
        simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=0.02, max_time_steps=60))
    assert err.value.field == "solver.time_step" and "newmark" in str(err.value)
    ok = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=0.02, max_time_steps=10_000))
    assert ok.time_s.size == 51
    # Newmark takes no sub-steps: its 50 steps fit
    simulate(beam, [veh], None, [Station("mid", 5.0)],
             SolverSettings(time_step_s=0.02, integrator="newmark", max_time_steps=60))


def test_a_bridge_mode_too_fast_for_the_step_is_sub_stepped():
    # 10 modes of the light beam: ω10 = 100·ω1 ≈ 3100 rad/s, so ω·dt = 31 at dt = 0.01
    beam = BeamSpec(length_m=10.0, flexural_rigidity_nm2=1e7, mass_per_length_kg_m=100.0, n_modes=10).build()
    veh = SDOFVehicle(mass_kg=500.0, stiffness_n_m=1e5, speed_m_s=10.0)
    res = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=0.01))
    assert res.extra["rk4_substeps"] >= float(np.max(beam.omegas)) * 0.01 / 2.8
    ref = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=1e-4, integrator="newmark"))
    assert res.stations["mid"].deflection_m.max() == pytest.approx(ref.stations["mid"].deflection_m.max(), rel=0.02)
    # far too coarse for any sub-stepping: refused, naming the step and Newmark
    stiff = BeamSpec(length_m=0.5, flexural_rigidity_nm2=1e7, mass_per_length_kg_m=1.0, n_modes=20).build()
    with pytest.raises(CaseError, match="sub-steps per step") as err:
        simulate(stiff, [MovingForce(load_n=1e3, speed_m_s=1.0)], None, [], SolverSettings(time_step_s=0.1))
    assert err.value.field == "solver.time_step" and "newmark" in str(err.value)


def test_largest_stable_step_matches_the_undamped_oscillator():
    # For λ = ±iω, RK4's limit is ω·dt = 2√2.
    omega = 50.0
    dt = stability.largest_stable_rk4_step(np.array([1j * omega, -1j * omega]))
    assert dt * omega == pytest.approx(2 * np.sqrt(2), rel=1e-6)


def test_bound_holds_for_the_exact_coupled_eigenvalues():
    beam, veh = _light_beam(), _stiff_tyre_vehicle()
    mod = veh.linear_model()
    x = np.linspace(0.0, 10.0, 201)
    phi = beam.shapes(x, np.zeros_like(x))[:, None, :]  # (n_sub, 1 contact, n_m)
    vdphi = beam.shapes(x, np.zeros_like(x), dx_order=1)[:, None, :] * 10.0
    args = (beam.omegas**2, 2 * beam.damping_ratios * beam.omegas, phi, vdphi, mod.axle_dof,
            mod.tyre_stiffness_n_m, mod.tyre_damping_ns_m)
    bound = stability.eigenvalue_bound(*args, mod.mass, mod.damping, mod.stiffness)
    lam = stability.coupled_eigenvalues(*args, np.linalg.inv(mod.mass), mod.damping, mod.stiffness, n_samples=201)
    assert np.max(np.abs(lam)) <= bound * (1 + 1e-12)
    # the bound is useful, not vacuous: within a factor 1.5 of the true extreme here
    assert bound < 1.5 * np.max(np.abs(lam))


def test_a_run_that_still_diverges_stops_with_a_message(monkeypatch):
    # Switch the coupled pre-check off to reach the step-loop guard with a genuinely diverging run.
    monkeypatch.setattr(stability, "rk4_coupled_check", lambda *a, **k: None)
    with pytest.raises(CaseError, match="diverged") as err:
        simulate(_light_beam(), [_stiff_tyre_vehicle()], None, [Station("mid", 5.0)],
                 SolverSettings(time_step_s=0.02))
    assert err.value.field == "solver.time_step"


def test_paper_like_rk4_case_passes_the_cheap_bound():
    # The usual case must not pay for eigenvalues: a 12 m slab-like beam under the paper's SDOF.
    beam = BeamSpec(length_m=12.0, flexural_rigidity_nm2=2.1e11 * 8 * 0.3**3 / 12,
                    mass_per_length_kg_m=2300 * 8 * 0.3, n_modes=3).build()
    veh = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0)
    res = simulate(beam, [veh], None, [Station("mid", 6.0)], SolverSettings(time_step_s=0.001))
    assert np.all(np.isfinite(res.stations["mid"].deflection_m))


# --- a vehicle that starts on the span -----------------------------------------------------------

EI, MASS, L = 4.865e10, 18358.0, 20.0


def _beam20(n_modes=20):
    return BeamSpec(length_m=L, flexural_rigidity_nm2=EI, mass_per_length_kg_m=MASS, n_modes=n_modes).build()


def test_force_starting_at_midspan_is_quasi_static():
    """100 kN at 0.5 m/s from mid-span: no step load (was 1.93 × static)."""
    load = 1e5
    static_mid = load * L**3 / (48 * EI)
    res = simulate(_beam20(), [MovingForce(load_n=load, speed_m_s=0.5, start_position_m=L / 2)], None,
                   [Station("mid", L / 2)], SolverSettings(time_step_s=0.002, integrator="newmark"))
    defl = res.stations["mid"].deflection_m
    assert defl[0] == pytest.approx(static_mid, rel=1e-6)  # static correction makes it the exact static
    assert defl.max() / static_mid < 1.01


def test_initial_modal_state_is_the_static_modal_response():
    load = 1e5
    res = simulate(_beam20(), [MovingForce(load_n=load, speed_m_s=0.5, start_position_m=L / 2)], None,
                   [Station("mid", L / 2)],
                   SolverSettings(time_step_s=0.002, integrator="newmark", static_correction=False))
    beam = _beam20()
    phi_mid = beam.shapes(np.array([L / 2]), np.array([0.0]))[0]
    np.testing.assert_allclose(res.modal_displacement[0], phi_mid * load / beam.omegas**2, rtol=1e-12)
    np.testing.assert_array_equal(res.modal_velocity[0], 0.0)
    # 20 modes of a point load at mid-span: the series converges as 1/j⁴ (within 0.1 %)
    assert res.stations["mid"].deflection_m[0] == pytest.approx(load * L**3 / (48 * EI), rel=1e-3)


@pytest.mark.parametrize("integrator", ["rk4", "newmark"])
def test_sdof_starting_on_span_carries_its_static_load(integrator):
    veh = SDOFVehicle(mass_kg=10000.0, stiffness_n_m=2e6, damping_ns_m=1e4, speed_m_s=5.0,
                      start_position_m=L / 3)
    res = simulate(_beam20(n_modes=5), [veh], None, [Station("mid", L / 2)],
                   SolverSettings(time_step_s=0.001, integrator=integrator))
    axle = res.axles[0]
    # static up to the tyre damper seeing the wheel run down the deflected deck (c·v·∂w/∂x ≈ 1e-5 P)
    assert axle.true_force_n[0] == pytest.approx(axle.static_load_n, rel=1e-4)
    # at rest: no step load (which would give q̈(0) = φ·P, the run's largest), only the damper's small share
    assert np.max(np.abs(res.modal_acceleration[0])) < 0.01 * np.abs(res.modal_acceleration).max()
    # no step-load ringing: the force stays near static on a smooth road
    assert np.max(np.abs(axle.true_force_n / axle.static_load_n - 1)) < 0.02


# --- a modal bridge whose strain comes from strain_shapes ----------------------------------------


def test_identify_takes_every_bridge_that_run_gives_strain_for():
    """Modes from a file with strain_shapes and no bottom-fibre distance: run gives strain, identify takes it."""
    from core.bridge.gridded import ModalFileModel
    from core.bridge.plate import PlateSpec
    from core.identification import IdentificationSettings
    from core.cases.measurements import identify_records, records_from_simulation

    plate = PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                      poisson_ratio=0.15, damping_ratio=0.02, n_modes=10, nx=24, ny=16).build()
    data = ModalFileModel.from_grid_data  # the file form, without the bottom-fibre distance
    x, y = np.linspace(0, 12, 49), np.linspace(0, 8, 33)
    X, Y = np.meshgrid(x, y)
    shapes = plate.shapes(X.ravel(), Y.ravel()).T.reshape(10, y.size, x.size)
    strains = plate.strains(X.ravel(), Y.ravel()).T.reshape(10, y.size, x.size)
    model = data({"frequencies_hz": plate.frequencies_hz, "damping_ratios": plate.damping_ratios, "x": x, "y": y,
                  "shapes": shapes, "strain_shapes": strains})
    assert model.bottom_fibre_m is None and model.gives_strain("exact") and not model.gives_strain("three_node")
    veh = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0,
                      lateral_position_m=2.0, start_position_m=-2.0)
    stations = [Station("S2", 6.0, 2.0), Station("S5", 6.0, 4.0)]
    res = simulate(model, [veh], None, stations, SolverSettings())
    assert res.stations["S2"].strain is not None  # run gives strain ...
    settings = IdentificationSettings(response="strain", stations=("S2",), method="crossing", inertia="none")
    records = records_from_simulation(res, settings)
    ident, _ = identify_records(model, stations, [veh], records, settings)  # ... and identify takes it
    force = ident.axles[0].identified_force_n
    assert np.isfinite(force).sum() > 100
    # and a model with neither is refused by both the same way
    bare = data({"frequencies_hz": plate.frequencies_hz, "damping_ratios": plate.damping_ratios, "x": x, "y": y,
                 "shapes": shapes})
    assert simulate(bare, [veh], None, stations, SolverSettings()).stations["S2"].strain is None
    with pytest.raises(CaseError, match="strain_shapes") as err:
        identify_records(bare, stations, [veh], records, settings)
    assert err.value.field == "identification.response"


def test_accelerometer_inertia_agrees_with_a_start_on_the_span():
    """The sensors option integrates velocities from rest: right for a vehicle starting on the deck."""
    from core.bridge.plate import PlateSpec
    from core.identification import IdentificationSettings, identify, measurements_from_simulation
    from core.vehicles.kinematics import axle_paths
    from core.simulation.metrics import axle_errors
    from core.vehicles.roughness import RoughnessSpec

    slab = PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                     poisson_ratio=0.15, damping_ratio=0.02, n_modes=20, nx=24, ny=16).build()
    stations = [Station("S1", 3.2, 2.0), Station("S2", 6.0, 2.0), Station("S4", 3.2, 4.0), Station("S5", 6.0, 4.0)]
    veh = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0,
                      lateral_position_m=2.0, start_position_m=4.0)  # on the span at t = 0
    res = simulate(slab, [veh], RoughnessSpec(phi0_m3=16e-6, seed=2), stations, SolverSettings())
    errors = {}
    for inertia, acc in (("none", ()), ("sensors", ("S1", "S2", "S4"))):
        s = IdentificationSettings(stations=("S5",), method="crossing", inertia=inertia, accelerometers=acc)
        ident = identify(slab, stations, measurements_from_simulation(res, s), axle_paths([veh], res.time_s), s)
        truth = res.axles[0]
        errors[inertia] = axle_errors(truth.position_x_m, ident.axles[0].identified_force_n, truth.true_force_n,
                                      12.0)[0]
    # measured here: 8.0 % without inertia, 0.22 % with three accelerometers
    assert errors["sensors"] < 1.0 < errors["none"]
