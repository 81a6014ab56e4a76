"""The base class of every case-file schema class, and the value types they share."""
from __future__ import annotations

import sys
import types
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator


def _refuse_subnormal(key, value) -> None:
    """Subnormal numbers (0 < |x| < 2.2e-308) make the engine divide into infinities: refused."""
    values = value if isinstance(value, list) else [value]
    for v in values[:100_000]:
        if isinstance(v, float) and v != 0.0 and abs(v) < sys.float_info.min:
            raise ValueError(f"{key}: {v!r} is a subnormal number; use 0 or a magnitude of at least "
                             f"{sys.float_info.min:.4g}")


def _refuse_surrogate(key, value) -> None:
    """A lone surrogate (``"\\ud800"`` in JSON text) is no character: refused in any string."""
    values = value if isinstance(value, list) else [value]
    for v in values[:100_000]:
        if isinstance(v, str) and not v.isascii():
            try:
                v.encode("utf-8")
            except UnicodeEncodeError:
                raise ValueError(f"{key}: not valid Unicode text (a lone surrogate, such as \\ud800)") from None


def _json_types(annotation) -> set:
    """The scalar Python types a field annotation admits (Literal values count as their type)."""
    import typing

    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _json_types(typing.get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        return set().union(*(_json_types(a) for a in typing.get_args(annotation)))
    if origin is Literal:
        return {type(v) for v in typing.get_args(annotation)}
    if origin is list:  # a list's items are checked as the list's values
        return set().union(*(_json_types(a) for a in typing.get_args(annotation)))
    if annotation in (bool, int, float, str):
        return {annotation}
    return set()  # models, anything else: not checked here


def _kinds_text(allowed: set) -> str:
    names = {bool: "true/false", int: "an integer", float: "a number", str: "a string"}
    return " or ".join(names[t] for t in (int, float, str, bool) if t in allowed)


#: What ``_refuse_subnormal`` refuses, in JSON Schema words: not (−tiny < x < tiny and x ≠ 0).
_NOT_SUBNORMAL = {"not": {"exclusiveMinimum": -sys.float_info.min, "exclusiveMaximum": sys.float_info.min,
                          "not": {"const": 0}}}


#: A file name as the service's confinement accepts it (app.service.confine_path: no NUL byte or other
#: control character), stated for the OpenAPI document only: the service's own check gives the message.
FILE_NAME_WORDS = {"pattern": "^[^\\u0000-\\u001f\\u007f]*$"}


def _mark_not_subnormal(node) -> None:
    """Add ``_NOT_SUBNORMAL`` to every number schema under ``node`` (a field, a nullable field's branch, a
    list's items) whose range reaches a subnormal, so that the OpenAPI document refuses what the
    validation refuses (and schema-driven generators do not draw subnormals)."""
    if isinstance(node, list):
        for item in node:
            _mark_not_subnormal(item)
        return
    if not isinstance(node, dict) or "$ref" in node:
        return
    if node.get("type") == "number":
        low = node.get("minimum", node.get("exclusiveMinimum", -1.0))
        high = node.get("maximum", node.get("exclusiveMaximum", 1.0))
        if low < sys.float_info.min and high > -sys.float_info.min:
            node.update(_NOT_SUBNORMAL)
    for key in ("anyOf", "oneOf", "items", "prefixItems"):
        if key in node:
            _mark_not_subnormal(node[key])


def _schema_words(schema: dict, cls) -> None:
    """The model's JSON schema, completed with the rules JSON Schema can state (no subnormal numbers)."""
    for prop in schema.get("properties", {}).values():
        _mark_not_subnormal(prop)


class _Model(BaseModel):
    """Base of every case-file schema class.

    Python names end in ``Schema`` so that they never collide with the engine's classes
    (``CaseSchema.to_core()`` is a :class:`core.Case`); the API's names (OpenAPI components, JSON
    schema titles, validation messages) are the case file's own words without the suffix, given by
    each class's ``__qualname__``.
    """

    # Unknown fields are refused so that a typo cannot silently fall back to a default; NaN and
    # infinities are no numbers a case can use.
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False,
                              model_title_generator=lambda cls: cls.__qualname__, json_schema_extra=_schema_words)

    @model_validator(mode="before")
    @classmethod
    def _plain_json(cls, data):
        # Values as JSON types them: no true/false for a number, no "12" for 12 (pydantic would
        # coerce both), no subnormal numbers.
        if isinstance(data, dict):
            for key, value in data.items():
                _refuse_subnormal(key, value)
                _refuse_surrogate(key, value)
                field = cls.model_fields.get(key)
                if field is None or value is None:
                    continue
                allowed = _json_types(field.annotation)
                for item in (value if isinstance(value, list) else [value])[:100_000]:
                    if isinstance(item, bool) and bool not in allowed and allowed:
                        raise ValueError(f"{key}: must be {_kinds_text(allowed)}, not true/false")
                    if isinstance(item, str) and str not in allowed and allowed & {int, float}:
                        raise ValueError(f"{key}: must be {_kinds_text(allowed)}, not a string")
        return data


Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
DampingRatio = Annotated[float, Field(ge=0, lt=1, description="Fraction of critical damping")]
