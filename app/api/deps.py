"""Dependencies: the running stack, the service settings and the bearer-token check."""

from __future__ import annotations

import secrets
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from app.service.settings import ServiceSettings
from stack.runtime import NavStack

_bearer = HTTPBearer(auto_error=False, description="the token printed by `offroad-nav serve`")


def get_stack(request: Request) -> NavStack:
    return request.app.state.nav


def get_settings(request: Request) -> ServiceSettings:
    return request.app.state.settings


def _check(settings: ServiceSettings, creds: HTTPAuthorizationCredentials | None) -> None:
    if creds is None or not secrets.compare_digest(creds.credentials.encode(), settings.token.encode()):
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            "missing or invalid bearer token (header Authorization: Bearer <token>)",
            headers={"WWW-Authenticate": "Bearer"},
        )


def require_token(
    settings: Annotated[ServiceSettings, Depends(get_settings)],
    creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Commanding endpoints: 401 without the right bearer token."""
    _check(settings, creds)


def read_access(
    settings: Annotated[ServiceSettings, Depends(get_settings)],
    creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Read-only endpoints: open unless ``protect_reads``."""
    if settings.protect_reads:
        _check(settings, creds)


Nav = Annotated[NavStack, Depends(get_stack)]
Settings = Annotated[ServiceSettings, Depends(get_settings)]
Command = Depends(require_token)
Read = Depends(read_access)
