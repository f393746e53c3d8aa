"""``Service``: the REST API on uvicorn (in a background thread) over a running ``NavStack``.

``start()`` returns when the port is bound and the stack's threads are ready (the app's lifespan starts
them); ``stop()`` asks uvicorn to exit, which runs the lifespan's shutdown (viewer stopped, stage threads
joined) and frees the ports. With ``settings.front_process`` (the default) the public port belongs to the
front process (:mod:`app.service.front`): the FastAPI app then listens on a loopback port of its own, a
:class:`~app.service.publisher.SnapshotPublisher` thread feeds the front, and the front is the only public
listener (the Viser server always listens on loopback; the front proxies it at ``/viewer/``).
"""

from __future__ import annotations

import json
import logging
import os
import socket
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import uvicorn

from app.service.priority import ComputePriority
from app.service.settings import TOKEN_ENV, ServiceSettings
from stack.runtime import NavStack

log = logging.getLogger(__name__)


def viewer_authorize(settings: ServiceSettings, viser_origins: list[str]):
    """The 3D view's command check: the session cookie, from the view's own origin (the front rewrites a
    proxied client's checked ``Origin`` to it) or an allowed one."""
    from app.api.door import origin_allowed, session_ok

    allowed = [*settings.origins(), *viser_origins]

    def authorize(headers) -> bool:
        return session_ok(headers.get("cookie"), settings.token) and origin_allowed(
            headers.get("origin"), headers.get("host"), "http", allowed
        )

    return authorize


def _viewer_factory(nav: NavStack, settings: ServiceSettings):
    from app.viewer import Viewer

    # loopback only: the public door proxies it; no client commands until the check below is in place
    viewer = Viewer(nav, host="127.0.0.1", port=settings.viser_port, authorize=None)
    viewer.start()
    port = viewer.port  # known once bound (viser_port may be 0)
    viewer.access.authorize = viewer_authorize(
        settings, [f"http://127.0.0.1:{port}", f"http://localhost:{port}"]
    )
    return viewer


def tls_options(settings: ServiceSettings) -> dict[str, Any]:
    """uvicorn's TLS arguments for the public listener (none without a certificate)."""
    if not settings.tls:
        return {}
    return {"ssl_certfile": str(settings.tls_cert), "ssl_keyfile": str(settings.tls_key)}


class Service:
    """The console: stack + REST API + (optionally) the Viser scene, in this process."""

    def __init__(self, nav: NavStack, settings: ServiceSettings | None = None):
        from app.api import create_app  # app.api imports app.service.settings: import here, not at the top

        self.nav = nav
        self.settings = settings or ServiceSettings()
        self.app = create_app(
            nav, self.settings, viewer_factory=_viewer_factory if self.settings.viewer else None
        )
        front = self.settings.front_process
        tls = {} if front else tls_options(self.settings)
        config = uvicorn.Config(
            self.app,
            host="127.0.0.1" if front else self.settings.host,
            port=0 if front else self.settings.port,
            **tls,
            log_level="warning",
            lifespan="on",
            ws="websockets-sansio",
            http="auto",  # httptools when installed
            loop="auto",  # uvloop when installed
            timeout_graceful_shutdown=3,
            access_log=False,
        )
        self.server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None
        self._front: Any = None  # the front process
        self._front_conn: Any = None
        self._front_port: int | None = None
        self._publisher: Any = None
        self._priority = ComputePriority(self.settings.compute_nice)

    @property
    def port(self) -> int:
        """The bound public port (useful with ``port=0``)."""
        if self._front_port is not None:
            return self._front_port
        return self.backend_port

    @property
    def backend_port(self) -> int:
        """The FastAPI app's own port (loopback only when a front process serves the public one)."""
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
        return f"{'https' if self.settings.tls else 'http'}://{host}:{self.port}"

    def start(self, *, timeout: float = 120.0) -> None:
        """Serve in a background thread; returns once the API answers (raises ``RuntimeError`` otherwise)."""
        warning = self.settings.transport_warning()
        if warning:
            log.warning(warning)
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
        if self.settings.front_process:
            try:
                self._start_front(max(1.0, deadline - time.monotonic()))
            except RuntimeError:
                self.stop()
                raise
        self._priority.start()  # after the stage threads and the API's own threads exist

    def _start_front(self, timeout: float) -> None:
        from app.service import front
        from app.service.publisher import SnapshotPublisher

        s = self.settings
        here, there = socket.socketpair()
        env = dict(os.environ)
        env.pop(TOKEN_ENV, None)  # the token travels on the pipe only
        root = str(Path(front.__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        args = {
            "settings": json.loads(s.model_dump_json()),
            "backend": f"http://127.0.0.1:{self.backend_port}",
            "viser_port": self.viser_port,
        }
        # a fresh interpreter (never fork a process that runs threads), the pipe on an inherited socket;
        # the settings (with the token) go over the pipe, never on the command line
        self._front = subprocess.Popen(
            [sys.executable, "-m", "app.service.front", str(there.fileno())],
            pass_fds=[there.fileno()],
            env=env,
            start_new_session=True,  # Ctrl-C goes to the stack process, which stops the front
        )
        there.close()
        here.setblocking(True)
        self._front_conn = Connection(here.detach())
        self._front_conn.send(("args", args))
        try:
            ready = self._front_conn.poll(timeout)
            msg = self._front_conn.recv() if ready else None
        except (EOFError, OSError):
            msg = ("error", f"exited with {self._front.poll()}")
        if msg is None:
            raise RuntimeError("the front process did not start in time")
        if msg[0] != "ready":
            raise RuntimeError(f"the front process did not start: {msg[-1]} (port in use?)")
        self._front_port = int(msg[1])
        self._publisher = SnapshotPublisher(
            self._front_conn,
            self.app.state.frames,
            self.app.state.status_cache,
            self.app.state.drive_actions,
            hz=s.snapshot_hz,
        )
        self._publisher.publish_once()  # /status answers from the first request on
        self._publisher.start()

    def _stop_front(self, timeout: float) -> None:
        if self._publisher is not None:
            self._publisher.stop()
            self._publisher = None
        if self._front_conn is not None:
            try:
                self._front_conn.send(("stop",))
            except OSError:
                pass
        if self._front is not None:
            try:
                self._front.wait(timeout)
            except subprocess.TimeoutExpired:
                log.warning("front process still alive after %.0f s: terminating it", timeout)
                self._front.terminate()
                self._front.wait(2.0)
            self._front = None
        if self._front_conn is not None:
            self._front_conn.close()
            self._front_conn = None
        self._front_port = None

    def stop(self, *, timeout: float = 20.0) -> None:
        """Shut down: the front process exits, then uvicorn, whose lifespan stops the viewer and joins the
        stage threads."""
        self._priority.stop()
        self._stop_front(min(timeout, 5.0))
        self.server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                log.warning("API server thread still alive after %.0f s", timeout)
            self._thread = None
