"""The compiled kernels against the plain statements of what they compute: the Newmark step that
solves only the contacts' block (Woodbury identity) against assembling and solving the whole coupled
system, the beam's rotated harmonics against sin/cos, the running median and the banded Cholesky
against SciPy."""
import numpy as np
import pytest

from core.identification import _kernels as ident_kernels
from core.simulation import _kernels
from core.simulation._jit_dense import newmark_steps_dense
from core.bridge.beam import BeamSpec
from core.bridge.plate import PlateSpec
from core.vehicles.roughness import RoughnessSpec
from core.vehicles.road import profile_from_samples
from core.simulation.solver import SolverSettings, Station, simulate
from core.vehicles.vehicle import (DEFAULT_HALF_CAR, DEFAULT_TRUCK, MovingForce, QuarterCar, RigidBodyVehicle,
    SDOFVehicle)

#: Relative to each history's largest magnitude. Both paths solve the same linear system each step
#: with a well-conditioned matrix; they differ only in rounding, which stays near 1e-13 here.
RTOL = 1e-10

SPRUNG_BEAM = BeamSpec(length_m=25.0, flexural_rigidity_nm2=3.5e10 * 1.3901, mass_per_length_kg_m=18358.0,
                       damping_ratio=0.0, n_modes=100)


@pytest.fixture(scope="module")
def slab():
    return PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                     poisson_ratio=0.15, damping_ratio=0.02, n_modes=20, nx=24, ny=16).build()


def _run_both(monkeypatch, *args):
    fast = simulate(*args)
    with monkeypatch.context() as m:
        m.setattr(_kernels, "newmark_steps", newmark_steps_dense)
        dense = simulate(*args)
    return fast, dense


def _histories(res):
    out = {"q": res.modal_displacement, "qd": res.modal_velocity, "qdd": res.modal_acceleration,
           "z": res.vehicle_displacement}
    for ax in res.axles:
        out[f"P{ax.vehicle}.{ax.axle}"] = ax.true_force_n
        out[f"released{ax.vehicle}.{ax.axle}"] = ax.wheel_released.astype(float)
    for name, st in res.stations.items():
        out[f"{name}.w"] = st.deflection_m
        out[f"{name}.a"] = st.acceleration_m_s2
        if st.strain is not None:
            out[f"{name}.eps"] = st.strain
    return out


def _assert_same(fast, dense):
    a, b = _histories(fast), _histories(dense)
    assert a.keys() == b.keys()
    for key in a:
        scale = np.max(np.abs(b[key])) if b[key].size else 0.0
        assert np.max(np.abs(a[key] - b[key]), initial=0.0) <= RTOL * max(scale, 1e-300), key


def test_sprung_mass_beam_matches_dense_solve(monkeypatch):
    """The validation set's sprung-mass beam: 100 modes, one contact, 1001 steps."""
    beam = SPRUNG_BEAM.build()
    vehicle = SDOFVehicle(mass_kg=5750.0, stiffness_n_m=1.595e6, damping_ns_m=0.0, speed_m_s=25.0)
    fast, dense = _run_both(monkeypatch, beam, [vehicle], None, [Station("mid", 12.5)],
                            SolverSettings(time_step_s=0.001, integrator="newmark"))
    _assert_same(fast, dense)
    assert fast.stations["mid"].deflection_m.max() * 1e3 == pytest.approx(0.4185, rel=0.005)


@pytest.mark.parametrize("vehicles", [
    [RigidBodyVehicle(kind="truck", speed_m_s=12.0, lateral_position_m=2.0, track_m=1.8, **DEFAULT_TRUCK)],
    [SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0, lateral_position_m=2.0),
     QuarterCar(sprung_mass_kg=4500.0, unsprung_mass_kg=500.0, suspension_stiffness_n_m=1e6,
                suspension_damping_ns_m=1e4, tyre_stiffness_n_m=3.5e6, tyre_damping_ns_m=2e3, speed_m_s=14.0,
                lateral_position_m=6.0, start_position_m=-4.0, acceleration_m_s2=1.5),
     MovingForce(load_n=40e3, speed_m_s=8.0, lateral_position_m=4.0, start_position_m=-2.0)],
], ids=["truck-two-wheels-per-axle", "three-vehicles"])
def test_slab_with_rough_road_matches_dense_solve(monkeypatch, slab, vehicles):
    """Several contacts (wheel pairs, several vehicles, a bare force), damping, a rough road."""
    stations = [Station("S1", 3.2, 2.0), Station("S5", 6.0, 4.0)]
    fast, dense = _run_both(monkeypatch, slab, vehicles, RoughnessSpec(phi0_m3=64e-6, seed=3), stations,
                            SolverSettings(time_step_s=0.002, integrator="newmark", free_vibration_s=0.3))
    _assert_same(fast, dense)


