"""Requests of the traffic jobs: a simulated stream (``POST /api/streams``) and the weighing of a
record (``POST /api/wim``, ``POST /api/wim/records``), both over an installation case
(:class:`~app.schemas.wim.WimCaseSchema`)."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from .base import _Model
from .wim import WimCaseSchema

#: The longest stream simulated over the API (s), as ``axleload stream simulate`` (the service's
#: budget, app/budget.py, usually refuses a shorter one first).
MAX_STREAM_S = 14400.0


class StreamRequestSchema(_Model):
    """A traffic stream to simulate over an installation: the record, its truth and force histories."""
    __qualname__ = "StreamRequest"  # the name the API and error messages use

    case: WimCaseSchema = Field(description="The installation with its traffic and noise (`GET /api/presets/wim`)")
    duration: float | None = Field(None, gt=0, le=MAX_STREAM_S, description="Length of the record (s); default the "
                                   "case's traffic.duration")
    seed: int | None = Field(None, ge=0, description="Seed of the traffic and the noise; default the case's "
                                                      "traffic.seed")
    format: Literal["auto", "csv", "h5"] = Field("auto", description="The record's file: measurements CSV or HDF5; "
                                                 "'auto': CSV up to 600 s, HDF5 beyond (as the CLI)")

    def resolved(self) -> tuple[float, int]:
        """The duration (s) and seed the stream runs with."""
        traffic = self.case.traffic
        return (traffic.duration if self.duration is None else self.duration,
                traffic.seed if self.seed is None else self.seed)


class LegalLimitsSchema(_Model):
    """Legal limits the traffic report checks (kN); the defaults are the EU's (Directive 96/53/EC)."""
    __qualname__ = "LegalLimits"  # the name the API and error messages use

    single_axle: float = Field(115.0, gt=0, le=10_000, description="Single (driving) axle (kN)")
    tandem: float = Field(190.0, gt=0, le=10_000, description="Tandem (kN)")
    tridem: float = Field(240.0, gt=0, le=10_000, description="Tridem (kN)")
    gross: float = Field(400.0, gt=0, le=100_000, description="Gross vehicle weight (kN)")


class WimOptionsSchema(_Model):
    """How a record is weighed (the options of ``axleload wim``)."""
    __qualname__ = "WimOptions"  # the name the API and error messages use

    window: float = Field(300.0, ge=1, le=1e6, description="Seconds of record processed at once")
    overlap: float = Field(30.0, ge=0, le=1e6, description="Overlap of consecutive windows (s)")
    model_uncertainty: float = Field(0.0, ge=0, le=0.5, description="Relative standard uncertainty of the model's "
                                     "scale added to each interval (e.g. 0.01)")
    limits: LegalLimitsSchema = LegalLimitsSchema()

    @model_validator(mode="after")
    def _windows(self):
        if self.overlap >= self.window:
            raise ValueError(f"overlap: must be shorter than the window ({self.window:g} s), got {self.overlap:g}")
        return self


class WimRequestSchema(_Model):
    """Weigh the record of a finished stream job through an installation (the dashboard's "simulate,
    then weigh"); a record of your own goes to ``POST /api/wim/records``."""
    __qualname__ = "WimRequest"  # the name the API and error messages use

    case: WimCaseSchema = Field(description="The installation (its bridge is the identification model; its traffic "
                                            "and noise blocks are not used)")
    stream: str = Field(min_length=1, max_length=64, description="Id of a successful stream job: its record is weighed")
    options: WimOptionsSchema = WimOptionsSchema()


__all__ = ["LegalLimitsSchema", "MAX_STREAM_S", "StreamRequestSchema", "WimOptionsSchema", "WimRequestSchema"]
