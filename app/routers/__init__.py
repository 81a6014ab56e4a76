"""The API's routers, and the route class they share.

:class:`FieldLocRoute` points a validation error at its field: a model-level check (a pydantic
``model_validator``) can only report at the model's own location, so the schema's checks start
their message with the dotted path of the offending field (``"stations.0: ... is off the deck"``);
the route appends that path to the error's ``loc``, so ``detail[*].loc`` always names the field.
"""
from __future__ import annotations

import json
import re

from fastapi.exceptions import RequestValidationError
from fastapi.routing import APIRoute
from pydantic import ValidationError

from ..errors import too_many_digits

_FIELD_PREFIX = re.compile(r"^(?:Value error, )?([A-Za-z_]\w*(?:\.\w+)*): ")


def with_field_locs(errors) -> list[dict]:
    """Errors whose message starts with ``field.path:`` get that path appended to their ``loc``;
    pydantic's union tags (``vehicles.0.sdof.mass``) are dropped from every ``loc``."""
    from ..schemas import clean_loc

    out = []
    for err in errors:
        err = {**err, "loc": clean_loc(err.get("loc", ()))}
        match = _FIELD_PREFIX.match(str(err.get("msg", ""))) if err.get("type") == "value_error" else None
        if match:
            path = tuple(int(p) if p.isdigit() else p for p in match.group(1).split("."))
            loc = tuple(err.get("loc", ()))
            if loc[-len(path):] != path:
                err = {**err, "loc": (*loc, *path)}
        out.append(err)
    return out


class FieldLocRoute(APIRoute):
    def get_route_handler(self):
        handler = super().get_route_handler()

        async def route_handler(request):
            try:
                return await handler(request)
            except RequestValidationError as exc:
                raise RequestValidationError(with_field_locs(exc.errors()), body=exc.body,
                                             endpoint_ctx=getattr(exc, "endpoint_ctx", None)) from None

        return route_handler


def form_json(text: str, schema, field: str):
    """A multipart form's JSON text field validated by ``schema`` (a 422 at ``body.<field>...``).

    Text that is no JSON, nested too deeply for the parser, or holding an integer too long to read
    (Python's 4300 digits) is a 422 at ``body.<field>`` saying which.
    """
    try:
        return schema.model_validate(json.loads(text))
    except json.JSONDecodeError as exc:
        msg = f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})"
    except RecursionError:
        msg = "not valid JSON here: nested too deeply"
    except ValidationError as exc:
        raise RequestValidationError([{**e, "loc": ("body", field, *e["loc"])} for e in exc.errors()]) from None
    except ValueError as exc:  # an integer literal over Python's digit limit
        msg = too_many_digits() if "digits" in str(exc) else "not valid JSON"
    raise RequestValidationError([{"loc": ("body", field), "msg": msg, "type": "json_invalid"}])