def test_loss_of_contact_matches_dense_solve(monkeypatch):
    """A step in the road throws the wheels off the deck: the released-contact path of the step."""
    beam = BeamSpec(length_m=20.0, flexural_rigidity_nm2=2e10, mass_per_length_kg_m=1e4, damping_ratio=0.02,
                    n_modes=30).build()
    x = np.array([-30.0, 5.0, 5.02, 60.0])
    road = profile_from_samples(x, np.array([0.0, 0.0, -0.05, -0.05]))
    vehicle = RigidBodyVehicle(kind="half_car", speed_m_s=20.0, start_position_m=-5.0, **DEFAULT_HALF_CAR)
    fast, dense = _run_both(monkeypatch, beam, [vehicle], road, [Station("m", 10.0)],
                            SolverSettings(time_step_s=0.0005, integrator="newmark"))
    assert any(ax.wheel_released.any() for ax in dense.axles)  # the case does exercise the release
    _assert_same(fast, dense)


def test_beam_shapes_and_slopes_match_the_closed_form():
    """The rotated harmonics the solver tabulates agree with sin/cos of each mode to ~j·1e-16."""
    beam = BeamSpec(length_m=25.0, flexural_rigidity_nm2=4.9e10, mass_per_length_kg_m=18358.0, n_modes=400).build()
    x = np.linspace(0.0, 25.0, 2001)
    shapes, slopes = beam.shapes_and_slopes(x)
    assert np.max(np.abs(shapes - beam.shapes(x))) <= 1e-12 * np.max(np.abs(beam.shapes(x)))
    assert np.max(np.abs(slopes - beam.shapes(x, dx_order=1))) <= 1e-12 * np.max(np.abs(beam.shapes(x, dx_order=1)))


@pytest.mark.parametrize("n, size, columns", [(2201, 101, 1), (50, 51, 2), (7, 7, 3), (2, 3, 1), (1, 1, 1)])
def test_running_median_equals_scipy_median_filter(n, size, columns):
    """Same values as ``scipy.ndimage.median_filter(mode="nearest")``, ties included (a median is a sample)."""
    import scipy.ndimage

    rng = np.random.default_rng(n)
    x = np.abs(rng.normal(size=(n, columns)))
    x[::5] = x[0]
    out = np.empty_like(x)
    ident_kernels.running_median(x, size, out)
    assert np.array_equal(out, scipy.ndimage.median_filter(x, size=(size, 1), mode="nearest"))


@pytest.mark.parametrize("n, kd", [(1201, 2), (300, 5), (4, 3)])
def test_banded_cholesky_matches_lapack(n, kd):
    import scipy.linalg

    rng = np.random.default_rng(kd)
    ab = rng.normal(size=(kd + 1, n))
    ab[kd] = 2.0 * kd + 3.0 + rng.random(n)  # diagonally dominant: positive definite
    for k in range(1, kd + 1):
        ab[kd - k, :k] = 0.0  # LAPACK's layout leaves these unused
    rhs = rng.normal(size=(n, 3))
    expected = scipy.linalg.cho_solve_banded((scipy.linalg.cholesky_banded(ab), False), rhs)
    cb = ab.copy()
    assert ident_kernels.banded_cholesky(cb) == 0
    assert np.max(np.abs(cb - scipy.linalg.cholesky_banded(ab))) <= 1e-14 * np.max(np.abs(cb))
    x = rhs.copy()
    ident_kernels.banded_cholesky_solve(cb, x)
    assert np.max(np.abs(x - expected)) <= 1e-13 * np.max(np.abs(expected))
    bad = ab.copy()
    bad[kd, 2] = -1.0
    assert ident_kernels.banded_cholesky(bad) == 3  # the leading minor of order 3 is not positive


def test_plate_shapes_and_slopes_along_wheel_lines_match_shapes(slab):
    """The line-by-line evaluation the solver uses agrees with the plate's own shapes and slopes."""
    x = np.concatenate([np.linspace(0.0, 12.0, 801), [0.0, 12.0, 6.0]])
    y = np.where(np.arange(x.size) % 3 == 0, 2.0, 6.1)
    y[-1] = 8.0  # on the edge
    shapes, slopes = slab.shapes_and_slopes(x, y)
    assert np.max(np.abs(shapes - slab.shapes(x, y))) <= 1e-13 * np.max(np.abs(shapes))
    assert np.max(np.abs(slopes - slab.shapes(x, y, dx_order=1))) <= 1e-13 * np.max(np.abs(slopes))


def test_decayed_modes_are_flushed_to_zero_not_left_subnormal(slab):
    """Modes the wheel barely excites decay through the subnormal range in a long free-vibration
    tail (which slows every step several times over); the step loops set them to exactly 0."""
    integrator = "rk4"  # whose damping of the highest modes takes them there within seconds
    vehicle = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0,
                          lateral_position_m=4.0, start_position_m=-0.5)
    res = simulate(slab, [vehicle], None, [Station("S", 6.0, 4.0)],
                   SolverSettings(free_vibration_s=6.0, integrator=integrator))
    for states in (res.modal_displacement, res.modal_velocity):
        magnitude = np.abs(states[states != 0.0])
        assert magnitude.size and magnitude.min() >= np.finfo(float).tiny  # nothing subnormal
    # and something did decay to zero: the flush is exercised, not vacuous
    assert np.count_nonzero(res.modal_displacement[-1] == 0.0) > 0
