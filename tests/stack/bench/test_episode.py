"""Episodes in the stepped runner on a tiny flat world: determinism, outcomes, start jitter.

CSF is replaced by the exact flat-ground segmentation (height above z = 0) so that these tests exercise the
protocol, not the ground filter.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from app.bench import run_specs
from stack.bench import EpisodeHooks, EpisodeSpec, Protocol, deterministic_line, run_episode, start_jitter
from stack.worlds import load_world


def flat_ground(points: np.ndarray, config, *, warm_start=None):
    """Ground truth on flat terrain at z = 0 (the CSF contract)."""
    h = np.asarray(points, dtype=np.float32)[:, 2]
    return SimpleNamespace(height_above_cloth=h, ground_mask=h < 0.05, cloth=None)


HOOKS = EpisodeHooks(ground_filter=flat_ground)


@pytest.fixture
def tiny_world(tmp_path, monkeypatch):
    monkeypatch.setenv("OFFROAD_NAV_CACHE", str(tmp_path / "cache"))
    data = {
        "name": "tiny",
        "terrain": {"kind": "flat", "extent": [-4.0, 10.0, -6.0, 6.0]},
        "obstacles": [{"kind": "cube", "id": "cube_side", "x": 3.0, "y": 2.5, "z": 0.5, "size": [1, 1, 1]}],
        "goals": {"g": {"x": 5.0, "y": 0.0}},
    }
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_same_seed_same_jsonl(tiny_world):
    specs = [EpisodeSpec("lidar-real-params", tiny_world, "g", 0, 11)]
    a = run_specs(specs, hooks=HOOKS)
    b = run_specs(specs, hooks=HOOKS)
    assert a[0].outcome == "goal_reached" and a[0].success, a[0].reason
    assert deterministic_line(a[0].to_json()) == deterministic_line(b[0].to_json())
    assert a[0].wall["total_s"] > 0  # wall-clock fields exist but stay out of the comparison
    r = a[0]
    assert r.final_distance <= 1.0 + 0.3  # TEB's 1 m goal tolerance, then braking
    assert r.path_length >= 0.9 * (r.reference_length - 1.0)
    assert r.dr == 1.0 and r.spl == pytest.approx(r.reference_length / r.path_length, rel=1e-4)
    xy = np.asarray(r.trajectory)[:, 1:3]
    np.testing.assert_allclose(xy[0], r.start[:2], atol=0.05)


def test_timeout_and_seeded_start_jitter(tiny_world):
    world = load_world(tiny_world)
    protocol = Protocol(timeout_factor=0.0, timeout_margin_s=1.5)
    r = run_episode(
        EpisodeSpec("lidar-real-params", tiny_world, "g", 0, 5), protocol=protocol, world=world, hooks=HOOKS
    )
    assert r.outcome == "timeout" and not r.success
    assert r.t_end == pytest.approx(1.5, abs=0.05)
    assert 0.0 <= r.dr < 0.5
    dx, dy, dyaw = start_jitter(5)
    assert r.start == pytest.approx((dx, dy, dyaw), abs=1e-6)
    jitters = np.array([start_jitter(s) for s in range(200)])
    assert np.abs(jitters[:, :2]).max() <= 0.2 and np.abs(jitters[:, 2]).max() <= np.radians(3.0)
    assert jitters[:, 0].std() > 0.05  # really random across seeds
