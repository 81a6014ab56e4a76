"""The request of the traffic-stream accuracy study (``POST /api/streams/study``, the API's form of
``axleload study stream``)."""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from .base import _Model
from .streams import MAX_STREAM_S
from .wim import WimCaseSchema


class StreamStudyRequestSchema(_Model):
    """Simulate a stream over an installation, weigh it as the installation would (with its detectors
    and without them), and score both against the truth (``stream_accuracy.json``)."""
    __qualname__ = "StreamStudyRequest"  # the name the API and error messages use

    case: WimCaseSchema | None = Field(None, description="The installation with its traffic and noise; default the "
                                       "`wim` preset (`GET /api/presets/wim`)")
    duration: float = Field(600.0, ge=10.0, le=MAX_STREAM_S, description="Length of the record (s)")
    seed: int = Field(1, ge=0, le=2**31 - 1, description="Seed of the traffic and the noise")
    setting: Literal["realistic", "idealised"] = Field(
        "realistic", description="realistic: the identification model differs from the truth and is calibrated "
        "with a weighed truck's runs (docs/accuracy.md); idealised: the simulating model")


__all__ = ["StreamStudyRequestSchema"]
