"""Shutdown: after ``Service.stop()`` every thread it started is joined and both ports are free again."""

from __future__ import annotations

import socket
import threading

import httpx

from app.service import Service, ServiceSettings
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.fakes import fake_stages


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        # as a restarted server would: a closed connection's TIME_WAIT must not count as "in use"
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


def test_stop_joins_threads_and_frees_ports():
    before = {t.ident for t in threading.enumerate()}
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    service = Service(nav, ServiceSettings(port=0, viser_port=0, viewer=True, token="shutdown-token-123"))
    service.start()
    port, viser_port = service.port, service.viser_port
    assert port and viser_port
    assert httpx.get(f"{service.url}/status", timeout=5).status_code == 200
    assert httpx.get(f"http://127.0.0.1:{viser_port}", timeout=5).status_code == 200
    assert not _port_free(port) and not _port_free(viser_port)
    started = {t.name for t in threading.enumerate() if t.ident not in before}
    assert {"stage-source", "stage-mapping", "stage-command", "uvicorn", "viewer"} <= started
    service.stop()
    left = [t.name for t in threading.enumerate() if t.ident not in before and t.is_alive()]
    assert not [n for n in left if n.startswith("stage-") or n in ("uvicorn", "viewer")], left
    assert _port_free(port) and _port_free(viser_port)
