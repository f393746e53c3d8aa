"""``Service``: the REST API on uvicorn (in a background thread) over a running ``NavStack``.

``start()`` returns when the port is bound and the stack's threads are ready (the app's lifespan starts
them); ``stop()`` asks uvicorn to exit, which runs the lifespan's shutdown (viewer stopped, stage threads
joined) and frees the ports.
"""

from __future__ import annotations

import logging
import threading
import time

import uvicorn

from app.service.settings import ServiceSettings
from stack.runtime import NavStack

log = logging.getLogger(__name__)


def _viewer_factory(nav: NavStack, settings: ServiceSettings):
    from app.viewer import Viewer

    viewer = Viewer(nav, host=settings.host, port=settings.viser_port)
    viewer.start()
    return viewer


class Service:
    """The console: stack + REST API + (optionally) the Viser scene, in this process."""

    def __init__(self, nav: NavStack, settings: ServiceSettings | None = None):
        from app.api import create_app  # app.api imports app.service.settings: import here, not at the top

        self.nav = nav
        self.settings = settings or ServiceSettings()
        self.app = create_app(
            nav, self.settings, viewer_factory=_viewer_factory if self.settings.viewer else None
        )
        config = uvicorn.Config(
            self.app,
            host=self.settings.host,
            port=self.settings.port,
            log_level="warning",
            lifespan="on",
            ws="websockets-sansio",
            http="auto",  # httptools when installed
            loop="auto",  # uvloop when installed
            timeout_graceful_shutdown=3,
        )
        self.server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The bound REST port (useful with ``port=0``)."""
        for srv in getattr(self.server, "servers", []) or []:
            for sock in srv.sockets:
                return int(sock.getsockname()[1])
        return self.settings.port

    @property
    def viser_port(self) -> int | None:
        viewer = getattr(self.app.state, "viewer", None)
        return None if viewer is None else viewer.port

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.settings.host in ("0.0.0.0", "") else self.settings.host
        return f"http://{host}:{self.port}"

    def start(self, *, timeout: float = 120.0) -> None:
        """Serve in a background thread; returns once the API answers (raises ``RuntimeError`` otherwise)."""
        self._thread = threading.Thread(target=self.server.run, name="uvicorn", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout
        while not self.server.started:
            if not self._thread.is_alive():
                raise RuntimeError(f"the API server did not start (port {self.settings.port} in use?)")
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError("the API server did not start in time")
            time.sleep(0.02)

    def stop(self, *, timeout: float = 20.0) -> None:
        """Shut down: uvicorn exits, the lifespan stops the viewer and joins the stage threads."""
        self.server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                log.warning("API server thread still alive after %.0f s", timeout)
            self._thread = None
