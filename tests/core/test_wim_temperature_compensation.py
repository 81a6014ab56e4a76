"""The weighing compensated for the deck's temperature (Installation's temperature compensation).

A 60 s stream of the default installation (seed 4, the idealised setting: the installation's own
bridge as the model, to isolate the temperature) simulated once on the deck as calibrated and once
on a deck 5 K warmer with a stiffness of −0.3 %/K (× 0.985), the same traffic and noise: weighed
as calibrated, every warm weight is 1.5 % heavier; with the deck's measured temperature (20 °C
against a reference of 15 °C) and that coefficient, the weights are those times 0.985, and agree
with the calibrated deck's. Bad inputs are refused
naming the field.
"""
from dataclasses import replace

import numpy as np
import pytest

from core import CaseError, modal_model
from core.wim.installation import default_installation
from core.wim.pipeline import weigh_record
from core.wim.report import to_json
from core.wim.stream import simulate_stream
from core.wim.temperature import TemperatureSpec
from core.wim.traffic import TrafficSpec

K, WARMER = -0.003, 5.0


@pytest.fixture(scope="module")
def streams():
    """The same 60 s of traffic and noise on the deck as calibrated and 5 K warmer."""
    inst = default_installation()
    model = modal_model(inst.bridge)
    out = {}
    for name, temp in (("as calibrated", None), ("warm", TemperatureSpec(stiffness_per_kelvin=K, offset_k=WARMER))):
        out[name] = simulate_stream(model, inst, TrafficSpec(seed=4), 60.0, temperature=temp)
    return inst, model, out


def _gross(result):
    return np.array([v["gross_weight_n"] for v in sorted(result["vehicles"], key=lambda v: v["arrival_s"])])


def test_the_compensation_removes_the_warm_decks_bias(streams):
    inst, model, records = streams
    (cold, truth), (warm, _) = records["as calibrated"], records["warm"]
    reference = weigh_record(cold, inst, model)
    plain = weigh_record(warm, inst, model)
    comp_inst = replace(inst, stiffness_per_kelvin=K, reference_temperature_c=15.0,
                        deck_temperature_c=((0.0, 15.0 + WARMER),))
    compensated = weigh_record(warm, comp_inst, model)
    n_trucks = sum(1 for v in truth.vehicles if v.kind == "truck")
    assert len(reference["vehicles"]) == len(plain["vehicles"]) == len(compensated["vehicles"]) == n_trucks > 3
    before, after = _gross(plain) / _gross(reference) - 1.0, _gross(compensated) / _gross(reference) - 1.0
    # the warm deck's response is 1/0.985 of the calibrated one's: +1.52 %; measured +1.41 to +1.55 %
    # before the compensation (4 trucks), -0.12 to +0.02 % after
    assert np.all(np.abs(before - (1.0 / (1.0 + K * WARMER) - 1.0)) < 0.002), before
    assert np.all(np.abs(after) < 0.002), after
    factor = 1.0 + K * WARMER
    for u, v in zip(plain["vehicles"], compensated["vehicles"]):
        np.testing.assert_allclose(v["axle_loads_n"], np.asarray(u["axle_loads_n"]) * factor, rtol=1e-12)
        np.testing.assert_allclose(v["gross_weight_interval_n"], np.asarray(u["gross_weight_interval_n"]) * factor,
                                   rtol=1e-12)
    assert compensated["temperature_compensation"] == {"stiffness_per_kelvin": K, "reference_c": 15.0}
    assert to_json(compensated)["temperature_compensation"] == compensated["temperature_compensation"]
    assert "temperature_compensation" not in to_json(plain)  # vehicles.json as before without the block
    assert all(e["stiffness_factor"] == pytest.approx(factor) for e in compensated["events"] if e["vehicles"])
    assert "temperature_compensation" not in plain
    assert not any("stiffness_factor" in e for e in plain["events"])


def test_readings_are_interpolated_over_the_record():
    inst = replace(default_installation(), stiffness_per_kelvin=-0.002, reference_temperature_c=10.0,
                   deck_temperature_c=((0.0, 12.0), (100.0, 14.0)))
    assert inst.deck_temperature_at(50.0) == pytest.approx(13.0)
    assert inst.deck_temperature_at(-5.0) == 12.0 and inst.deck_temperature_at(500.0) == 14.0
    assert inst.stiffness_factor(50.0) == pytest.approx(1.0 - 0.002 * 3.0)
    assert default_installation().stiffness_factor(50.0) == 1.0


@pytest.mark.parametrize("fields, field", [
    ({"stiffness_per_kelvin": 0.2, "deck_temperature_c": ((0.0, 20.0),)}, "temperature_compensation.stiffness_per_kelvin"),
    ({"stiffness_per_kelvin": -0.003}, "temperature_compensation.readings"),
    ({"stiffness_per_kelvin": -0.003, "deck_temperature_c": ((0.0, 20.0), (0.0, 21.0))},
     "temperature_compensation.readings.1"),
    ({"stiffness_per_kelvin": -0.003, "deck_temperature_c": ((0.0, float("nan")),)}, "temperature_compensation.readings.0"),
    ({"stiffness_per_kelvin": -0.05, "reference_temperature_c": -50.0, "deck_temperature_c": ((0.0, 70.0),)},
     "temperature_compensation.readings.0"),
    ({"reference_temperature_c": 200.0}, "temperature_compensation.reference"),
])
def test_bad_compensation_inputs_are_refused_naming_the_field(fields, field):
    with pytest.raises(CaseError) as err:
        replace(default_installation(), **fields)
    assert err.value.field == field
