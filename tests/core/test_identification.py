"""Identification engine: round trip, Moses, regularisation choice, refusals, noise, measured CSV."""
import numpy as np
import pytest

from core.bridge.plate import PlateSpec
from core.errors import CaseError
from core.identification import (IdentificationSettings, Measurements, NoiseSpec, Problem, add_noise, identify,
    measurements_from_simulation)
from core.identification.crossing import _column_median, noise_std
from core.identification.per_step import choose_lambda_per_step, solve_per_step
from core.vehicles.kinematics import AxlePath, axle_paths
from core.responses.influence import influence_surface
from core.cases.measurements import identify_records, read_records, records_from_simulation, write_records
from core.simulation.metrics import axle_errors, cost323_class, error_percent
from core.vehicles.roughness import RoughnessSpec
from core import SolverSettings, Station, simulate
from core.vehicles.vehicle import MovingForce, SDOFVehicle

SLAB = dict(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
            poisson_ratio=0.15, damping_ratio=0.02)
STATIONS = [Station("S1", 3.2, 2.0), Station("S2", 6.0, 2.0), Station("S4", 3.2, 4.0), Station("S5", 6.0, 4.0)]


@pytest.fixture(scope="module")
def slab():
    return PlateSpec(**SLAB, n_modes=20, nx=24, ny=16).build()


def sdof(y=2.0, start=-5.0, speed=10.0):
    return SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=speed,
                       lateral_position_m=y, start_position_m=start)


@pytest.fixture(scope="module")
def baseline_run(slab):
    v = sdof()
    res = simulate(slab, [v], RoughnessSpec(phi0_m3=20e-6, seed=3), STATIONS, SolverSettings())
    return v, res


def run_identification(slab, vehicles, res, **kw):
    s = IdentificationSettings(**kw)
    out = identify(slab, STATIONS, measurements_from_simulation(res, s), axle_paths(vehicles, res.time_s), s)
    errs = [axle_errors(ax.position_x_m, out.axles[i].identified_force_n, ax.true_force_n, 12.0)[0]
            for i, ax in enumerate(res.axles)]
    return out, errs


def test_round_trip_with_the_consistent_model_is_exact(slab, baseline_run):
    """Modal influence surfaces, full inertia and damping, the simulation's own modes: exact."""
    v, res_corrected = baseline_run
    res = simulate(slab, [v], RoughnessSpec(phi0_m3=20e-6, seed=3), STATIONS,
                   SolverSettings(static_correction=False))
    _, errs = run_identification(slab, [v], res, stations=("S5",), method="paper", influence="modal",
                                 include_damping=True, regularization=0.0)
    assert errs[0] < 1e-6
    # With static influence surfaces, on records with the static correction: exact as well.
    _, errs = run_identification(slab, [v], res_corrected, stations=("S5",), method="paper",
                                 include_damping=True, regularization=0.0)
    assert errs[0] < 1e-6


@pytest.mark.parametrize("method", ["paper", "crossing"])
@pytest.mark.parametrize("response", ["deflection", "strain"])
def test_round_trip_on_clean_data_recovers_forces(slab, baseline_run, method, response):
    v, res = baseline_run
    _, errs = run_identification(slab, [v], res, stations=("S5",), method=method, response=response)
    # The paper's method neglects the damping forces (its eq. 23): ~1 %; the whole-crossing method
    # subtracts them and smooths only what the 1 % noise floor allows.
    assert errs[0] < (2.5 if method == "paper" else 0.2)


def test_moses_recovers_constant_loads_exactly_on_quasi_static_data(slab):
    """Records built as Σ W_a · IS(x_a(t)): Moses must return the W_a to round-off."""
    time = np.arange(0, 2.0, 0.002)
    weights = [60e3, 90e3, 70e3]
    offsets = [0.0, 3.5, 4.8]
    paths = [AxlePath(vehicle=0, axle=a, position_x_m=-1.0 + 10.0 * time - off, wheel_y_m=(1.2, 2.8))
             for a, off in enumerate(offsets)]
    responses = {}
    for st in STATIONS[2:]:
        surf = influence_surface(slab, st)
        r = np.zeros_like(time)
        for w, p in zip(weights, paths):
            on = (p.position_x_m >= 0) & (p.position_x_m <= 12)
            for y in p.wheel_y_m:
                r[on] += 0.5 * w * surf(p.position_x_m[on], np.full(on.sum(), y))
        responses[st.name] = r
    meas = Measurements(time_s=time, responses=responses)
    s = IdentificationSettings(stations=("S4", "S5"), method="moses", inertia="none")
    out = identify(slab, STATIONS, meas, paths, s)
    got = [ax.static_weight_n for ax in out.axles]
    assert got == pytest.approx(weights, rel=1e-9)
    assert out.gross_weight_n[0] == pytest.approx(sum(weights), rel=1e-9)


