"""Requests made of cases: a sweep over a grid of values, an accuracy study, the paper's Table 2."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, StrictInt, field_validator, model_validator

from .base import _Model
from .case import CaseSchema


class SweepSchema(_Model):
    """A base case and a grid of values for dotted paths in it: one job over every combination."""
    __qualname__ = "Sweep"  # the name the API and error messages use

    base: CaseSchema
    grid: dict[str, Annotated[list, Field(min_length=1)]] = Field(
        min_length=1, description="Dotted path → values, e.g. {\"vehicles.0.speed\": [5, 10, 15, 20]}; "
                                  "the cases are the Cartesian product")
    seeds: list[Annotated[int, Field(ge=0)]] | None = Field(
        None, description="Monte Carlo: every grid point is run once per seed (road and noise seeds)")
    case_results: Literal["on_demand", "stored"] = Field(
        "on_demand", description="'on_demand' (default): the sweep keeps each case's summary (its table row); "
                                 "a case's full result (time histories, record views) is recomputed, with the "
                                 "same seeds, the first time it is fetched, and then kept. 'stored': every "
                                 "case's full result is written as the sweep runs (slower, more disk)")


class StudyRequestSchema(_Model):
    """An accuracy study over simulated traffic (the API's form of ``axleload study accuracy``)."""
    __qualname__ = "StudyRequest"  # the name the API and error messages use

    case: CaseSchema | None = Field(None, description="Bridge, stations, road class and identification settings; "
                                                "omitted: the baseline bridge in the realistic setting")
    trucks: int = Field(100, ge=2, le=1000, description="Number of trucks, 2..1000")
    seed: int = Field(1, ge=0, description="Seed of the truck population")


#: Table 2's seeds when none are given, per setting: ``core.table2.DEFAULT_SEEDS`` and ``FIELD_SEEDS`` (as the
#: CLI's; written out so that the web process does not import the study to validate a request).
TABLE2_DEFAULT_SEEDS = {"paper": (1, 2, 3, 4, 5), "field": (6, 7, 8, 9, 10)}


def _table2_presets() -> list[str]:
    """The presets a Table 2 runs (its rows; stated in the OpenAPI document, checked by the validator)."""
    from core import presets

    return list(presets.names())


class Table2RequestSchema(_Model):
    """The paper's Table 2 reproduced as one job (the API's form of ``axleload reproduce table2``)."""
    __qualname__ = "Table2Request"  # the name the API and error messages use

    seeds: list[Annotated[StrictInt, Field(ge=0)]] | None = Field(
        None, min_length=1, max_length=20,
        description="Road and noise seeds, 1 to 20; each row is their mean. Omitted: 1-5 in the paper setting, "
                    "6-10 in the field setting (beside the realistic rows of docs/accuracy.md), as the CLI")
    setting: Literal["paper", "field"] = Field(
        "paper", description="'paper' (default): the paper's idealised rows (the simulating model, exact axle paths), "
                             "deflection and strain, the paper's method and the best one; 'field': every preset in "
                             "realistic setting 2 (partly fixed supports and a softened zone in the truth, the "
                             "nominal pinned slab as the model, detectors, accelerometers S1, S2, S4), deflection, "
                             "before calibration and after the scale and the shape calibrations "
                             "(docs/accuracy.md); about 13 s a preset and seed")
    presets: list[Annotated[str, Field(json_schema_extra=lambda s: s.update(enum=_table2_presets()))]] | None = Field(
        None, min_length=1, max_length=20,
        description="The field setting only: the presets to run (default every one), e.g. [\"baseline\"]")

    @field_validator("presets")
    @classmethod
    def _known_presets(cls, value):
        if value is None:
            return value
        names = _table2_presets()
        unknown = [v for v in value if v not in names]
        if unknown:
            raise ValueError(f"no preset {unknown[0]!r}; the presets are {', '.join(names)}")
        if len(set(value)) != len(value):
            raise ValueError("each preset at most once")
        return value

    @model_validator(mode="after")
    def _presets_of_field(self):
        if self.presets is not None and self.setting != "field":
            raise ValueError("presets: only the field setting runs a choice of presets (the paper setting runs "
                             "every row of the paper's Table 2, which share their simulations)")
        return self

    def resolved_seeds(self) -> list[int]:
        """The seeds given, or the setting's own (1-5 for 'paper', 6-10 for 'field')."""
        return list(self.seeds) if self.seeds is not None else list(TABLE2_DEFAULT_SEEDS[self.setting])
