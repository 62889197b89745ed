"""Dependencies of the routes: the running service."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from app.service import Service


def get_service(request: Request) -> Service:
    """The service built in the lifespan."""
    return request.app.state.service


ServiceDep = Annotated[Service, Depends(get_service)]
