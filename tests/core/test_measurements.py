"""Measured records: the CSV reader (units, BOM, line numbers) and identification from records
(the layout checks ``run`` makes, axles on the span, the case's strain formula, the noise block)."""
import io
from dataclasses import replace

import numpy as np
import pytest

from core import SolverSettings, Station
from core.bridge.plate import PlateSpec
from core.cases.case import Case, identify_simulated, run_case
from core.errors import CaseError
from core.identification import IdentificationSettings, NoiseSpec
from core.cases.measurements import (NOISE_NOTE, Records, identify_case_records, identify_records,
    measured_result_dict, read_records, records_from_simulation)
from core.responses.stations import check_layout
from core.vehicles.vehicle import SDOFVehicle

SLAB = PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                 poisson_ratio=0.15, damping_ratio=0.02, n_modes=8, nx=12, ny=8)
STATIONS = (Station("S4", 3.2, 4.0), Station("S5", 6.0, 4.0))


@pytest.fixture(scope="module")
def slab():
    return SLAB.build()


def sdof(**kw):
    args = dict(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=20.0, lateral_position_m=2.0,
                start_position_m=-1.0)
    args.update(kw)
    return SDOFVehicle(**args)


def read(text):
    return read_records(io.StringIO(text))


def synthetic(time_s):
    """Records with a plausible deflection at S4 and S5 (a bump while the vehicle is on the span)."""
    t = np.asarray(time_s, float)
    bump = 1e-4 * np.sin(np.pi * np.clip(t / 0.65, 0, 1))
    return Records(time_s=t, channels={("S4", "deflection"): bump, ("S5", "deflection"): 1.2 * bump})


MOSES = IdentificationSettings(stations=("S5",), method="moses", inertia="none")


# ---- reading -------------------------------------------------------------------------------------

@pytest.mark.parametrize("unit, factor", [("m", 1.0), ("mm", 1e-3), ("µm", 1e-6), ("\u03bcm", 1e-6)])
def test_deflection_units_are_converted_to_metres(unit, factor):
    rec = read(f"time [s],S5.deflection [{unit}]\n0,1.5\n0.1,2\n0.2,3\n")
    assert rec.channels[("S5", "deflection")] == pytest.approx(np.array([1.5, 2, 3]) * factor)


@pytest.mark.parametrize("unit, factor", [("-", 1.0), ("", 1.0), ("1", 1.0), ("µε", 1e-6), ("\u03bc\u03b5", 1e-6),
                                          ("ue", 1e-6)])
def test_strain_units(unit, factor):
    rec = read(f"time,S5.strain [{unit}]\n0,10\n0.1,20\n0.2,30\n")
    assert rec.channels[("S5", "strain")] == pytest.approx(np.array([10, 20, 30]) * factor)


@pytest.mark.parametrize("unit, factor", [("m/s2", 1.0), ("m/s^2", 1.0), ("m/s²", 1.0), ("g", 9.80665)])
def test_acceleration_units(unit, factor):
    rec = read(f"time [s],A1.acceleration [{unit}]\n0,1\n0.1,2\n0.2,3\n")
    assert rec.channels[("A1", "acceleration")] == pytest.approx(np.array([1, 2, 3]) * factor)


@pytest.mark.parametrize("header, column, expected", [
    ("time [s],S5.deflection [in]", "S5.deflection [in]", "[m]"),
    ("time [s],S5.deflection []", "S5.deflection []", "[m]"),
    ("time [s],S5.strain [%]", "S5.strain [%]", "[-]"),
    ("time [s],A1.acceleration [m/s]", "A1.acceleration [m/s]", "[m/s2]"),
    ("time [ms],S5.deflection [m]", "time [ms]", "[s]"),
])
def test_other_units_are_refused_naming_column_and_unit(header, column, expected):
    with pytest.raises(CaseError) as e:
        read(f"{header}\n0,1\n1,2\n2,3\n")
    assert e.value.field == "measurements"
    assert repr(column) in e.value.message and f"expected {expected}" in e.value.message


def test_byte_order_mark_before_a_comment_line():
    rec = read("\ufeff# logger export\ntime [s],S5.deflection [m]\n0,1\n0.5,2\n1.0,3\n")
    assert rec.time_s.tolist() == [0, 0.5, 1.0]


def test_byte_order_mark_in_a_file(tmp_path):
    path = tmp_path / "m.csv"
    path.write_bytes("# µ comment\ntime,S5.deflection\n0,1\n1,2\n2,3\n".encode("utf-8-sig"))
    assert read_records(path).channels[("S5", "deflection")].tolist() == [1, 2, 3]
    path.write_bytes(b"time,S5.deflection\n0,1\n1,2\n2,\xff\n")
    with pytest.raises(CaseError, match="not UTF-8"):
        read_records(path)


