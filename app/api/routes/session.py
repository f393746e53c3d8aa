"""``POST /session``: trade the bearer token for the viewer session cookie.

A browser cannot put a header on a page load or a WebSocket, so the 3D view (reached through the public
door at ``/viewer/``) and protected reads also accept a session cookie: HttpOnly, SameSite=Strict and
derived from the token. It never authorises a command; those need the bearer header.
"""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from app.api.deps import Command, Settings
from app.api.door import session_cookie

router = APIRouter(tags=["session"])


@router.post("/session", status_code=status.HTTP_204_NO_CONTENT, dependencies=[Command])
def post_session(settings: Settings) -> Response:
    """Set the session cookie (the page calls this once the operator has entered the token)."""
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    response.headers["Set-Cookie"] = session_cookie(settings.token, secure=settings.tls)
    return response
