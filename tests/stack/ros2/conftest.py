"""A loopback DDS configuration on a domain id of its own for each test session."""

from __future__ import annotations

import os
import random
import socket

import pytest

from stack.ros2.config import DdsConfig, loopback_config


def _ports_free(domain_id: int) -> bool:
    """Whether the unicast ports of participant index 0 on ``domain_id`` (RTPS port mapping) are unused."""
    base = 7400 + 250 * domain_id
    for port in (base + 10, base + 11):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return False
    return True


def _session_domain() -> int:
    rng = random.Random(os.getpid())
    for _ in range(50):
        d = rng.randint(100, 230)
        if _ports_free(d):
            return d
    raise RuntimeError("no free DDS domain id in 100..230 on loopback")


SESSION_DOMAIN = _session_domain()


@pytest.fixture
def dds_config() -> DdsConfig:
    """Loopback only (interface lo, multicast off, peer 127.0.0.1) on this session's domain id."""
    return loopback_config(SESSION_DOMAIN)
