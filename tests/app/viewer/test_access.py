"""The 3D view's commands need a session: a client of the Viser port without the console's session cookie
(or from another origin) cannot set or cancel a goal or change a parameter; one with it can."""

from __future__ import annotations

import time

import pytest

from app.viewer import Viewer
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.fakes import fake_stages
from tests.app.viewer import viser_client

TOKEN = "viewer-token-123456"
# straight down at (-9, -2): behind the fake robot and 9 m away, so no goal is reached during a test
CLICK = viser_client.scene_click((-9.0, -2.0, 10.0), (0.0, 0.0, -1.0))


@pytest.fixture
def nav():
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    nav.start()
    yield nav
    nav.stop()


def _commands(viewer: Viewer) -> list[bytes]:
    panel = viewer.panel
    return [
        viser_client.gui_update(panel.handles["ground.csf.rigidness"], 2.0),
        viser_client.gui_update(panel.handles["perception.mode"], "mono"),
        CLICK,
    ]


def _cancel_button(viewer: Viewer):
    gui = viewer.server.gui
    return next(
        h for h in gui._gui_input_handle_from_uuid.values() if getattr(h, "label", "") == "Cancel goal"
    )


def test_goal_cancel_and_params_without_a_session_do_nothing(nav):
    viewer = Viewer(nav, port=0, hz=20.0)  # no authorize: no client may command
    try:
        viewer.start()
        url = f"ws://127.0.0.1:{viewer.port}/"
        viser_client.send(url, _commands(viewer))
        assert nav.param("ground.csf.rigidness") == 6 and nav.mode == "lidar"
        assert nav.current_goal() is None
        assert viewer.panel.handles["ground.csf.rigidness"].value == 6  # the moved control is put back
        gid = nav.set_goal(-9.0, 1.0)
        viser_client.send(url, [viser_client.gui_update(_cancel_button(viewer), True)])
        goal = nav.current_goal()
        assert goal.id == gid and goal.state == "active"
    finally:
        viewer.stop()


def test_a_session_from_an_allowed_origin_commands(nav):
    from app.api.door import SESSION_COOKIE, session_ok, session_value

    def authorize(headers) -> bool:
        return session_ok(headers.get("cookie"), TOKEN) and headers.get("origin") in (None, "http://ok")

    viewer = Viewer(nav, port=0, hz=20.0, authorize=authorize)
    try:
        viewer.start()
        url = f"ws://127.0.0.1:{viewer.port}/"
        cookie = {"Cookie": f"{SESSION_COOKIE}={session_value(TOKEN)}"}
        # the right cookie from a page of another origin: still refused
        viser_client.send(url, _commands(viewer), headers=cookie, origin="http://evil.example")
        assert nav.param("ground.csf.rigidness") == 6 and nav.current_goal() is None
        # a wrong cookie: refused
        viser_client.send(url, _commands(viewer), headers={"Cookie": f"{SESSION_COOKIE}=forged"})
        assert nav.param("ground.csf.rigidness") == 6 and nav.current_goal() is None
        # the session: the same messages command the robot
        viser_client.send(url, _commands(viewer), headers=cookie, origin="http://ok")
        # the callbacks run on viser's thread pool: wait for them (a loaded machine is slow to run them)
        deadline = time.monotonic() + 10.0
        while not (nav.param("ground.csf.rigidness") == 2 and nav.mode == "mono" and nav.current_goal()):
            assert time.monotonic() < deadline, (nav.param("ground.csf.rigidness"), nav.mode)
            time.sleep(0.05)
        goal = nav.current_goal()
        assert goal is not None and (goal.x, goal.y) == (-9.0, -2.0)
        viser_client.send(url, [viser_client.gui_update(_cancel_button(viewer), True)], headers=cookie)
        assert nav.current_goal().state == "canceled"
    finally:
        viewer.stop()


def _button(viewer: Viewer, label: str):
    gui = viewer.server.gui
    return next(h for h in gui._gui_input_handle_from_uuid.values() if getattr(h, "label", "") == label)


def test_the_stop_button_disarms_only_for_a_session_and_the_panel_shows_it(nav):
    import time

    from app.api.door import SESSION_COOKIE, session_ok, session_value

    viewer = Viewer(nav, port=0, hz=20.0, authorize=lambda h: session_ok(h.get("cookie"), TOKEN))
    try:
        viewer.start()
        url = f"ws://127.0.0.1:{viewer.port}/"
        assert "ARMED" in viewer.h["drive_md"].content and "DISARMED" not in viewer.h["drive_md"].content
        press = [viser_client.gui_update(_button(viewer, "STOP"), True)]
        viser_client.send(url, press)  # no session: nothing happens
        assert nav.drive_status()["armed"]
        viser_client.send(url, press, headers={"Cookie": f"{SESSION_COOKIE}={session_value(TOKEN)}"})
        assert nav.latest("cmd").v == 0.0 and nav.latest("cmd").reason == "disarmed"
        deadline = time.monotonic() + 5.0
        while "DISARMED" not in viewer.h["drive_md"].content and time.monotonic() < deadline:
            time.sleep(0.02)
        assert "DISARMED" in viewer.h["drive_md"].content and "operator stop" in viewer.h["drive_md"].content
        assert not nav.drive_status()["armed"]
    finally:
        viewer.stop()
