"""The operator page in headless Chromium: it loads, draws a costmap frame, and a click sends a goal.

Needs Debian's chromium (``scripts/setup_browser.sh``, run by ``make test``) and Playwright's Python
package; skipped with the reason otherwise. The screenshot lands in ``test-artifacts/``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from app.service import Service, ServiceSettings
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.fakes import fake_stages

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(__file__).resolve().parents[3] / "test-artifacts"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]

pytestmark = pytest.mark.browser


@pytest.fixture
def service():
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    svc = Service(nav, ServiceSettings(port=0, viewer=False, token="browser-token-123"))
    svc.start()
    yield svc
    svc.stop()


def test_page_draws_costmap_and_click_sends_goal(service):
    if not Path(CHROMIUM).exists() and shutil.which("chromium") is None:
        pytest.skip(f"chromium not installed at {CHROMIUM} (scripts/setup_browser.sh installs it)")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright not installed (pip install playwright)"
    )
    ARTIFACTS.mkdir(exist_ok=True)
    nav = service.nav
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 800})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"{service.url}/#token={service.settings.token}")
            page.wait_for_function(
                "Number(document.getElementById('costmap').dataset.frames || 0) >= 1", timeout=15000
            )
            # a pixel of the lethal block is drawn dark (40 x 30 cells on a 640 x 480 canvas: 16 px per cell)
            dark = page.evaluate(
                """() => { const c = document.getElementById('costmap');
                const d = c.getContext('2d').getImageData(360, 288, 1, 1).data;
                return d[0] + d[1] + d[2]; }"""
            )
            assert dark < 150
            page.wait_for_selector(
                "#sliders input[data-key='mapping.costmap.inflation_radius']", timeout=10000
            )
            page.wait_for_function("document.querySelectorAll('#stages tbody tr').length >= 5", timeout=10000)
            box = page.locator("#costmap").bounding_box()
            page.mouse.click(box["x"] + box["width"] * 0.75, box["y"] + box["height"] * 0.25)
            page.wait_for_function("window.consoleState.lastGoal !== undefined", timeout=10000)
            goal = nav.current_goal()
            # the click at 3/4 width, 1/4 height of a 20 m x 15 m map whose corner is (-10, -7.5)
            assert (
                goal is not None
                and goal.x == pytest.approx(5.0, abs=0.3)
                and goal.y == pytest.approx(3.75, abs=0.3)
            )
            page.wait_for_function(
                "document.getElementById('goal-state').textContent !== 'none'", timeout=10000
            )
            page.screenshot(path=str(ARTIFACTS / "console.png"), full_page=True)
            assert not errors, errors
        finally:
            browser.close()
