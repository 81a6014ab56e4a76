"""Field-realistic identification: model error, detector kinematics, calibration, residual, lines only."""
import dataclasses

import numpy as np
import pytest

from core.bridge.perturb import ModelError
from core.bridge.plate import PlateSpec
from core.cases.case import Case, run_case
from core.field.detectors import DetectorSpec
from core.field.model import CalibrationSpec, IdentificationModel, KinematicsSpec
from core.identification import IdentificationSettings, NoiseSpec
from core.simulation.metrics import axle_errors
from core.vehicles.roughness import RoughnessSpec
from core.simulation.solver import SolverSettings, Station
from core.vehicles.vehicle import SDOFVehicle

TRUTH = PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                  poisson_ratio=0.15, damping_ratio=0.03, n_modes=12, nx=24, ny=16)
STATIONS = (Station("S1", 3.2, 2.0), Station("S2", 6.0, 2.0), Station("S4", 3.2, 4.0), Station("S5", 6.0, 4.0))
SETTINGS = IdentificationSettings(stations=("S5",), method="crossing", inertia="sensors",
                                  accelerometers=("S1", "S2", "S4"), noise=NoiseSpec(level=0.0, seed=1))
#: The model's error against the truth: E × 0.95, density × 1.03, damping 2 % for 3 %, coarser mesh, fewer modes.
REALISTIC = ModelError(stiffness_factor=0.95, mass_factor=1.03, damping_ratio=0.02, n_modes=8, mesh=(12, 8))


def sdof(speed=10.0):
    return SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=speed,
                       lateral_position_m=2.0, start_position_m=-10.0)


def _case(**kw):
    base = dict(bridge=TRUTH, vehicles=(sdof(),), road=RoughnessSpec(phi0_m3=20e-6, seed=4), stations=STATIONS,
                settings=SolverSettings(), identification=SETTINGS)
    base.update(kw)
    return Case(**base)


def _error(result):
    ax, ident = result.axles[0], result.identification.axles[0]
    return axle_errors(ax.position_x_m, ident.identified_force_n, ax.true_force_n, 12.0)[0]


@pytest.fixture(scope="module")
def same_model():
    return run_case(_case(), cache_dir=False)


@pytest.fixture(scope="module")
def perturbed():
    return run_case(_case(identification_model=IdentificationModel(error=REALISTIC)), cache_dir=False)


def test_perturbed_model_raises_the_error_and_is_labelled(same_model, perturbed):
    # The override works: the same records identified through a wrong model are worse, and say so.
    assert _error(perturbed) > _error(same_model) + 2.0
    same = same_model.to_dict()["identification"]
    assert same["model"]["simulating_model"] is True and "no model error" in same["model"]["label"]
    pert = perturbed.to_dict()["identification"]
    assert pert["model"]["simulating_model"] is False and "stiffness × 0.95" in pert["model"]["label"]
    assert pert["model"]["error"]["mesh"] == (12, 8)


def test_residual_flags_records_the_model_cannot_explain(same_model):
    # Records of a bridge with four low modes and no static part (as another program might give),
    # a fast crossing, identified through the static influence: residual of several %, a warning.
    four = dataclasses.replace(TRUTH, n_modes=4)
    st = dataclasses.replace(SETTINGS, stations=("S1", "S2", "S4", "S5"), influence="static")
    res = run_case(_case(bridge=four, vehicles=(sdof(speed=25.0),), identification=st,
                         settings=SolverSettings(static_correction=False)), cache_dir=False)
    ident = res.identification
    assert ident.residual.relative_percent > 1.5 and ident.warnings
    assert "noise level" in res.to_dict()["identification"]["warnings"][0]
    # "auto" lets these redundant records choose: the modal flexibility explains them better.
    auto = run_case(_case(bridge=four, vehicles=(sdof(speed=25.0),),
                          identification=dataclasses.replace(st, influence="auto"),
                          settings=SolverSettings(static_correction=False)), cache_dir=False).identification
    assert auto.influence == "modal" and auto.influence_residuals["modal"] < auto.influence_residuals["static"]
    # The simulating model explains its own records: no warning.
    assert not same_model.identification.warnings
    assert same_model.identification.residual.relative_percent < 0.5


def test_a_global_stiffness_error_is_invisible_in_the_residual(same_model, perturbed):
    # A uniform stiffness error scales every influence value alike: the loads absorb it and the records
    # are explained as well as by the right model. Only a known truck (calibration) reveals it.
    st = dataclasses.replace(SETTINGS, stations=("S1", "S2", "S4", "S5"))
    right = run_case(_case(identification=st), cache_dir=False)
    wrong = run_case(_case(identification=st, identification_model=IdentificationModel(
        error=ModelError(stiffness_factor=0.97))), cache_dir=False)
    assert _error(wrong) > _error(right) + 2.0
    assert wrong.identification.residual.relative_percent == pytest.approx(
        right.identification.residual.relative_percent, rel=0.2)


def test_calibration_with_a_known_truck_recovers_the_model(same_model, perturbed):
    # One crawl run (5 m/s) of the same vehicle calibrates the perturbed model.
    model = IdentificationModel(error=REALISTIC, calibration=CalibrationSpec(vehicles=(sdof(speed=5.0),)))
    res = run_case(_case(identification_model=model), cache_dir=False)
    block = res.to_dict()["identification"]["model"]["calibration"]
    # Stiffness: the model was 0.95 of the truth, the factor found must be 1/0.95 (mesh error included).
    assert block["stiffness_factor"] * 0.95 == pytest.approx(1.0, abs=0.01)
    assert block["damping_ratio"] == pytest.approx(0.03, abs=0.003)
    assert block["measured_frequency_hz"] == pytest.approx(res.frequencies_hz[0], rel=2e-3)
    assert _error(res) < 0.5 * _error(perturbed)


