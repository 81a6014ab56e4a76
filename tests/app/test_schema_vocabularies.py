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


def _typical_marks(node, path=""):
    """Every (path, schema) of the OpenAPI document's case schema that carries a typical-values mark."""
    if isinstance(node, dict):
        if "anyOf" in node and node.get("type") in ("number", "integer"):
            yield path, node
        for key, value in node.items():
            yield from _typical_marks(value, f"{path}.{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _typical_marks(value, f"{path}[{i}]")


def test_typical_value_marks_admit_exactly_the_bounds():
    """The ``anyOf`` marks that steer schema-driven generators (limits.typical) are [low..high, ≤ low,
    ≥ high] with low..high inside the field's own bounds: they admit every value the bounds admit
    and nothing else, so the document is exactly as strict as before, and no case file changes."""
    from app.schemas import CaseSchema

    marks = list(_typical_marks(CaseSchema.model_json_schema()))
    assert len(marks) >= 15, [p for p, _ in marks]
    for path, node in marks:
        inside, below, above = node["anyOf"]
        assert below == {"maximum": inside["minimum"]} and above == {"minimum": inside["maximum"]}, path
        low = node.get("minimum", node.get("exclusiveMinimum"))
        assert low is not None and node["maximum"] is not None, path
        assert low <= inside["minimum"] < inside["maximum"] <= node["maximum"], path


def test_half_car_per_axle_lists_state_their_length():
    """A half car has two axles: its per-axle lists say so in the schema (minItems = maxItems = 2),
    and a list of three is refused with the field named."""
    import pytest
    from pydantic import ValidationError

    from app.schemas.vehicles import HalfCarVehicleSchema

    props = HalfCarVehicleSchema.model_json_schema()["properties"]
    for name in ("unsprung_masses", "suspension_stiffness", "suspension_damping", "tyre_stiffness", "tyre_damping"):
        assert (props[name]["minItems"], props[name]["maxItems"]) == (2, 2), name
    with pytest.raises(ValidationError, match="tyre_stiffness"):
        HalfCarVehicleSchema.model_validate({"kind": "half_car", "speed": 10.0, "tyre_stiffness": [1e6, 1e6, 1e6]})


def test_examples_still_validate():
    """The case files under examples/ validate against the stricter schema."""
    import json
    from pathlib import Path

    from app.schemas import CaseSchema

    examples = Path(__file__).resolve().parents[2] / "examples"
    cases = [p for p in sorted(examples.glob("*.json")) if "bridge" in json.loads(p.read_text(encoding="utf-8"))]
    assert cases, "no case file under examples/"
    for path in cases:
        CaseSchema.model_validate(json.loads(path.read_text(encoding="utf-8")))
