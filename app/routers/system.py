"""Health and presets."""
from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request

from core import __version__, presets

from ..api_models import Health, PresetInfo, Problem
from ..deps import SettingsDep

router = APIRouter(prefix="/api", tags=["system"])


@router.get("/health", response_model=Health)
def health(settings: SettingsDep, request: Request) -> Health:
    service = getattr(request.app.state, "service", None)
    disk = service.disk.status() if service is not None else None  # (the data directory's use and free space)
    return Health(version=__version__, executor=settings.executor, disk=disk)


@router.get("/presets", response_model=list[PresetInfo])
def list_presets() -> list[PresetInfo]:
    return [PresetInfo(name=n, description=presets.describe(n), href=f"/api/presets/{n}")
            for n in presets.names() + presets.field_names()]


@router.get("/presets/{name}", responses={404: {"model": Problem, "description": "No such preset"}})
def get_preset(name: str) -> dict:
    """A preset as a case file: the paper's case studies (listed by ``GET /api/presets``), and the
    installations of the traffic endpoints (``wim``: ``POST /api/streams``, ``POST /api/wim``)."""
    if name not in presets.all_names():
        raise HTTPException(404, f"unknown preset {name[:64]!r}")
    return presets.preset(name)