def test_detector_kinematics_reported_and_close(same_model):
    kin = KinematicsSpec(source="detectors", detectors=DetectorSpec(positions_m=(-6.0, -1.3, 3.1),
                                                                    resolution_s=0.001))
    res = run_case(_case(kinematics=kin), cache_dir=False)
    block = res.to_dict()["identification"]["kinematics"]
    assert block["source"] == "detectors"
    row = block["vehicles"][0]
    # 1 ms over 9.1 m at 10 m/s: the speed is good to ~0.1 %.
    assert abs(row["speed_error_percent"]) < 0.2
    assert _error(res) < _error(same_model) + 1.0


def test_influence_lines_alone_identify_static_weights():
    # Calibrate lines with one crawl run, then identify another crossing through the lines only (no modes).
    from core.bridge.cache import modal_model
    from core.field.model import calibrate, calibration_runs, identify_with_lines
    from core.identification import measurements_from_simulation
    from core.vehicles.kinematics import axle_paths
    from core.simulation.solver import simulate

    settings = dataclasses.replace(SETTINGS, stations=("S1", "S2", "S4", "S5"), inertia="none", method="moses")
    truth = modal_model(TRUTH, cache_dir=False)
    runs = calibration_runs(truth, (sdof(speed=5.0),), RoughnessSpec(phi0_m3=20e-6, seed=4), STATIONS,
                            SolverSettings(), settings, None)
    lines = calibrate(truth, ModelError(), STATIONS, settings, runs).influence_lines
    vehicle = sdof(speed=10.0)
    res = simulate(truth, [vehicle], RoughnessSpec(phi0_m3=20e-6, seed=8), STATIONS, SolverSettings())
    meas = measurements_from_simulation(res, settings)
    ident = identify_with_lines(12.0, 8.0, STATIONS, meas, axle_paths([vehicle], res.time_s), settings, lines)
    w = ident.axles[0].static_weight_n
    assert w == pytest.approx(res.axles[0].static_load_n, rel=0.03)


def test_measured_round_trip_with_detector_hits(tmp_path):
    # Records and detector hits written as CSV, read back, identified: as the simulated identification.
    from core.field.detectors import simulate_hits
    from core.cases.measurements import identify_case, read_records, records_from_simulation, write_records

    kin = KinematicsSpec(source="detectors", detectors=DetectorSpec(positions_m=(-6.0, -1.3, 3.1), resolution_s=0.001))
    st = dataclasses.replace(SETTINGS, stations=("S5",), inertia="sensors")
    case = _case(kinematics=kin, identification=st)
    sim = run_case(case, cache_dir=False)
    hits = simulate_hits(case.vehicles, kin.detectors)
    path = write_records(records_from_simulation(sim, st, hits=hits), tmp_path / "rec.csv")
    assert "# hit,0,0,-6.0," in path.read_text()
    back = read_records(path)
    np.testing.assert_array_equal(back.hits[0].times_s, hits[0].times_s)
    np.testing.assert_array_equal(back.hits[0].positions_m, hits[0].positions_m)
    out = identify_case(case, back, cache_dir=False)
    ident = np.array(out["axles"][0]["identified_force"], dtype=float)
    ok = np.isfinite(ident)
    np.testing.assert_allclose(ident[ok], sim.identification.axles[0].identified_force_n[ok], rtol=1e-6)
    assert out["identification"]["kinematics"]["source"] == "detectors"
    assert out["identification"]["kinematics"]["vehicles"][0]["speed_m_s"] == pytest.approx(10.0, rel=1e-3)


def test_bad_hit_line(tmp_path):
    from core.errors import CaseError
    from core.cases.measurements import read_records

    p = tmp_path / "r.csv"
    p.write_text("# hit,0,x,1.0,0.5\ntime [s],S5.deflection [m]\n0,0\n0.001,0\n0.002,0\n")
    with pytest.raises(CaseError, match="hit line"):
        read_records(p)


def test_group_sharing_prior_on_a_tandem(monkeypatch):
    # The 3-axle truck's tandem (1.3 m): grouped from its spacing, and the prior that its axles share
    # the group's load makes their identified histories better than without it.
    import core.identification.crossing as crossing
    from core.identification.problem import axle_group_pairs
    from core.vehicles.kinematics import axle_paths
    from core.vehicles.vehicle import DEFAULT_TRUCK, RigidBodyVehicle

    truck = RigidBodyVehicle(speed_m_s=10.0, lateral_position_m=2.0, start_position_m=-10.0, **DEFAULT_TRUCK)
    st = dataclasses.replace(SETTINGS, stations=("S1", "S2", "S4", "S5"), inertia="full")
    case = _case(vehicles=(truck,), identification=st)
    assert axle_group_pairs(axle_paths([truck], np.linspace(0, 1, 5))) == ((1, 2),)

    def tandem_errors(result):
        return [axle_errors(result.axles[a].position_x_m, result.identification.axles[a].identified_force_n,
                            result.axles[a].true_force_n, 12.0)[0] for a in (1, 2)]

    with_prior = tandem_errors(run_case(case, cache_dir=False))
    monkeypatch.setattr(crossing, "GROUP_SHARING_STD", 1e9)
    without = tandem_errors(run_case(case, cache_dir=False))
    assert max(with_prior) < max(without)
