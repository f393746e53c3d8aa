"""``/status``, ``/worlds`` and ``/sim/reset``."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException, Request, Response, status

from app.api.deps import Command, Nav, Read, Settings
from app.api.models import Accepted, ResetRequest, WorldsResponse
from app.api.worlds import WorldRefused, resolve_reset_world
from stack.worlds import WorldFileError, list_worlds

router = APIRouter(tags=["status"])


@router.get("/status", dependencies=[Read], response_model=dict[str, Any])
def get_status(request: Request) -> Response:
    """Measured output frequency and latency of every stage, robot pose and velocity, goal state, the age
    and staleness of each input, the active depth model, and ``service`` (TLS, protected reads, the
    plain-HTTP warning); a snapshot at most 50 ms old. The public door answers it from
    :mod:`app.api.fastpath` with these same bytes; this route documents it."""
    return Response(request.app.state.status_cache.body(), media_type="application/json")


@router.get("/worlds", dependencies=[Read])
def get_worlds(nav: Nav) -> WorldsResponse:
    return WorldsResponse(worlds=list_worlds(), current=nav.world_name)


@router.post("/sim/reset", status_code=status.HTTP_202_ACCEPTED, dependencies=[Command])
def reset_sim(body: ResetRequest, nav: Nav, settings: Settings) -> Accepted:
    """Reload a world (or the current one) with a seed; cancels the goal and clears the maps. ``world``: a
    built-in name or a world file under the service's worlds folders (``serve --worlds-dir``)."""
    try:
        world = None if body.world is None else resolve_reset_world(body.world, settings.worlds_dirs)
        nav.reset_sim(world, body.seed)
    except (WorldRefused, WorldFileError) as err:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, f"world: {err}") from None
    return Accepted(id=f"reset-{nav.world_name}-{nav.seed}", state="accepted")
