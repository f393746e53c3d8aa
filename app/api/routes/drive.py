"""``/drive``: arm the robot, stop it, renew the operator's deadman.

``POST /drive/stop`` and ``POST /drive/heartbeat`` are answered by the public door's fast path
(:mod:`app.api.drive`: the body is never read, so nothing about it can hold a stop back); these routes
document them and answer the same way. Arming is an ordinary command: the gate applies it before its next
tick (it never refuses one; the other stop conditions still hold the robot while they last).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Request, Response, status

from app.api.deps import Command, Nav, Read
from app.api.drive import HEARTBEAT_PATH, STOP_PATH, drive_request
from app.api.models import ArmRequest, DriveResponse, ErrorResponse, StopResponse

router = APIRouter(prefix="/drive", tags=["drive"])

_UNAVAILABLE = {503: {"model": ErrorResponse, "description": "the stack process could not be told"}}


@router.get("", dependencies=[Read])
def get_drive(nav: Nav) -> DriveResponse:
    """Whether arming is required, armed, why not, and the deadman's age and timeout."""
    return DriveResponse(**nav.drive_status())


@router.post("/arm", status_code=status.HTTP_202_ACCEPTED, dependencies=[Command])
def post_arm(nav: Nav, body: Annotated[ArmRequest | None, Body()] = None) -> DriveResponse:
    """Arm the robot: it moves from the command gate's next tick on (toward the current goal, if any) and,
    with a deadman in force, stops and disarms unless ``POST /drive/heartbeat`` renews it in time. Arming
    renews the deadman itself."""
    nav.arm()
    return DriveResponse(**{**nav.drive_status(), "armed": True, "reason": None})


@router.post(
    STOP_PATH.removeprefix("/drive"),
    response_model=StopResponse,
    dependencies=[Command],
    responses=_UNAVAILABLE,
)
def post_stop(request: Request) -> Response:
    """Stop now and disarm: a zero command at once, zero from every gate tick until the robot is armed
    again (the goal is kept: arming resumes it; cancel it first to not). No body is read."""
    code, content = drive_request(request.app.state.drive_actions, STOP_PATH)
    return Response(content, status_code=code, media_type="application/json")


@router.post(
    HEARTBEAT_PATH.removeprefix("/drive"),
    status_code=status.HTTP_204_NO_CONTENT,
    dependencies=[Command],
    responses=_UNAVAILABLE,
)
def post_heartbeat(request: Request) -> Response:
    """Renew the operator's deadman (the page sends one every 0.5 s while armed). No body is read."""
    code, content = drive_request(request.app.state.drive_actions, HEARTBEAT_PATH)
    return Response(content or None, status_code=code, media_type="application/json" if content else None)