def test_moses_static_weight_of_a_slow_crossing(slab):
    """Physical quasi-static data (a force crawling across) gives the load within 0.2 %."""
    f = MovingForce(load_n=80e3, speed_m_s=0.5, lateral_position_m=2.0)
    res = simulate(slab, [f], None, STATIONS, SolverSettings(time_step_s=0.01, integrator="newmark"))
    out, _ = run_identification(slab, [f], res, stations=("S5",), method="moses", inertia="none")
    assert out.axles[0].static_weight_n == pytest.approx(80e3, rel=2e-3)


def synthetic_problem(noise, seed=0, n=400):
    """One axle, two stations, a smooth load and smooth influence lines vanishing at both ends."""
    t = np.linspace(0, 1, n)
    h = np.stack([np.sin(np.pi * t), np.sin(np.pi * t) ** 2], axis=1)[:, :, None]  # (n, 2, 1)
    F = 1.0 + 0.2 * np.sin(2 * np.pi * 3 * t)
    R = h[:, :, 0] * F[:, None]
    rng = np.random.default_rng(seed)
    R = R + noise * rng.standard_normal(R.shape)
    on = np.ones((n, 1), dtype=bool)
    return Problem(H=h, R=R, on=on, h_scale=1.0), F


@pytest.mark.parametrize("rule", ["gcv", "lcurve"])
def test_lambda_choice_is_sensible_on_a_known_problem(rule):
    problem, F = synthetic_problem(noise=0.05)
    grid = np.logspace(-8, 1, 46)
    errors = [np.mean(np.abs(solve_per_step(problem, lam)[:, 0] - F)) for lam in grid]
    best = min(errors)
    lam = choose_lambda_per_step(problem, rule, grid)
    chosen = np.mean(np.abs(solve_per_step(problem, lam)[:, 0] - F))
    oracle = grid[int(np.argmin(errors))]
    assert chosen < 1.5 * best and oracle / 10 < lam < oracle * 10, (lam, oracle)
    assert chosen < 0.9 * errors[0]


def test_crossing_rules_beat_the_paper_method_under_noise(slab, baseline_run):
    v, res = baseline_run
    paper = run_identification(slab, [v], res, stations=("S5",), method="paper",
                               noise=NoiseSpec(level=0.1, seed=2))[1][0]
    for rule in ("gcv", "lcurve"):
        best = run_identification(slab, [v], res, stations=("S5",), method="crossing", regularization=rule,
                                  noise=NoiseSpec(level=0.1, seed=2))[1][0]
        assert best < 0.5 * paper, rule


def test_crossing_weights_proportional_noise_locally(slab, baseline_run):
    """Noise that scales with the record is weighted per sample, not by one global level."""
    v, res = baseline_run
    noise = NoiseSpec(level=0.1, model="proportional", seed=5)
    paper = run_identification(slab, [v], res, stations=("S5",), method="paper", noise=noise)[1][0]
    best = run_identification(slab, [v], res, stations=("S5",), method="crossing", noise=noise)[1][0]
    assert best < 0.4 * paper


def test_under_determined_is_refused(slab):
    vs = [sdof(y=1.0, start=0.0), sdof(y=6.0, start=-4.0)]
    res = simulate(slab, vs, None, STATIONS, SolverSettings())
    for method in ("paper", "crossing"):
        with pytest.raises(CaseError) as err:
            run_identification(slab, vs, res, stations=("S5",), method=method)
        assert err.value.field == "identification.stations" and "under-determined" in err.value.message
    # Static weights need no more stations than that.
    out, _ = run_identification(slab, vs, res, stations=("S5",), method="moses", inertia="none")
    assert all(ax.static_weight_n > 0 for ax in out.axles)


def test_two_vehicles_with_two_stations(slab):
    vs = [sdof(y=1.0, start=0.0), sdof(y=6.0, start=-4.0)]
    res = simulate(slab, vs, RoughnessSpec(phi0_m3=20e-6, seed=1), STATIONS, SolverSettings())
    _, errs = run_identification(slab, vs, res, stations=("S4", "S5"), method="crossing")
    assert max(errs) < 3.0


def test_sensor_inertia_is_close_to_full(slab, baseline_run):
    v, res = baseline_run
    full = run_identification(slab, [v], res, stations=("S5",), method="crossing")[1][0]
    sensors = run_identification(slab, [v], res, stations=("S5",), method="crossing", inertia="sensors",
                                 accelerometers=("S1", "S2", "S4"))[1][0]
    none = run_identification(slab, [v], res, stations=("S5",), method="crossing", inertia="none")[1][0]
    # The Table 2 reproduction checks the 1-point target on the paper's mesh; this coarser mesh
    # and shorter approach leave a little more.
    assert sensors < full + 1.5
    assert sensors < 0.5 * none


