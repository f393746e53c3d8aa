"""A console app over fake stages, driven through ``TestClient(app)`` as a context manager (lifespan runs:
stage threads start and are joined at exit)."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.service import ServiceSettings
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.fakes import fake_stages

TOKEN = "test-token-0123456789"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def nav() -> NavStack:
    config = load_preset("sim-tuned", world="easy")
    return NavStack(config, world="easy", stages=fake_stages(config))


@pytest.fixture
def client(nav: NavStack) -> Iterator[TestClient]:
    settings = ServiceSettings(token=TOKEN, viewer=False, port=8000)
    with TestClient(create_app(nav, settings), base_url="http://127.0.0.1:8000") as c:
        yield c


def poll(fn, timeout: float = 10.0, every: float = 0.02):
    """Call ``fn`` until it returns a truthy value (or fail after ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        out = fn()
        if out:
            return out
        time.sleep(every)
    raise AssertionError("condition not met in time")
