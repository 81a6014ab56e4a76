"""Calibration with a known truck: stiffness factor, influence line (matrix method), free vibration."""
import dataclasses

import numpy as np
import pytest

from core import BeamSpec, MovingForce, SolverSettings, Station, simulate
from core.field.calibration import free_vibration_modes, influence_line, mass_factor, stiffness_factor
from core.responses.influence import influence_surface

BEAM = BeamSpec(length_m=25.0, flexural_rigidity_nm2=4.9e10, mass_per_length_kg_m=18358.0, damping_ratio=0.02,
                n_modes=8)


def _crossing(spec, speed=10.0, load=1.0e5, tail_s=0.0):
    bridge = spec.build()
    force = MovingForce(load_n=load, speed_m_s=speed, start_position_m=-1.0)
    res = simulate(bridge, [force], None, [Station("mid", 12.5), Station("q", 6.25)],
                   SolverSettings(time_step_s=0.002, integrator="newmark", free_vibration_s=tail_s))
    return bridge, force, res


@pytest.mark.parametrize("true_factor", [0.95, 1.04])
def test_stiffness_factor_recovered_to_half_a_percent(true_factor):
    # The "field" bridge is the model with EI × factor; records are its simulated dynamic response.
    truth = dataclasses.replace(BEAM, flexural_rigidity_nm2=BEAM.flexural_rigidity_nm2 * true_factor)
    _, force, res = _crossing(truth)
    model = BEAM.build()
    x = res.axles[0].position_x_m
    measured = np.stack([res.stations[n].deflection_m for n in ("mid", "q")], axis=1)
    predicted = np.stack([force.load_n * influence_surface(model, Station(n, xs))(x)
                          for n, xs in (("mid", 12.5), ("q", 6.25))], axis=1)
    factor, residual = stiffness_factor(measured, predicted, 0.002, model.frequencies_hz[0])
    assert factor == pytest.approx(true_factor, rel=0.005)
    assert residual < 2.0


def _midspan_line(x, L, ei):
    """Closed-form deflection at midspan per unit load at x (simply supported beam), m/N."""
    a = np.minimum(x, L - x)
    return np.where((x > 0) & (x < L), a * (3 * L**2 - 4 * a**2) / (48 * ei), 0.0)


def test_influence_line_matrix_method_recovers_the_closed_form():
    L, ei, v, dt = 25.0, 4.9e10, 15.0, 0.002
    t = np.arange(0.0, (L + 12.0) / v, dt)
    offsets = np.array([0.0, 4.2, 5.5])
    loads = np.array([60e3, 85e3, 85e3])
    X = (-1.0 + v * t)[:, None] - offsets[None, :]
    clean = sum(p * _midspan_line(X[:, a], L, ei) for a, p in enumerate(loads))
    record = clean + 0.01 * np.std(clean) * np.random.default_rng(4).standard_normal(t.size)
    line = influence_line(record, X, loads, L)
    xs = np.linspace(0.5, L - 0.5, 97)
    peak = _midspan_line(np.array([L / 2]), L, ei)[0]
    assert np.max(np.abs(line(xs) - _midspan_line(xs, L, ei))) < 0.01 * peak
    assert line.residual_percent < 2.0


def test_free_vibration_of_synthetic_decay():
    dt = 0.001
    t = np.arange(0.0, 2.0, dt)
    sig = (np.exp(-0.02 * 2 * np.pi * 3.2 * t) * np.cos(2 * np.pi * 3.2 * t * np.sqrt(1 - 0.02**2))
           + 0.4 * np.exp(-0.03 * 2 * np.pi * 12.5 * t) * np.sin(2 * np.pi * 12.5 * t * np.sqrt(1 - 0.03**2)))
    sig = sig + 0.01 * np.random.default_rng(0).standard_normal(t.size)
    fv = free_vibration_modes(sig, dt, n_modes=2)
    np.testing.assert_allclose(fv.frequencies_hz, [3.2, 12.5], rtol=2e-3)
    np.testing.assert_allclose(fv.damping_ratios, [0.02, 0.03], rtol=0.15)


def test_free_vibration_after_a_crossing_gives_the_first_frequency():
    bridge, force, res = _crossing(BEAM, speed=20.0, tail_s=3.0)
    t_exit = (BEAM.length_m + 1.0) / 20.0
    after = res.time_s > t_exit + 0.05
    fv = free_vibration_modes(res.stations["mid"].deflection_m[after], 0.002, n_modes=1)
    assert fv.frequencies_hz[0] == pytest.approx(bridge.frequencies_hz[0], rel=2e-3)
    assert fv.damping_ratios[0] == pytest.approx(0.02, rel=0.15)


def test_mass_factor_from_frequencies():
    # Stiffness × 0.95 and mass × 1.03 → frequency ratio √(0.95/1.03).
    assert mass_factor(0.95, np.sqrt(0.95 / 1.03)) == pytest.approx(1.03)
