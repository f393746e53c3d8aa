"""The stack's compute threads at a lower OS priority; the API's threads keep theirs."""

from __future__ import annotations

import os
import threading

import pytest

from app.service import priority

pytestmark = pytest.mark.skipif(not priority.supported(), reason="per-thread priorities need Linux /proc")


def _nice_of(th: threading.Thread) -> int:
    return os.getpriority(os.PRIO_PROCESS, th.native_id)


def _parked(name: str, release: threading.Event) -> threading.Thread:
    th = threading.Thread(target=release.wait, name=name, daemon=True)
    th.start()
    return th


def test_compute_threads_are_reniced_and_api_threads_kept():
    base = os.getpriority(os.PRIO_PROCESS, threading.main_thread().native_id)
    target = min(19, base + 1)  # small: the reniced threads of this test process stay so
    release = threading.Event()
    compute = _parked("stage-test", release)
    api = _parked("uvicorn", release)
    worker = _parked("AnyIO worker thread", release)
    try:
        assert priority.renice_compute(target) >= 1
        assert _nice_of(compute) == target
        assert _nice_of(api) == base and _nice_of(worker) == base
        assert os.getpriority(os.PRIO_PROCESS, threading.main_thread().native_id) == base
        assert priority.renice_compute(target) == 0  # already there: nothing to change
        later = _parked("stage-later", release)  # started by a kept thread: the sweep catches it
        assert _nice_of(later) == base
        assert priority.renice_compute(target) == 1 and _nice_of(later) == target
    finally:
        release.set()


def test_zero_leaves_priorities_alone():
    release = threading.Event()
    th = _parked("stage-zero", release)
    try:
        before = _nice_of(th)
        assert priority.renice_compute(0) == 0
        assert _nice_of(th) == before
    finally:
        release.set()


def test_compute_nice_from_the_environment(monkeypatch):
    from pydantic import ValidationError

    from app.service.settings import NICE_ENV, ServiceSettings

    monkeypatch.delenv(NICE_ENV, raising=False)
    assert ServiceSettings(token="t" * 8).compute_nice == 10
    monkeypatch.setenv(NICE_ENV, "0")
    assert ServiceSettings(token="t" * 8).compute_nice == 0
    monkeypatch.setenv(NICE_ENV, "25")
    with pytest.raises(ValidationError):
        ServiceSettings(token="t" * 8)