@pytest.mark.parametrize("body, message", [
    ("0,1\n1,2\n2,x\n", "row 7: not a number in column 'S5.deflection'"),
    ("0,1\n1,2\n2\n", "row 7: 1 values, the header has 2"),
    ("0,1\n1,2\n2,nan\n", "row 7: values must be finite numbers"),
    ("0,1\n1,2\n1,3\n", "row 7: time must increase strictly"),
    ("0,1\n1,2\n3,3\n", "row 7: the time step must be uniform"),
])
def test_row_numbers_are_lines_of_the_file(body, message):
    # Lines 1-2 comments, 3 blank, 4 header, 5-7 data (with CRLF line ends).
    text = "# one\n# two\n\ntime,S5.deflection\n" + body
    with pytest.raises(CaseError) as e:
        read(text.replace("\n", "\r\n"))
    assert message in e.value.message


def test_duplicate_column_is_named():
    with pytest.raises(CaseError, match="duplicate column S5.deflection"):
        read("time,S5.deflection [m],S5.deflection [mm]\n0,1,1\n1,2,2\n2,3,3\n")


# ---- identification from records -----------------------------------------------------------------

@pytest.mark.parametrize("stations, vehicle, field", [
    ((Station("S4", 20.0, 4.0), Station("S5", 6.0, 4.0)), sdof(), "stations.0"),
    ((Station("S4", 3.2, -1.0), Station("S5", 6.0, 4.0)), sdof(), "stations.0"),
    (STATIONS + (Station("S5", 1.0, 1.0),), sdof(), "stations"),
    (STATIONS, sdof(lateral_position_m=9.0), "vehicles.0.lateral_position"),
    (STATIONS, sdof(speed_m_s=-1.0), "vehicles.0.speed"),
])
def test_identify_makes_the_layout_checks_of_run(slab, stations, vehicle, field):
    with pytest.raises(CaseError) as e:
        check_layout(slab, [vehicle], stations)
    assert e.value.field == field
    with pytest.raises(CaseError) as e:
        identify_records(slab, stations, [vehicle], synthetic(np.arange(0, 0.65, 0.002)), MOSES)
    assert e.value.field == field


def test_unknown_station_names_are_refused(slab):
    with pytest.raises(CaseError) as e:
        identify_records(slab, STATIONS, [sdof()], synthetic(np.arange(0, 0.65, 0.002)),
                         replace(MOSES, stations=("S9",)))
    assert e.value.field == "identification.stations" and "'S9'" in e.value.message


def test_records_with_no_axle_on_the_span_are_refused(slab):
    records = synthetic(100.0 + np.arange(0, 0.65, 0.002))
    with pytest.raises(CaseError) as e:
        identify_records(slab, STATIONS, [sdof()], records, MOSES)
    assert e.value.field == "vehicles"
    msg = e.value.message
    assert "t = 100..100.648 s" in msg and "vehicle 0 is on it at t = 0.05..0.65 s" in msg
    assert "start_position" in msg
    # Partly covered records are fine; the axle counts only where 0 < x < L.
    ident, paths = identify_records(slab, STATIONS, [sdof()], synthetic(np.arange(0.6, 0.8, 0.002)), MOSES)
    assert np.isfinite(ident.axles[0].identified_force_n).sum() == 25  # x = 11.0..11.96 m (t < 0.65 s)
    # A vehicle that starts at x = L has left the span (x = L is over the support): refused.
    with pytest.raises(CaseError, match="vehicle 0 never is"):
        identify_records(slab, STATIONS, [sdof(start_position_m=12.0)], synthetic(np.arange(0, 0.65, 0.002)),
                         MOSES)


def test_identify_uses_the_case_strain_formula(slab):
    """Strains simulated with the three-node formula are identified with it, as from a run."""
    ident = IdentificationSettings(response="strain", stations=("S4", "S5"), method="paper", inertia="none",
                                   regularization=0.0)
    case = Case(bridge=SLAB, vehicles=(sdof(),), stations=STATIONS, identification=ident,
                settings=SolverSettings(time_step_s=0.002, integrator="newmark", strain_formula="three_node"))
    result = run_case(replace(case, identification=None))
    records = records_from_simulation(result, ident)
    measured, _ = identify_case_records(slab, case, records)
    assert measured.settings.strain_formula == "three_node"
    simulated = identify_simulated(slab, case, result)
    assert np.allclose(measured.axles[0].identified_force_n, simulated.axles[0].identified_force_n,
                       equal_nan=True, rtol=1e-9, atol=1e-6)
    exact, _ = identify_records(slab, case.stations, case.vehicles, records, ident)  # the wrong formula
    on = np.isfinite(exact.axles[0].identified_force_n)
    assert not np.allclose(exact.axles[0].identified_force_n[on], measured.axles[0].identified_force_n[on])


def test_result_has_no_noise_settings(slab):
    records = synthetic(np.arange(0, 0.65, 0.002))
    settings = replace(MOSES, noise=NoiseSpec(level=0.05, seed=2))
    ident, paths = identify_records(slab, STATIONS, [sdof()], records, settings)
    block = measured_result_dict(slab, records, ident, paths, [sdof()])["identification"]
    assert block["noise"] is None and block["noise_note"] == NOISE_NOTE
    assert block["method"] == "moses" and block["stations"] == ["S5"]
