"""Bridge modes and influence surfaces on a grid, for plotting.

The eigen-solve and the surface are computed on a worker (never in the web process), after the
request has been costed; responses are cached by request, the modes by the shared modes cache.
"""
from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, HTTPException, Request, Response
from pydantic import BaseModel, ConfigDict, Field

from .. import tasks
from ..api_models import ERRORS, InfluenceSurface, Modes, Problem
from ..deps import ServiceDep
from ..schemas import BridgeSchema, StationSchema
from . import FieldLocRoute

router = APIRouter(prefix="/api/bridges", tags=["bridges"], route_class=FieldLocRoute,
                   responses={**ERRORS, 503: {"model": Problem, "description": "A worker died, or it took too long"}})


class Grid(BaseModel):
    model_config = ConfigDict(extra="forbid")

    nx: int = Field(49, ge=2, le=401, description="Grid points along x")
    ny: int = Field(33, ge=1, le=401, description="Grid points along y (one row for a beam)")


class ModesRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    bridge: BridgeSchema
    grid: Grid = Grid()


class InfluenceRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    bridge: BridgeSchema
    station: StationSchema
    response: Literal["deflection", "strain"] = "deflection"
    method: Literal["static", "modal"] = "static"
    grid: Grid = Grid()


def _points(bridge, grid: Grid) -> int:
    return grid.nx * (1 if getattr(bridge, "kind", None) == "beam" else grid.ny)


def _bridge(req, service) -> dict:
    """The request's bridge, confined and costed, as data for the worker."""
    bridge = service.confine_bridge(req.bridge)
    if getattr(bridge, "kind", None) == "plate" and req.grid.ny < 2:
        raise HTTPException(422, [{"loc": ["body", "grid", "ny"], "msg": "a plate needs at least 2 grid points "
                                   "across its width", "type": "value_error"}])
    service.plot_limits(bridge, _points(bridge, req.grid))
    return bridge.model_dump(mode="json")


def _json(data: bytes) -> Response:
    return Response(content=data, media_type="application/json")


@router.post("/modes", summary="Natural frequencies and mode shapes on a grid", response_model=Modes,
             responses={**ERRORS, 200: {"model": Modes}})
async def modes(req: ModesRequest, request: Request, service: ServiceDep) -> Response:
    bridge_data = _bridge(req, service)
    try:
        data = await service.compute("modes", {"bridge": bridge_data, "grid": req.grid.model_dump()},
                                     tasks.modes_task, bridge_data, req.grid.nx, req.grid.ny,
                                     service.limits.as_dict(), is_disconnected=request.is_disconnected)
    except ValueError as exc:  # a modes file that does not read, a bridge the engine refuses
        if hasattr(exc, "field"):
            raise
        raise HTTPException(422, [{"loc": ["body", "bridge"], "msg": service.redact(str(exc)),
                                   "type": "value_error"}]) from None
    return _json(data)


@router.post("/influence", summary="Influence surface of a station on a grid", response_model=InfluenceSurface,
             responses={**ERRORS, 200: {"model": InfluenceSurface}})
async def influence(req: InfluenceRequest, request: Request, service: ServiceDep) -> Response:
    bridge_data = _bridge(req, service)
    station = req.station.model_dump(mode="json")
    try:
        data = await service.compute(
            "influence", {"bridge": bridge_data, "station": station, "response": req.response,
                          "method": req.method, "grid": req.grid.model_dump()},
            tasks.influence_task, bridge_data, station, req.response, req.method, req.grid.nx, req.grid.ny,
            service.limits.as_dict(), is_disconnected=request.is_disconnected)
    except ValueError as exc:  # station off the deck, strain without a bottom fibre, static on imported modes
        if hasattr(exc, "field"):
            raise
        raise HTTPException(422, [{"loc": ["body", "station"], "msg": service.redact(str(exc)),
                                   "type": "value_error"}]) from None
    return _json(data)
