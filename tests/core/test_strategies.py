"""The identification strategy registry and the axle kinematics helpers."""
from dataclasses import replace

import numpy as np
import pytest

from core.bridge.beam import BeamSpec
from core.errors import CaseError
from core.identification import (IdentificationSettings, Solution, Strategy, get_strategy, identify,
    measurements_from_simulation, register, strategy_names)
from core.identification.registry import unregister
from core.vehicles.kinematics import (axle_entry_exit_s, axle_paths, crossing_duration_s, max_axles_on_span,
    span_interval_s)
from core import SolverSettings, Station, simulate
from core.vehicles.vehicle import DEFAULT_TRUCK, MovingForce, RigidBodyVehicle


def test_builtin_strategies_are_registered_in_order():
    assert strategy_names() == ("paper", "moses", "crossing")
    assert get_strategy("moses").gives_static_weights and not get_strategy("moses").needs_determined
    with pytest.raises(CaseError, match="identification.method.*'paper', 'moses', 'crossing'"):
        get_strategy("nope")


@pytest.fixture(scope="module")
def beam_run():
    beam = BeamSpec(length_m=20.0, flexural_rigidity_nm2=5e9, mass_per_length_kg_m=1e4, n_modes=8).build()
    force = MovingForce(load_n=1e5, speed_m_s=10.0, start_position_m=-1.0)
    stations = [Station("a", 6.0), Station("b", 10.0)]
    res = simulate(beam, [force], None, stations, SolverSettings(integrator="newmark", time_step_s=0.005))
    return beam, force, stations, res


def test_a_registered_strategy_runs_through_identify(beam_run):
    """A new method is one class: identify() finds it by name and reports its regularisation."""
    beam, force, stations, res = beam_run

    @register
    class Constant(Strategy):
        name = "test-constant"
        summary = "every axle carries 1 kN wherever it is on the span"
        needs_determined = False
        regularized = False
        regularization_meaning = "none"

        def solve(self, problem, settings):
            return Solution(forces_n=np.where(problem.on, 1e3, np.nan), static_weights_n=None,
                            regularization=self.regularization(0.0, settings.regularization))

    try:
        assert "test-constant" in strategy_names()
        s = IdentificationSettings(stations=("a",), method="test-constant", inertia="none")
        out = identify(beam, stations, measurements_from_simulation(res, s), axle_paths([force], res.time_s), s)
        on = (res.axles[0].position_x_m > 0) & (res.axles[0].position_x_m < 20.0)
        assert np.all(out.axles[0].identified_force_n[on] == 1e3)
        assert np.all(np.isnan(out.axles[0].identified_force_n[~on]))
        assert out.method == "test-constant" and out.regularization.rule == "none"
    finally:
        unregister("test-constant")
    assert "test-constant" not in strategy_names()


@pytest.mark.parametrize("reg, rule", [(1e-6, "given"), ("auto", "gcv"), ("lcurve", "lcurve")])
def test_regularization_is_reported_with_its_rule(beam_run, reg, rule):
    beam, force, stations, res = beam_run
    s = IdentificationSettings(stations=("a",), method="paper", inertia="full", regularization=reg)
    out = identify(beam, stations, measurements_from_simulation(res, s), axle_paths([force], res.time_s), s)
    assert out.regularization.rule == rule and "Tikhonov" in out.regularization.meaning
    if rule == "given":
        assert out.regularization.value == reg
    block = replace(res, identification=out).to_dict()["identification"]
    assert block["regularization_rule"] == rule and block["regularization"] == out.regularization.value


def test_axle_times_against_closed_form():
    """Constant speed: entry (x = 0) at (off − x0)/v, exit (x = L) at (L + off − x0)/v."""
    truck = RigidBodyVehicle(**DEFAULT_TRUCK, speed_m_s=12.5, start_position_m=-3.0)
    offsets = truck.linear_model().axle_offsets_m
    for off in offsets:
        t_in, t_out = axle_entry_exit_s(truck, off, 30.0)
        assert t_in == pytest.approx((off + 3.0) / 12.5, rel=1e-14)
        assert t_out == pytest.approx((30.0 + off + 3.0) / 12.5, rel=1e-14)
    assert crossing_duration_s([truck], 30.0) == pytest.approx((30.0 + offsets[-1] + 3.0) / 12.5, rel=1e-14)
    assert span_interval_s(truck, 30.0) == pytest.approx((3.0 / 12.5, (30.0 + offsets[-1] + 3.0) / 12.5))
    # Decelerating: v² = 2·a·d gives the stopping distance; a vehicle that stops on the span never exits.
    slow = MovingForce(load_n=1.0, speed_m_s=10.0, acceleration_m_s2=-2.0, start_position_m=0.0)  # stops at 25 m
    assert axle_entry_exit_s(slow, 0.0, 30.0)[1] == np.inf
    with pytest.raises(CaseError, match="vehicles.0.acceleration"):
        crossing_duration_s([slow], 30.0)
    assert axle_entry_exit_s(slow, 0.0, 20.0)[1] == pytest.approx((10.0 - np.sqrt(100.0 - 80.0)) / 2.0, rel=1e-14)
    assert max_axles_on_span([truck], 30.0) == offsets.size
    paths = axle_paths([truck], np.array([0.0, 1.0]))
    assert [p.axle for p in paths] == list(range(offsets.size))
    assert paths[1].position_x_m == pytest.approx([-3.0 - offsets[1], 9.5 - offsets[1]])
