"""The operator page in headless Chromium: it loads, draws a costmap frame, and a click sends a goal.

Needs Debian's chromium (``scripts/setup_browser.sh``, run by ``make test``) and Playwright's Python
package; skipped with the reason otherwise. The screenshot lands in ``test-artifacts/``.
"""

from __future__ import annotations

import shutil
import time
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


@pytest.fixture
def guarded_service(tmp_path):
    """Reads need the token too (the page trades it for a session cookie and sends it on the stream)."""
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    settings = ServiceSettings(
        port=0, viewer=False, token="browser-token-456", protect_reads=True, presets_dir=tmp_path / "presets"
    )
    svc = Service(nav, settings)
    svc.start()
    yield svc
    svc.stop()


def _click_map(page, fx: float, fy: float) -> None:
    box = page.locator("#costmap").bounding_box()
    page.mouse.click(box["x"] + box["width"] * fx, box["y"] + box["height"] * fy)


def test_mission_panel_and_presets_with_protected_reads(guarded_service):
    if not Path(CHROMIUM).exists() and shutil.which("chromium") is None:
        pytest.skip(f"chromium not installed at {CHROMIUM} (scripts/setup_browser.sh installs it)")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright not installed (pip install playwright)"
    )
    ARTIFACTS.mkdir(exist_ok=True)
    service, nav = guarded_service, guarded_service.nav
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 1100})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"{service.url}/#token={service.settings.token}")
            page.wait_for_function(
                "Number(document.getElementById('costmap').dataset.frames || 0) >= 1", timeout=15000
            )
            page.wait_for_function("document.querySelectorAll('#preset-select option').length >= 2")
            # mission mode: clicks add waypoints (no goal is sent); one is removed again
            page.check("input[name='click'][value='mission']")
            _click_map(page, 0.25, 0.25)  # (-5, 3.75) on the 20 m x 15 m map whose corner is (-10, -7.5)
            _click_map(page, 0.5, 0.5)  # (0, 0): removed below
            _click_map(page, 0.75, 0.75)  # (5, -3.75)
            assert page.locator("#waypoints li").count() == 3 and nav.current_goal() is None
            page.locator("#waypoints li").nth(1).locator("button.remove").click()
            assert page.locator("#waypoints li").count() == 2
            page.check("#mission-loop")
            page.click("#mission-start")
            page.wait_for_selector("#missions tbody td.active", timeout=10000)
            (mission,) = nav.missions().values()
            assert mission.state == "active" and mission.loop is True
            (x0, y0), (x1, y1) = mission.waypoints
            assert (x0, y0) == (pytest.approx(-5.0, abs=0.3), pytest.approx(3.75, abs=0.3))
            assert (x1, y1) == (pytest.approx(5.0, abs=0.3), pytest.approx(-3.75, abs=0.3))
            assert page.locator("#waypoints li").count() == 0  # the draft is now the active mission
            page.screenshot(path=str(ARTIFACTS / "console-mission.png"), full_page=True)
            page.click("#mission-cancel")
            page.wait_for_selector("#missions tbody td.canceled", timeout=10000)
            assert page.locator("#missions tbody td.active").count() == 0
            (mission,) = nav.missions().values()
            assert mission.state == "canceled"
            # a refused name shows the 422's field and detail
            page.fill("#preset-name", "not a name!")
            page.click("#preset-save")
            page.wait_for_function("document.getElementById('preset-error').textContent.includes('name')")
            # save the live params as a user preset: it is written and selected in the list
            page.fill("#preset-name", "field-tuned")
            page.click("#preset-save")
            saved = "#preset-select option[value='field-tuned']"
            page.wait_for_selector(saved, state="attached", timeout=10000)
            assert page.input_value("#preset-select") == "field-tuned"
            assert page.text_content("#preset-error") == ""
            assert (service.settings.presets_dir / "field-tuned.yaml").is_file()
            # load a built-in preset from the selector
            page.select_option("#preset-select", "real-params")
            page.click("#preset-load")
            page.wait_for_function("document.getElementById('summary').textContent.includes('real-params')")
            assert nav.config.name == "real-params"
            page.screenshot(path=str(ARTIFACTS / "console-presets.png"), full_page=True)
            assert not errors, errors
        finally:
            browser.close()


@pytest.fixture
def armed_service():
    """A robot that must be armed (as on a live source), with a 1 s deadman."""
    config = load_preset("sim-tuned")
    safety = config.safety.model_copy(update={"require_arm": True, "heartbeat_timeout_s": 1.0})
    config = config.model_copy(update={"safety": safety})
    nav = NavStack(config, stages=fake_stages(config))
    svc = Service(nav, ServiceSettings(port=0, viewer=False, token="browser-token-789"))
    svc.start()
    yield svc
    svc.stop()


def test_arm_heartbeat_and_escape_stops(armed_service):
    if not Path(CHROMIUM).exists() and shutil.which("chromium") is None:
        pytest.skip(f"chromium not installed at {CHROMIUM} (scripts/setup_browser.sh installs it)")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright not installed (pip install playwright)"
    )
    ARTIFACTS.mkdir(exist_ok=True)
    service, nav = armed_service, armed_service.nav
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 800})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"{service.url}/#token={service.settings.token}")
            page.wait_for_function(
                "document.getElementById('drive-state').textContent === 'DISARMED'"
                " && document.getElementById('drive-detail').textContent.includes('not armed')",
                timeout=15000,
            )
            nav.set_goal(9.0, 0.0)
            page.click("#arm")
            page.wait_for_function(
                "document.getElementById('drive-state').textContent === 'ARMED'", timeout=10000
            )
            page.wait_for_function("window.consoleState.heartbeatsSent >= 4", timeout=10000)
            # four renewals at 0.5 s: well past the 1 s deadman, and the robot still armed and driving
            assert nav.drive_status()["armed"] and nav.latest("cmd").v > 0.5
            page.screenshot(path=str(ARTIFACTS / "console-armed.png"), full_page=True)
            page.focus("#heartbeat-period")  # Esc stops whatever has the focus
            page.keyboard.press("Escape")
            page.wait_for_function(
                "document.getElementById('drive-state').textContent === 'DISARMED'", timeout=5000
            )
            deadline = time.monotonic() + 5.0
            while nav.drive_status()["reason"] != "operator_stop" and time.monotonic() < deadline:
                time.sleep(0.02)
            assert nav.drive_status() | {"heartbeat_age_s": None} == {
                "required": True,
                "armed": False,
                "reason": "operator_stop",
                "heartbeat_age_s": None,
                "heartbeat_timeout_s": 1.0,
            }
            assert nav.latest("cmd").v == 0.0
            sent = page.evaluate("window.consoleState.heartbeatsSent")
            time.sleep(1.2)  # disarmed: the page stops renewing
            assert page.evaluate("window.consoleState.heartbeatsSent") == sent
            assert not errors, errors
        finally:
            browser.close()
