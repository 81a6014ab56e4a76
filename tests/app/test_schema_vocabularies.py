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
