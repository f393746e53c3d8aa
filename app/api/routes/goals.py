"""``/goals``: one goal at a time, NavigateToPose-like."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, status

from app.api.deps import Command, Nav, Read
from app.api.models import Accepted, GoalRequest, GoalResponse
from stack.runtime import plain

router = APIRouter(prefix="/goals", tags=["goals"])


@router.post("", status_code=status.HTTP_202_ACCEPTED, dependencies=[Command])
def post_goal(goal: GoalRequest, nav: Nav) -> Accepted:
    """Navigate to (x, y); replaces the current goal (and a running mission)."""
    gid = nav.set_goal(goal.x, goal.y, frame=goal.frame, tolerance=goal.tolerance)
    return Accepted(id=gid)


@router.get("/current", dependencies=[Read], responses={404: {"description": "no goal yet"}})
def get_current(nav: Nav) -> GoalResponse:
    """State (active | succeeded | aborted | canceled), reason, distance and time remaining, recoveries."""
    goal = nav.current_goal()
    if goal is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "no goal has been set")
    return GoalResponse(**plain(goal))


@router.delete("/current", dependencies=[Command], responses={404: {"description": "no goal yet"}})
def cancel_current(nav: Nav) -> GoalResponse:
    """Cancel the goal and stop the robot (the command gate zeroes the velocity at its next tick)."""
    goal = nav.current_goal()
    if goal is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "no goal has been set")
    nav.cancel_goal()
    data = plain(goal)
    if data["state"] == "active":
        data.update(state="canceled", reason="canceled by operator")
    return GoalResponse(**data)
