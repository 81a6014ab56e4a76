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


def _number_nodes(node, path=""):
    """Every (path, schema) of a JSON schema that types a number."""
    if isinstance(node, dict):
        if node.get("type") == "number":
            yield path, node
        for key, value in node.items():
            yield from _number_nodes(value, f"{path}.{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _number_nodes(value, f"{path}[{i}]")


def test_openapi_document_refuses_subnormal_numbers_as_the_validation_does():
    """Every number of the case schema whose range reaches a subnormal says ``not (−tiny < x < tiny,
    x ≠ 0)``: a JSON Schema validator of the OpenAPI document then refuses 1e-310 where the case
    validation does, and still admits 0 and the smallest normal number."""
    import sys

    import jsonschema_rs
    import pytest
    from pydantic import ValidationError

    from app.schemas import CaseSchema

    schema = CaseSchema.model_json_schema()
    numbers = list(_number_nodes(schema))
    reaching = [(p, n) for p, n in numbers if n.get("minimum", n.get("exclusiveMinimum", -1)) < sys.float_info.min]
    assert len(reaching) >= 20 and all("not" in n for _, n in reaching), [p for p, n in reaching if "not" not in n]
    assert all("not" not in n for _, n in numbers if n.get("minimum", 0) >= sys.float_info.min)
    validator = jsonschema_rs.validator_for(schema)
    case = {"bridge": {"kind": "beam", "length": 20.0, "flexural_rigidity": 1.33e10, "mass_per_length": 1e4},
            "vehicles": [{"kind": "sdof", "speed": 10.0, "mass": 1e4, "stiffness": 1e6, "damping": 0.0}]}
    for damping in (0.0, sys.float_info.min, 1e3):
        case["vehicles"][0]["damping"] = damping
        assert validator.is_valid(case), damping
        CaseSchema.model_validate(case)
    case["vehicles"][0]["damping"] = 1e-310
    assert not validator.is_valid(case)
    with pytest.raises(ValidationError, match="subnormal"):
        CaseSchema.model_validate(case)


def test_per_axle_lists_state_their_lengths():
    """A half car has two axles: its per-axle lists say so in the schema (minItems = maxItems = 2),
    and a list of three is refused with the field named; a truck's lists hold 2..MAX_AXLES values."""
    import pytest
    from pydantic import ValidationError

    from app.schemas.vehicles import HalfCarVehicleSchema

    props = HalfCarVehicleSchema.model_json_schema()["properties"]
    for name in ("unsprung_masses", "suspension_stiffness", "suspension_damping", "tyre_stiffness", "tyre_damping"):
        assert (props[name]["minItems"], props[name]["maxItems"]) == (2, 2), name
    with pytest.raises(ValidationError, match="tyre_stiffness"):
        HalfCarVehicleSchema.model_validate({"kind": "half_car", "speed": 10.0, "tyre_stiffness": [1e6, 1e6, 1e6]})
    from app.budget import MAX_AXLES
    from app.schemas.vehicles import TruckVehicleSchema

    truck = TruckVehicleSchema.model_json_schema()["properties"]
    assert (truck["tyre_damping"]["minItems"], truck["tyre_damping"]["maxItems"]) == (2, MAX_AXLES)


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


def test_file_names_refuse_control_characters_in_the_openapi_document():
    """The modes file and the identification's model file: the document's pattern refuses a NUL byte
    or another control character, as the service's confinement does (with its own message)."""
    import jsonschema_rs

    from app.schemas import CaseSchema

    validator = jsonschema_rs.validator_for(CaseSchema.model_json_schema())
    case = {"bridge": {"kind": "modal", "file": "deck modes é.json"},
            "vehicles": [{"kind": "force", "load": 1e4, "speed": 10.0}]}
    assert validator.is_valid(case)
    identified = {**case, "stations": [{"name": "s", "x": 1.0}],
                  "identification": {"stations": ["s"], "method": "crossing", "model": {"file": "model é.json"}}}
    assert validator.is_valid(identified)
    for bad in ("a\u0000.json", "a\n.json", "a\u007f.json"):
        assert not validator.is_valid({**case, "bridge": {"kind": "modal", "file": bad}}), repr(bad)
        ident = {**identified["identification"], "model": {"file": bad}}
        assert not validator.is_valid({**identified, "identification": ident}), repr(bad)
