"""Dependencies: the running stack, the service settings and the token checks.

The public door (:mod:`app.api.door`) applies the same rules to every request before it reaches a route;
these dependencies repeat them inside the app (so a route is never open by accident) and put the bearer
scheme into the OpenAPI document of the operations that need it.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from app.api.door import UNAUTHORIZED, read_credentials_ok, token_ok
from app.service.settings import ServiceSettings
from stack.runtime import NavStack

_bearer = HTTPBearer(auto_error=False, description="the token printed by `offroad-nav serve`")


def get_stack(request: Request) -> NavStack:
    return request.app.state.nav


def get_settings(request: Request) -> ServiceSettings:
    return request.app.state.settings


def _unauthorized() -> HTTPException:
    return HTTPException(status.HTTP_401_UNAUTHORIZED, UNAUTHORIZED, headers={"WWW-Authenticate": "Bearer"})


def require_token(
    settings: Annotated[ServiceSettings, Depends(get_settings)],
    creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Commanding endpoints: 401 without the right bearer token."""
    if creds is None or not token_ok(creds.credentials, settings.token):
        raise _unauthorized()


def read_access(request: Request, settings: Annotated[ServiceSettings, Depends(get_settings)]) -> None:
    """Read-only endpoints: open unless ``protect_reads`` (then the bearer token or the session cookie).
    Not declared as a security dependency: ``create_app`` documents the scheme on reads only when it is
    enforced."""
    if settings.protect_reads and not read_credentials_ok(request.headers.raw, settings.token):
        raise _unauthorized()


Nav = Annotated[NavStack, Depends(get_stack)]
Settings = Annotated[ServiceSettings, Depends(get_settings)]
Command = Depends(require_token)
Read = Depends(read_access)
