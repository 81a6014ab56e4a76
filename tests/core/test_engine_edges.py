"""Engine edge cases: coupled RK4 stability, divergence, vehicles that start on the span."""
import re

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


def test_rk4_refused_when_only_the_coupled_system_is_unstable():
    beam, veh = _light_beam(), _stiff_tyre_vehicle()
    dt = 0.02
    # Apart, both pass the old check (ω·dt = 0.62 and 1.26 < 2.8) ...
    assert float(np.max(beam.omegas)) * dt < 2.8
    assert veh.linear_model().max_circular_frequency() * dt < 2.8
    # ... together they do not; the message names the largest stable step and Newmark.
    with pytest.raises(CaseError) as err:
        simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=dt))
    assert err.value.field == "solver.time_step"
    text = str(err.value)
    assert "newmark" in text and "coupled" in text
    dt_max = float(re.search(r"largest stable step ≈ ([0-9.e-]+) s", text).group(1))
    assert 0.005 < dt_max < dt


def test_rk4_at_the_suggested_step_agrees_with_newmark():
    beam, veh = _light_beam(), _stiff_tyre_vehicle()
    with pytest.raises(CaseError) as err:
        simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=0.02))
    suggested = float(re.search(r"Use dt ≤ ([0-9.e-]+) s", str(err.value)).group(1))
    rk4 = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=suggested / 4))
    ref = simulate(beam, [veh], None, [Station("mid", 5.0)],
                   SolverSettings(time_step_s=suggested / 40, integrator="newmark"))
    peak_rk4 = rk4.stations["mid"].deflection_m.max()
    peak_ref = ref.stations["mid"].deflection_m.max()
    assert peak_rk4 == pytest.approx(peak_ref, rel=0.02)
    # and the suggestion itself runs (stable, bounded by a few times the static deflection)
    at_limit = simulate(beam, [veh], None, [Station("mid", 5.0)], SolverSettings(time_step_s=suggested))
    assert np.all(np.isfinite(at_limit.stations["mid"].deflection_m))
    assert at_limit.stations["mid"].deflection_m.max() < 3 * peak_ref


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
