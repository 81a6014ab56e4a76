"""The wim case file's temperature_compensation and stiffness_tracking blocks: accepted into the installation, bad values
refused naming the field (a 422 over the API, an error line on the CLI)."""
import pytest
from pydantic import ValidationError

from app.schemas.wim import WimCaseSchema
from core import presets


def _case(block):
    case = presets.preset("wim")
    if block is not None:
        case["temperature_compensation"] = block
    return case


def test_the_block_reaches_the_installation():
    inst = WimCaseSchema.model_validate(_case({"stiffness_per_kelvin": -0.003, "reference": 15.0,
                                               "readings": [[0, 20.0], [600, 21.0]]})).to_installation()
    assert inst.compensates_temperature
    assert inst.stiffness_factor(300.0) == pytest.approx(1.0 - 0.003 * 5.5)
    one = WimCaseSchema.model_validate(_case({"stiffness_per_kelvin": -0.003, "reference": 15.0, "deck": 18.0}))
    assert one.to_installation().deck_temperature_c == ((0.0, 18.0),)
    plain = WimCaseSchema.model_validate(_case(None)).to_installation()
    assert not plain.compensates_temperature and plain.stiffness_factor(0.0) == 1.0


@pytest.mark.parametrize("block, where, words", [
    ({"stiffness_per_kelvin": -0.003, "reference": 15.0}, "temperature_compensation", "neither"),
    ({"stiffness_per_kelvin": -0.003, "reference": 15.0, "deck": 18.0, "readings": [[0, 18.0]]},
     "temperature_compensation", "both"),
    ({"stiffness_per_kelvin": -0.003, "reference": 15.0, "readings": [[0, 18.0], [0, 19.0]]},
     "temperature_compensation", "readings.1: times must be finite and increasing"),
    ({"stiffness_per_kelvin": 0.2, "reference": 15.0, "deck": 18.0}, "temperature_compensation.stiffness_per_kelvin",
     "less than or equal to 0.05"),
    ({"stiffness_per_kelvin": -0.003, "reference": 15.0, "readings": [[0, 99.0]]},
     "temperature_compensation.readings.0.1", "less than or equal to 80"),
    ({"stiffness_per_kelvin": -0.05, "reference": -50.0, "deck": 70.0}, "temperature_compensation",
     "readings.0: 70 °C changes the stiffness by 600 %"),
])
def test_bad_blocks_are_refused_naming_the_field(block, where, words):
    with pytest.raises(ValidationError) as err:
        WimCaseSchema.model_validate(_case(block))
    e = err.value.errors()[0]
    assert ".".join(str(p) for p in e["loc"]) == where
    assert words in e["msg"]


def test_stiffness_tracking_reaches_the_installation_and_is_refused_beside_a_thermometer():
    inst = WimCaseSchema.model_validate(_case(None) | {"stiffness_tracking": {"reference_frequency": 9.07}})
    assert inst.to_installation().reference_frequency_hz == 9.07
    both = _case({"stiffness_per_kelvin": -0.003, "reference": 15.0, "deck": 18.0}) | {
        "stiffness_tracking": {"reference_frequency": 9.07}}
    with pytest.raises(ValidationError) as err:
        WimCaseSchema.model_validate(both)
    assert "stiffness_tracking: give either" in err.value.errors()[0]["msg"]
    with pytest.raises(ValidationError) as err:
        WimCaseSchema.model_validate(_case(None) | {"stiffness_tracking": {"reference_frequency": 0}})
    assert err.value.errors()[0]["loc"] == ("stiffness_tracking", "reference_frequency")
