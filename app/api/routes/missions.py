"""``/missions``: waypoints run in order, optionally looping."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, status

from app.api.deps import Command, Nav, Read
from app.api.models import Accepted, MissionRequest, MissionResponse, MissionsResponse
from stack.runtime import plain

router = APIRouter(prefix="/missions", tags=["missions"])


@router.post("", status_code=status.HTTP_202_ACCEPTED, dependencies=[Command])
def post_mission(mission: MissionRequest, nav: Nav) -> Accepted:
    """Run the waypoints in order (each checked as a goal: a 422 names ``waypoints.<i>.x``)."""
    mid = nav.start_mission(
        [(w.x, w.y) for w in mission.waypoints],
        loop=mission.loop,
        frame=mission.frame,
        tolerance=mission.tolerance,
    )
    return Accepted(id=mid)


@router.get("", dependencies=[Read])
def list_missions(nav: Nav) -> MissionsResponse:
    """Every mission kept: the active one and the most recent finished ones (older ones are pruned,
    ``stack.runtime.mission.KEEP_FINISHED``), oldest first."""
    return MissionsResponse(missions=[MissionResponse(**plain(m)) for m in nav.missions().values()])


def _get(nav, mission_id: str) -> MissionResponse:
    m = nav.mission(mission_id)
    if m is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"mission_id: no mission {mission_id!r}")
    return MissionResponse(**plain(m))


@router.get("/{mission_id}", dependencies=[Read], responses={404: {"description": "unknown mission"}})
def get_mission(mission_id: str, nav: Nav) -> MissionResponse:
    return _get(nav, mission_id)


@router.delete("/{mission_id}", dependencies=[Command], responses={404: {"description": "unknown mission"}})
def cancel_mission(mission_id: str, nav: Nav) -> MissionResponse:
    out = _get(nav, mission_id)
    nav.cancel_mission(mission_id)
    if out.state == "active":
        out = out.model_copy(update={"state": "canceled", "reason": "mission canceled"})
    return out
