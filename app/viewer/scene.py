"""The Viser 3D scene of the running stack.

Scene nodes are created once under hierarchical names (``/world/...``, ``/robot``, ``/map/costmap``,
``/plan/global``...) and updated in place inside ``server.atomic()`` by one update thread; a click on the
ground becomes a goal (``NavStack.set_goal``), the panel is generated from the config models. Commands
(goals, cancel, every panel control) are taken only from clients that :class:`~app.viewer.access.
ClientAccess` allows; everyone else gets a read-only view.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.service.encoding import band_and_candidates, costmap_rgba
from app.viewer.access import Authorize, ClientAccess
from app.viewer.controls import ParamPanel
from stack.core import SemanticClass
from stack.runtime import GoalRejected, NavStack

log = logging.getLogger(__name__)

CLASS_COLOURS = {
    SemanticClass.TERRAIN: (150, 130, 95),
    SemanticClass.CUBE: (200, 120, 60),
    SemanticClass.WALL: (160, 160, 155),
    SemanticClass.TRUNK: (100, 70, 40),
    SemanticClass.CROWN: (50, 110, 50),
    SemanticClass.ROCK: (130, 125, 120),
}
STAGES_PLOTTED = ("perception", "mapping", "global_planner", "local_planner", "command")
MAX_POINTS = 60_000


def _segments(path: np.ndarray | list | None, z: float) -> np.ndarray:
    """(N, 2) polyline -> (N-1, 2, 3) segments at height ``z`` ((1, 2, 3) degenerate when empty)."""
    if path is None or len(path) < 2:
        return np.zeros((1, 2, 3), dtype=np.float32)
    p = np.asarray(path, dtype=np.float32)[:, :2]
    p3 = np.concatenate([p, np.full((len(p), 1), z, np.float32)], axis=1)
    return np.stack([p3[:-1], p3[1:]], axis=1)


@dataclass(frozen=True)
class TerrainGrid:
    """Ground heights (ny, nx) (m, NaN where unknown) on the cells of ``grid`` (a costmap's geometry)."""

    grid: Any
    heights: np.ndarray

    def height(self, xy: np.ndarray) -> np.ndarray:
        """(N,) heights under the points (N, 2); NaN outside the grid or where unknown."""
        cells = self.grid.world_to_cell(xy)
        out = np.full(len(xy), np.nan)
        if self.heights.shape != self.grid.data.shape:
            return out
        inside = self.grid.in_bounds(cells)
        out[inside] = self.heights[cells[inside, 0], cells[inside, 1]]
        return out


def ray_terrain_hit(
    origin: np.ndarray,
    direction: np.ndarray,
    ground: TerrainGrid | None,
    z_plane: float,
    *,
    step: float = 0.05,
    max_range: float = 300.0,
) -> np.ndarray | None:
    """The first point (3,) where the ray ``origin + s * direction`` (s > 0) passes below the terrain: the
    heights of ``ground`` where it knows them, the plane ``z = z_plane`` elsewhere; sampled every ``step`` m
    along the ray and refined linearly between the last sample above and the first below. None when the ray
    never reaches the terrain within ``max_range`` m or is not finite."""
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    if not (np.isfinite(o).all() and np.isfinite(d).all()) or np.linalg.norm(d) < 1e-9:
        return None
    d = d / np.linalg.norm(d)
    s = np.arange(0.0, max_range + step, step)
    pts = o + s[:, None] * d
    terrain = np.full(len(s), float(z_plane))
    if ground is not None:
        known = ground.height(pts[:, :2])
        terrain = np.where(np.isfinite(known), known, terrain)
    gap = pts[:, 2] - terrain
    below = np.flatnonzero(gap <= 0.0)
    if len(below) == 0 or below[0] == 0:
        return None
    k = int(below[0])
    f = gap[k - 1] / (gap[k - 1] - gap[k])  # linear between the last sample above and the first below
    return pts[k - 1] + f * (pts[k] - pts[k - 1])


def height_colours(above: np.ndarray, ground_mask: np.ndarray | None) -> np.ndarray:
    """Points coloured by height above the cloth: ground green, then yellow -> red up to 1 m."""
    a = np.clip(np.nan_to_num(above, nan=0.0) / 1.0, 0.0, 1.0)[:, None]
    col = (1 - a) * np.array([240, 220, 60]) + a * np.array([220, 40, 30])
    if ground_mask is not None:
        col[np.asarray(ground_mask, bool)] = (60, 170, 70)
    return col.astype(np.uint8)


def drive_markdown(drive: dict[str, Any]) -> str:
    """The arming state as the panel shows it (``drive``: ``NavStack.drive_status()``)."""
    if drive["armed"]:
        return "## 🟢 ARMED"
    reason = (drive["reason"] or "disarmed").replace("_", " ")
    return f"## 🔴 DISARMED  \n{reason}"


class Viewer:
    """Viser server + update thread; ``start()`` / ``stop()``; ``port`` is the bound port. ``authorize``
    decides from a client's handshake headers whether it may command (None: no client may)."""

    def __init__(
        self,
        nav: NavStack,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        hz: float = 5.0,
        authorize: Authorize | None = None,
    ):
        self.nav = nav
        self.access = ClientAccess(authorize)
        self.host = host
        self.requested_port = port
        self.hz = hz
        self.server = None
        self.port: int | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._seen: dict[str, int] = {}
        self._world_name: str | None = None
        self._hz_history: deque = deque(maxlen=120)

    # -- lifecycle --------------------------------------------------------------------------------
    def start(self) -> None:
        import viser

        self.server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
        self.port = int(self.server.get_port())
        self.server.scene.set_up_direction("+z")
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)
        self._build()
        self._thread = threading.Thread(target=self._loop, name="viewer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None
        if self.server is not None:
            self.server.stop()
            self.server = None

    # -- scene ------------------------------------------------------------------------------------
    def _build(self) -> None:
        s = self.server.scene
        gui = self.server.gui
        self.h: dict[str, Any] = {}
        self.h["cloud"] = s.add_point_cloud(
            "/perception/cloud", np.zeros((1, 3), np.float32), (0, 0, 0), point_size=0.06
        )
        self.h["elevation"] = s.add_point_cloud(
            "/map/elevation", np.zeros((1, 3), np.float32), (0, 0, 0), point_size=0.12, visible=False
        )
        blank = np.zeros((2, 2, 4), np.uint8)
        self.h["costmap"] = s.add_image("/map/costmap", blank, 1.0, 1.0, format="png", visible=False)
        self.h["robot"] = s.add_frame("/robot", axes_length=0.8, axes_radius=0.03)
        robot = self.nav.config.robot  # its footprint's bounding box, 0.5 m tall from the ground
        (x0, x1), (y0, y1) = robot.x_range, robot.y_range
        s.add_box(
            "/robot/footprint",
            color=(40, 90, 200),
            dimensions=(robot.length, robot.width, 0.5),
            position=(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.25 - robot.base_height),
            opacity=0.6,
        )
        self.h["global"] = s.add_line_segments(
            "/plan/global", _segments(None, 0), (30, 100, 255), thickness=0.08
        )
        self.h["band"] = s.add_line_segments("/plan/teb", _segments(None, 0), (255, 40, 200), thickness=0.1)
        self.h["candidates"] = s.add_line_segments(
            "/plan/candidates", _segments(None, 0), (255, 170, 230), thickness=0.04
        )
        self.h["goal"] = s.add_icosphere("/goal", radius=0.4, color=(250, 200, 0), visible=False)

        @s.on_click()
        def _(event) -> None:
            if self.access.allowed(event.client_id):
                self._click(np.asarray(event.ray_origin, float), np.asarray(event.ray_direction, float))

        with gui.add_folder("Drive"):
            self.h["drive_md"] = gui.add_markdown(drive_markdown(self.nav.drive_status()))
            stop = gui.add_button("STOP", color="red", icon="hand-stop", hint="stop now and disarm")
            stop.on_click(lambda e: self.access.allowed(e.client_id) and self.nav.stop_robot())
            gui.add_markdown("Arm from the console page: it renews the deadman heartbeat while armed.")
        with gui.add_folder("Goal"):
            self.h["goal_md"] = gui.add_markdown("no goal")
            cancel = gui.add_button("Cancel goal")
            cancel.on_click(lambda e: self.access.allowed(e.client_id) and self.nav.cancel_goal())
            gui.add_markdown("Click on the ground to send a goal.")
        with gui.add_folder("Layers"):
            for key, label in (
                ("cloud", "point cloud"),
                ("elevation", "elevation map"),
                ("costmap", "costmap"),
            ):
                cb = gui.add_checkbox(label, self.h[key].visible)

                @cb.on_update
                def _(_e, key=key, cb=cb) -> None:
                    self.h[key].visible = cb.value

        from viser import uplot

        data = (np.zeros(1), *[np.zeros(1) for _ in STAGES_PLOTTED])
        series = (
            uplot.Series(label="t"),
            *[
                uplot.Series(label=n, stroke=c, width=2)
                for n, c in zip(
                    STAGES_PLOTTED, ("#2a9d8f", "#e76f51", "#264653", "#e9c46a", "#8d99ae"), strict=True
                )
            ],
        )
        self.h["plot"] = gui.add_uplot(data, series, title="stage output (Hz)", aspect=1.6)
        self.panel = ParamPanel(gui, self.nav, self.access.allowed)

    async def _disconnected(self, client: Any) -> None:
        self.access.disconnected(client.client_id)

    async def _connected(self, client: Any) -> None:
        # async: viser runs it on its event loop, before it handles the client's next message
        if not self.access.connected(self.server, client.client_id):
            client.gui.add_markdown(
                "**Read-only view.** To command the robot, open the 3D view from the console page after "
                "entering the token."
            )

    def _build_world(self) -> None:
        source = next((st for st in self.nav.stages if st.name == "source"), None)
        sim = getattr(source, "sim", None)
        if sim is None:
            return
        scene = sim.scene
        s = self.server.scene
        s.remove_by_name("/world")
        labels = scene.tri_label[:-1]
        for cls, colour in CLASS_COLOURS.items():
            sel = labels == int(cls)
            if not sel.any():
                continue
            faces = scene.faces[sel]
            used, inv = np.unique(faces.ravel(), return_inverse=True)
            s.add_mesh_simple(
                f"/world/{cls.name.lower()}",
                scene.vertices[used],
                inv.reshape(-1, 3).astype(np.uint32),
                color=colour,
                side="double",
                opacity=0.35 if cls == SemanticClass.CROWN else None,
            )
        self._world_name = sim.world.name

    def _click(self, origin: np.ndarray, direction: np.ndarray) -> None:
        """Where the click ray meets the terrain (the elevation map's ground, else the ground plane under the
        robot) becomes the goal."""
        state = self.nav.latest("state")
        z0 = 0.0 if state is None else state.pose.z - self.nav.config.robot.base_height
        snap = self.nav.latest("map")
        ground = None
        if snap is not None:
            ground = TerrainGrid(snap.local, np.asarray(snap.output.ground_height, dtype=float))
        if not (np.isfinite(origin).all() and np.isfinite(direction).all()):
            self.panel.error.content = "**goal refused**: x, y: the click ray is not finite"
            log.warning("viewer goal refused: a non-finite click ray")
            return
        p = ray_terrain_hit(origin, direction, ground, z0)
        if p is None:
            return
        try:
            gid = self.nav.set_goal(float(p[0]), float(p[1]))
        except GoalRejected as err:
            log.warning("viewer goal refused: %s", err)
            self.panel.error.content = f"**goal refused**: {err}"
            return
        log.info("viewer goal %s at (%.2f, %.2f)", gid, p[0], p[1])

    # -- updates ----------------------------------------------------------------------------------
    def _fresh(self, name: str) -> Any:
        sample = self.nav.bus[name].latest()
        if sample is None or self._seen.get(name) == sample.version:
            return None
        self._seen[name] = sample.version
        return sample.value

    def _update(self) -> None:
        nav, h = self.nav, self.h
        world = self._fresh("world")
        if world is not None or self._world_name is None:
            self._build_world()
        state = nav.latest("state")
        snap = self._fresh("map")
        gp = self._fresh("global_plan")
        lp = self._fresh("local_plan")
        goal = nav.current_goal()
        drive = drive_markdown(nav.drive_status())
        z = 0.0 if state is None else float(state.pose.z) - 0.4
        with self.server.atomic():
            if h["drive_md"].content != drive:
                h["drive_md"].content = drive
            if state is not None:
                p = state.pose
                h["robot"].position = (p.x, p.y, p.z)
                h["robot"].wxyz = (np.cos(p.yaw / 2), 0.0, 0.0, np.sin(p.yaw / 2))
            if snap is not None:
                self._update_map(snap, z)
            if gp is not None:
                h["global"].points = _segments(gp.path, z + 0.15)
            if lp is not None:
                band, cands = band_and_candidates(lp)
                h["band"].points = _segments(band, z + 0.25)
                segs = [_segments(c, z + 0.2) for c in cands]
                h["candidates"].points = np.concatenate(segs) if segs else _segments(None, 0)
            if goal is not None:
                h["goal"].position = (goal.x, goal.y, z + 0.4)
                h["goal"].visible = goal.state == "active"
                md = f"**{goal.state}** ({goal.x:.1f}, {goal.y:.1f})"
                if goal.distance_remaining is not None:
                    md += f" — {goal.distance_remaining:.1f} m left"
                if goal.reason:
                    md += f"  \n{goal.reason}"
                h["goal_md"].content = md
        self._update_plot()

    def _update_map(self, snap: Any, z: float) -> None:
        h = self.h
        out = snap.output
        pts = np.asarray(out.points, np.float32)
        if len(pts):
            gm = out.ground_mask
            cloth = out.cloth
            above = None
            if cloth is not None and hasattr(cloth, "height_at"):
                above = pts[:, 2] - np.asarray(cloth.height_at(pts[:, :2]), np.float32)
            if above is None:
                above = np.where(np.asarray(gm, bool), 0.0, 0.5) if gm is not None else np.zeros(len(pts))
            step = max(1, len(pts) // MAX_POINTS)
            h["cloud"].points = pts[::step]
            h["cloud"].colors = height_colours(above[::step], None if gm is None else np.asarray(gm)[::step])
        cm = snap.local
        ny, nx = cm.data.shape
        res = cm.resolution
        h["costmap"].image = costmap_rgba(cm)
        h["costmap"].position = (cm.origin[0] + nx * res / 2, cm.origin[1] + ny * res / 2, z + 0.05)
        h["costmap"].render_width = nx * res
        h["costmap"].render_height = ny * res
        ground = np.asarray(out.ground_height, dtype=np.float32)
        obstacle = np.asarray(out.obstacle_height, dtype=np.float32)
        if ground.shape == (ny, nx) and obstacle.shape == (ny, nx):
            ok = np.isfinite(ground)
            ii, jj = np.nonzero(ok)
            xy = cm.cell_to_world(np.stack([ii, jj], 1))
            ob = np.nan_to_num(obstacle[ii, jj])
            top = ground[ii, jj] + ob
            h["elevation"].points = (
                np.concatenate([xy, top[:, None]], 1).astype(np.float32)
                if len(xy)
                else np.zeros((1, 3), np.float32)
            )
            h["elevation"].colors = height_colours(ob, ob < 0.05) if len(xy) else np.zeros((1, 3), np.uint8)

    def _update_plot(self) -> None:
        stats = self.nav.runner.stats()
        self._hz_history.append((self.nav.now(), *[stats.get(n, {}).get("hz", 0.0) for n in STAGES_PLOTTED]))
        arr = np.asarray(self._hz_history, dtype=float)
        self.h["plot"].data = tuple(arr[:, k] for k in range(arr.shape[1]))

    def _loop(self) -> None:
        period = 1.0 / self.hz
        k = 0
        while not self._stop.wait(period):
            try:
                self._update()
                k += 1
                if k % 5 == 0:
                    self.panel.sync()
            except Exception:  # noqa: BLE001 - the viewer must never take the service down
                log.exception("viewer update failed")
