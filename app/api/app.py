"""The FastAPI application: routes, error shapes, CORS, the static page, and the stack's lifespan."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from app.api.deps import Read
from app.api.door import OPEN_PATHS, door_layers
from app.api.drive import NavDriveActions
from app.api.models import ErrorResponse
from app.api.routes import costmap, drive, goals, missions, params, session
from app.api.routes import status as status_routes
from app.api.stream import SubscriberLimit
from app.service.frames import FrameCache
from app.service.settings import ServiceSettings
from app.service.state import StateFile
from app.service.status_cache import StatusCache
from stack.config import ParamError
from stack.runtime import GoalRejected, NavStack

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).resolve().parents[2] / "static"


def _field(loc: tuple | list) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path")]
    return ".".join(parts) or "body"


def _unprocessable(detail: str, field: str | None, errors: list[dict[str, str]]) -> JSONResponse:
    """The one 422 body (``ErrorResponse``): ``detail``, the first ``field`` at fault, every error."""
    body = {"detail": detail, "field": field, "errors": errors}
    return JSONResponse(body, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)


async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = [{"field": _field(e["loc"]), "message": e["msg"]} for e in exc.errors()]
    detail = "; ".join(f"{e['field']}: {e['message']}" for e in errors)
    return _unprocessable(detail, errors[0]["field"] if errors else None, errors)


async def _param_error(request: Request, exc: ParamError) -> JSONResponse:
    return _unprocessable(str(exc), exc.key, [{"field": k, "message": m} for k, m in exc.errors])


def service_status(settings: ServiceSettings) -> dict[str, Any]:
    """The ``service`` block of ``/status``: how the console is served (the page shows ``warning``)."""
    return {
        "tls": settings.tls,
        "loopback": settings.loopback,
        "protect_reads": settings.protect_reads,
        "warning": settings.transport_warning(),
    }


def _openapi(app: FastAPI, *, protect_reads: bool) -> dict[str, Any]:
    """The OpenAPI document, saying truthfully which operations need the token: every command (declared
    by its dependency) and, when reads are protected, every read but the open documents."""
    if app.openapi_schema is None:
        schema = get_openapi(
            title=app.title, version=app.version, description=app.description, routes=app.routes
        )
        schemes = schema.setdefault("components", {}).setdefault("securitySchemes", {})
        schemes.setdefault("HTTPBearer", {"type": "http", "scheme": "bearer"})
        for path, ops in schema.get("paths", {}).items():
            for method, op in ops.items():
                if method in ("get", "head") and path not in OPEN_PATHS:
                    if protect_reads:
                        op["security"] = [{"HTTPBearer": []}]
                    else:
                        op.pop("security", None)
        app.openapi_schema = schema
    return app.openapi_schema


async def _goal_rejected(request: Request, exc: GoalRejected) -> JSONResponse:
    return _unprocessable(str(exc), exc.field, [{"field": exc.field, "message": exc.reason}])


#: What every route documents for its errors: the one body shape the handlers above produce.
ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorResponse, "description": "a body that is not JSON"},
    401: {"model": ErrorResponse, "description": "missing or wrong bearer token"},
    422: {"model": ErrorResponse, "description": "invalid input (``field`` names it)"},
}


def create_app(
    nav: NavStack,
    settings: ServiceSettings | None = None,
    *,
    manage_stack: bool = True,
    viewer_factory: Callable[[NavStack, ServiceSettings], Any] | None = None,
) -> FastAPI:
    """The console's app over ``nav``. With ``manage_stack`` the lifespan starts the stack's threads (and
    the viewer from ``viewer_factory``) and stops and joins them at shutdown."""
    settings = settings or ServiceSettings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        viewer = None
        if manage_stack:
            await asyncio.to_thread(nav.start)
        try:
            if viewer_factory is not None and settings.viewer:
                viewer = await asyncio.to_thread(viewer_factory, nav, settings)
                app.state.viewer = viewer
            yield
        finally:
            if viewer is not None:
                await asyncio.to_thread(viewer.stop)
            if manage_stack:
                await asyncio.to_thread(nav.stop)

    reads = (
        "Reads (GET, the costmap stream) need it too: the service listens beyond loopback or was started "
        "with `--protect-reads`."
        if settings.protect_reads
        else "Reads (GET, the costmap stream) are open."
    )
    app = FastAPI(
        title="offroad-nav console",
        description="Goals, missions, live mode switching and tuning, status and costmap streaming. "
        "Commanding endpoints need `Authorization: Bearer <token>` (printed by `offroad-nav serve`). "
        + reads,
        version="0.1.0",
        lifespan=lifespan,
    )
    app.state.nav = nav
    app.state.settings = settings
    app.state.frames = FrameCache(nav)
    app.state.status_cache = StatusCache(nav, service=service_status(settings))
    app.state.stream_limit = SubscriberLimit(settings.max_streams_per_client)
    app.state.viewer = None
    if settings.state_file is not None:
        StateFile(settings.state_file).attach(nav, restore=settings.restore_state)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(ParamError, _param_error)
    app.add_exception_handler(GoalRejected, _goal_rejected)
    app.state.drive_actions = NavDriveActions(nav)
    for cls, kwargs in door_layers(settings, app.state.status_cache.body, app.state.drive_actions):
        app.add_middleware(cls, **kwargs)
    for module in (goals, missions, params, status_routes, costmap, session, drive):
        app.include_router(module.router, responses=ERROR_RESPONSES)
    app.openapi = lambda: _openapi(app, protect_reads=bool(settings.protect_reads))  # type: ignore[method-assign]

    @app.get("/console", tags=["status"], dependencies=[Read], responses=ERROR_RESPONSES)
    def console_info(request: Request) -> dict[str, Any]:
        """Where the 3D view is (the page links to it: ``viewer_path`` through the public door, else the
        loopback-only ``viser_port``), the stream path and whether reads need the token."""
        viewer = request.app.state.viewer
        return {
            "viser_port": getattr(viewer, "port", None),
            "viewer_path": "/viewer/" if viewer is not None and settings.front_process else None,
            "ws_path": "/ws/costmap",
            "ws_hz": settings.ws_hz,
            "protect_reads": settings.protect_reads,
        }

    if STATIC_DIR.is_dir():
        app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

        @app.get("/", include_in_schema=False)
        def index() -> FileResponse:
            return FileResponse(STATIC_DIR / "index.html")

    return app
