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


def _free_domain(seed: int, avoid: tuple[int, ...] = ()) -> int:
    rng = random.Random(seed)
    for _ in range(50):
        d = rng.randint(100, 230)
        if d not in avoid and _ports_free(d):
            return d
    raise RuntimeError("no free DDS domain id in 100..230 on loopback")


SESSION_DOMAIN = _free_domain(os.getpid())


@pytest.fixture
def dds_config() -> DdsConfig:
    """Loopback only (interface lo, multicast off, peer 127.0.0.1) on this session's domain id."""
    return loopback_config(SESSION_DOMAIN)


@pytest.fixture
def private_dds_config() -> DdsConfig:
    """Loopback only on a domain id no other test of the session uses: a process opens each domain once, with
    one configuration, so a test that needs a configuration of its own (e.g. a trace file) needs its own
    domain."""
    return loopback_config(_free_domain(os.getpid() + 1, avoid=(SESSION_DOMAIN,)))
