"""The case-file schema's vocabularies come from the engine's registries, not from copies."""
from app.schemas import IdentificationSchema
from core.identification import strategy_names


def test_schema_method_list_comes_from_the_registry():
    prop = IdentificationSchema.model_json_schema()["properties"]["method"]
    assert tuple(prop["enum"]) == strategy_names()
    assert [s["name"] for s in prop["x-strategies"]] == list(strategy_names())


def test_presets_as_core_cases_equal_what_the_schema_makes_of_them():
    """core.cases.presets.case (used by the studies in core, without pydantic) is the schema's to_core()."""
    from app.schemas import CaseSchema
    from core import presets

    for name in presets.names():
        assert presets.case(name) == CaseSchema.model_validate(presets.preset(name)).to_core(), name


def test_support_options_reach_the_engine():
    """The case file's support options (issue: harder truths) build the beam with end springs: the
    issue's partly fixed 20 m beam has its first frequency at 5.51 Hz where the pinned one has 4.53 Hz."""
    from app.schemas.bridge import BeamBridgeSchema

    beam = {"kind": "beam", "length": 20.0, "flexural_rigidity": 1.33e10, "mass_per_length": 1.0e4, "n_modes": 5}
    pinned = BeamBridgeSchema.model_validate(beam).to_core()
    assert pinned.support_rotational_stiffness == 0.0  # a plain beam keys the modes cache as before
    partly = BeamBridgeSchema.model_validate({**beam, "support_rotational_stiffness": 8.867e8}).to_core().build()
    assert round(float(partly.frequencies_hz[0]), 2) == 5.51
    assert round(float(pinned.build().frequencies_hz[0]), 2) == 4.53
