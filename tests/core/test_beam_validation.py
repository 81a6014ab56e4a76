"""Forward engine against closed forms for beams (moving force, sprung mass, quasi-static limit)."""
import numpy as np
import pytest

from core.bridge.beam import BeamSpec
from core import SolverSettings, Station, simulate
from core.vehicles.vehicle import MovingForce, SDOFVehicle

# A 20 m beam with f1 = 4 Hz (values chosen, not from a table): EI = μ (2π f1)² (L/π)⁴.
L, MU, F1 = 20.0, 10000.0, 4.0
EI = MU * (2 * np.pi * F1) ** 2 * (L / np.pi) ** 4
P = 100e3


def fryba_deflection(x, t, v, n_terms):
    """Frýba's series for an undamped simply supported beam under a constant moving force."""
    w1 = (np.pi / L) ** 2 * np.sqrt(EI / MU)
    omega = np.pi * v / L
    alpha = omega / w1
    total = np.zeros_like(t)
    for j in range(1, n_terms + 1):
        wj = j**2 * w1
        if np.isclose(j, alpha):  # resonance limit j = α
            raise ValueError("choose α off the integers for this test")
        term = (np.sin(j * omega * t) - (alpha / j) * np.sin(wj * t)) / (j**2 * (j**2 - alpha**2))
        total += np.sin(j * np.pi * x / L) * term
    return 2 * P * L**3 / (np.pi**4 * EI) * total


@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("alpha", [0.05, 0.1, 0.5, 1.25])
def test_moving_force_matches_fryba_whole_history(alpha, corrected):
    v = alpha * 2 * F1 * L
    n_modes = 8
    beam = BeamSpec(length_m=L, flexural_rigidity_nm2=EI, mass_per_length_kg_m=MU, damping_ratio=0.0,
                    n_modes=n_modes).build()
    dt = min(2e-4, 0.01 * L / v)
    res = simulate(beam, [MovingForce(load_n=P, speed_m_s=v)], None, [Station("q", L / 4), Station("m", L / 2)],
                   SolverSettings(time_step_s=dt, integrator="rk4", static_correction=corrected))
    static = P * L**3 / (48 * EI)
    t = res.time_s
    inside = t <= L / v  # the closed form holds while the force is on the span
    for name, x in (("q", L / 4), ("m", L / 2)):
        # Plain modes match the same 8 terms of the series; with the static correction they must
        # match the converged series (200 terms).
        expected = fryba_deflection(x, t[inside], v, 200 if corrected else n_modes)
        got = res.stations[name].deflection_m[inside]
        assert np.max(np.abs(got - expected)) < 0.005 * static, name


@pytest.mark.parametrize("alpha, daf", [(0.05, 1.05), (0.10, 1.10), (0.5, 1.71)])
def test_midspan_dynamic_amplification(alpha, daf):
    v = alpha * 2 * F1 * L
    beam = BeamSpec(length_m=L, flexural_rigidity_nm2=EI, mass_per_length_kg_m=MU, damping_ratio=0.0,
                    n_modes=8).build()
    res = simulate(beam, [MovingForce(load_n=P, speed_m_s=v)], None, [Station("m", L / 2)],
                   SolverSettings(time_step_s=min(2e-4, 0.01 * L / v)))
    static = P * L**3 / (48 * EI)
    # The published amplification factors are quoted to two decimals.
    assert res.stations["m"].deflection_m.max() / static == pytest.approx(daf, abs=0.01)


def test_critical_speed_exit_deflection():
    """At α = 1 the midspan deflection at the instant of exit is (96/π⁴)(π/2) ≈ 1.548 × static."""
    v = 2 * F1 * L
    beam = BeamSpec(length_m=L, flexural_rigidity_nm2=EI, mass_per_length_kg_m=MU, damping_ratio=0.0,
                    n_modes=1).build()
    dt = 1e-4
    res = simulate(beam, [MovingForce(load_n=P, speed_m_s=v)], None, [Station("m", L / 2)],
                   SolverSettings(time_step_s=dt))
    static = P * L**3 / (48 * EI)
    exit_index = int(round(L / v / dt))
    assert res.stations["m"].deflection_m[exit_index] / static == pytest.approx(96 / np.pi**4 * np.pi / 2, rel=2e-3)


def test_sprung_mass_reference_case():
    """25 m beam, 5750 kg sprung mass at 25 m/s: published maximum midspan deflection 0.4185 mm."""
    beam = BeamSpec(length_m=25.0, flexural_rigidity_nm2=3.5e10 * 1.3901, mass_per_length_kg_m=18358.0,
                    damping_ratio=0.0, n_modes=100).build()
    assert beam.frequencies_hz[0] == pytest.approx(4.09, abs=0.01)
    vehicle = SDOFVehicle(mass_kg=5750.0, stiffness_n_m=1.595e6, damping_ns_m=0.0, speed_m_s=25.0)
    res = simulate(beam, [vehicle], None, [Station("mid", 12.5)],
                   SolverSettings(time_step_s=0.001, integrator="newmark"))
    static = 5750.0 * 9.81 * 25.0**3 / (48 * 3.5e10 * 1.3901)
    assert static * 1e3 == pytest.approx(0.3774, abs=1e-4)
    assert res.stations["mid"].deflection_m.max() * 1e3 == pytest.approx(0.4185, rel=0.005)


def test_rk4_refuses_unstable_step():
    # 100 modes at dt = 1 ms: RK4 needs ~90 sub-steps per step, over a limit of 10 000 steps for this 1 s crossing
    beam = BeamSpec(length_m=25.0, flexural_rigidity_nm2=3.5e10 * 1.3901, mass_per_length_kg_m=18358.0,
                    n_modes=100).build()
    vehicle = SDOFVehicle(mass_kg=5750.0, stiffness_n_m=1.595e6, speed_m_s=25.0)
    from core.errors import CaseError
    with pytest.raises(CaseError) as err:
        simulate(beam, [vehicle], None, [], SolverSettings(time_step_s=0.001, integrator="rk4", max_time_steps=10_000))
    assert err.value.field == "solver.time_step"
    assert "newmark" in err.value.message and "sub-steps" in err.value.message


def static_beam_deflection(x, a):
    """Deflection at x under a unit load at a on a simply supported beam (m/N)."""
    x, a = np.broadcast_arrays(np.asarray(x, float), np.asarray(a, float))
    lo, hi = np.minimum(x, a), np.maximum(x, a)
    return lo * (L - hi) * (2 * L * hi - hi**2 - lo**2) / (6 * EI * L)


def test_quasi_static_limit_beam():
    """A force crawling across gives deflection = P × influence line at its position."""
    beam = BeamSpec(length_m=L, flexural_rigidity_nm2=EI, mass_per_length_kg_m=MU, damping_ratio=0.05,
                    n_modes=30).build()
    v = 0.2  # α = 1.25e-3
    res = simulate(beam, [MovingForce(load_n=P, speed_m_s=v)], None, [Station("s", 7.0)],
                   SolverSettings(time_step_s=0.01, integrator="newmark"))
    x_load = res.axles[0].position_x_m
    on = (x_load > 0) & (x_load < L)
    expected = P * static_beam_deflection(7.0, x_load[on])
    static_mid = P * L**3 / (48 * EI)
    # Dynamic overshoot at α ≈ 1e-3 and modal truncation (30 modes) are both far below 0.2 % of static.
    assert np.max(np.abs(res.stations["s"].deflection_m[on] - expected)) < 0.002 * static_mid
