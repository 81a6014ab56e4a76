"""Requests made of cases: a sweep over a grid of values, an accuracy study."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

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
