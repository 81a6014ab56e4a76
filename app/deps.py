"""Request-scoped dependencies, as ``Annotated`` aliases for the routes."""
from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from .service import JobService
from .settings import Settings


def get_service(request: Request) -> JobService:
    return request.app.state.service


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


ServiceDep = Annotated[JobService, Depends(get_service)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