def test_noise_models():
    rng = np.random.default_rng(0)
    clean = np.sin(np.linspace(0, 20, 20000))
    std_noisy = add_noise(clean, NoiseSpec(level=0.1, model="std"), rng)
    assert np.std(std_noisy - clean) == pytest.approx(0.1 * np.std(clean), rel=0.03)
    prop = add_noise(clean, NoiseSpec(level=0.1, model="proportional"), rng)
    ratio = (prop - clean)[np.abs(clean) > 0.5] / clean[np.abs(clean) > 0.5]
    assert np.std(ratio) == pytest.approx(0.1, rel=0.03)
    assert np.array_equal(add_noise(clean, NoiseSpec(level=0.0), rng), clean)
    # The noise estimate from second differences sees white noise, not the smooth signal.
    assert noise_std((clean + 0.01 * rng.standard_normal(clean.size))[:, None])[0] == pytest.approx(0.01, rel=0.05)


@pytest.mark.parametrize("shape", [(1, 1), (2, 3), (7, 2), (2198, 1), (2199, 4)])
def test_column_median_is_numpys_median(shape):
    """The noise estimate's median (one partition of the transposed record) gives numpy's numbers
    exactly, for odd and even lengths, and keeps numpy's NaN rule."""
    a = np.random.default_rng(sum(shape)).standard_normal(shape)
    assert np.array_equal(_column_median(a), np.median(a, axis=0))
    a[0, 0] = np.nan
    assert np.array_equal(_column_median(a), np.median(a, axis=0), equal_nan=True)


def test_noise_is_seeded_and_applied_to_every_channel(baseline_run):
    _, res = baseline_run
    s = IdentificationSettings(stations=("S5", "S4"), accelerometers=("S1",), inertia="sensors",
                               noise=NoiseSpec(level=0.05, seed=7))
    a, b = measurements_from_simulation(res, s), measurements_from_simulation(res, s)
    assert np.array_equal(a.responses["S5"], b.responses["S5"])
    for name in ("S5", "S4"):
        assert not np.array_equal(a.responses[name], res.stations[name].deflection_m)
    assert not np.array_equal(a.accelerations["S1"], res.stations["S1"].acceleration_m_s2)


def test_error_metrics():
    true = np.array([10.0, 10.0, 10.0, 10.0])
    ident = np.array([11.0, np.nan, 9.0, 10.0])
    assert error_percent(ident, true, np.ones(4, bool)) == pytest.approx(100 * 12 / 40)
    full, trimmed = axle_errors(np.array([0.1, 0.5, 6.0, 11.9]), ident, true, 12.0)
    assert full == pytest.approx(30.0) and trimmed == pytest.approx(100 * 1 / 10)
    # Over a support (x = 0 or L) the axle is not counted.
    assert axle_errors(np.array([0.0, 6.0, 7.0, 12.0]), ident, true, 12.0)[0] == pytest.approx(100 * 11 / 20)
    assert cost323_class(4.0, "gross") == "A(5)" and cost323_class(10.0, "axle") == "B+(7)"
    assert cost323_class(40.0) is None


def test_identify_from_measured_csv(tmp_path, slab, baseline_run):
    """A simulated run written to CSV with noise, identified from the file: same as in memory."""
    v, res = baseline_run
    s = IdentificationSettings(stations=("S5",), method="crossing", inertia="sensors",
                               accelerometers=("S1", "S2", "S4"), noise=NoiseSpec(level=0.05, seed=4))
    path = write_records(records_from_simulation(res, s), tmp_path / "measured.csv")
    records = read_records(path)
    assert set(records.channels) == {("S5", "deflection"), ("S1", "acceleration"), ("S2", "acceleration"),
                                     ("S4", "acceleration")}
    ident, paths = identify_records(slab, STATIONS, [v], records, s)
    direct = identify(slab, STATIONS, measurements_from_simulation(res, s), axle_paths([v], res.time_s), s)
    assert np.allclose(ident.axles[0].identified_force_n, direct.axles[0].identified_force_n, equal_nan=True,
                       rtol=1e-9, atol=1e-6)
    err = axle_errors(res.axles[0].position_x_m, ident.axles[0].identified_force_n, res.axles[0].true_force_n, 12.0)
    assert err[0] < 2.0
    with pytest.raises(CaseError) as e:
        identify_records(slab, STATIONS, [v], records, IdentificationSettings(stations=("S5",), inertia="full"))
    assert e.value.field == "identification.inertia"


@pytest.mark.parametrize("text, message", [
    ("time,S5.deflection\n0,1\n0.001,2\n", "at least 3 rows"),
    ("t,S5.deflection\n0,1\n1,2\n2,3\n", "first column must be 'time'"),
    ("time,S5.bogus\n0,1\n1,2\n2,3\n", "column 'S5.bogus'"),
    ("time,S5.deflection\n0,1\n1,2\n2,x\n", "row 4: not a number"),
    ("time,S5.deflection\n0,1\n1,2\n3,3\n", "uniform"),
    ("time,S5.deflection\n0,1\n1,2\n2\n", "row 4: 1 values"),
])
def test_bad_measurement_files(tmp_path, text, message):
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(CaseError) as e:
        read_records(path)
    assert message in e.value.message
