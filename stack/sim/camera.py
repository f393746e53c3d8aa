"""Simulated pinhole camera: ray-cast z-depth and labels, Lambert shading with precomputed per-triangle
colours, a procedural texture on natural surfaces.

Rendering is coarse to fine: Embree traces every second pixel in each direction; a pixel whose neighbouring
traced samples (2 or 4 of them) all hit the same triangle (or all miss) takes that triangle and its exact
distance from the triangle's plane; only the remaining pixels (silhouettes, small triangles, image border)
are traced. Depth stays exact on every surface; only objects narrower than two pixels between samples
can be missed.

Texture: blocky value noise (0.18 m cells plus 0.72 m cells, baked into one periodic 256 x 256 table indexed
by (x + z, y - z) so vertical rock faces are textured too) so that corner detectors find features on terrain,
rocks, crowns and grass, as on the paper's textured Gazebo ground.
"""

from __future__ import annotations

import numpy as np

from stack.core import CameraFrame, CameraIntrinsics, Pose3D, SemanticClass
from stack.sim.coarse import UNKNOWN, fill, spread
from stack.sim.config import CameraConfig, GrassConfig
from stack.sim.grass import BOX_EDGES
from stack.sim.scene import Scene
from stack.sim.shading import shade

#: Base colour (RGB 0-1) per SemanticClass.
ALBEDO = {
    SemanticClass.TERRAIN: (0.45, 0.38, 0.26),
    SemanticClass.CUBE: (0.75, 0.45, 0.20),
    SemanticClass.WALL: (0.62, 0.62, 0.60),
    SemanticClass.TRUNK: (0.36, 0.24, 0.14),
    SemanticClass.CROWN: (0.16, 0.36, 0.14),
    SemanticClass.ROCK: (0.50, 0.48, 0.46),
    SemanticClass.GRASS: (0.40, 0.58, 0.18),
}
TEXTURED = (SemanticClass.TERRAIN, SemanticClass.ROCK, SemanticClass.CROWN, SemanticClass.GRASS)
#: Optical frame axes expressed in the camera body frame (x forward, y left, z up): columns x, y, z.
R_BODY_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def pixel_directions(cfg: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """Unit ray directions (H*W, 3) float32 in the optical frame and their z components (H*W,).

    Pixel (u, v) centres sit at integer coordinates (OpenCV convention).
    """
    u, v = np.meshgrid(np.arange(cfg.width), np.arange(cfg.height))
    d = np.stack([(u - cfg.cx) / cfg.fx, (v - cfg.cy) / cfg.fy, np.ones_like(u, dtype=float)], -1).reshape(
        -1, 3
    )
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.ascontiguousarray(d, dtype=np.float32), d[:, 2].astype(np.float32)


TEXTURE_CELL = 0.18  # metres per texture cell
NEAR = 1e-3  # metres: grass boxes are clipped at this optical-frame depth before projection


def front_part(corners: np.ndarray, near: float) -> np.ndarray:
    """Vertices (M, 3) of the part of a box (``corners`` (8, 3) in the optical frame) with z >= ``near``:
    the corners in front plus the points where edges cross the plane z = ``near``; (0, 3) if none."""
    z = corners[:, 2]
    front = corners[z >= near]
    a, b = corners[BOX_EDGES[:, 0]], corners[BOX_EDGES[:, 1]]
    za, zb = a[:, 2], b[:, 2]
    cross = (za - near) * (zb - near) < 0.0
    if not cross.any():
        return front
    a, b, za, zb = a[cross], b[cross], za[cross], zb[cross]
    s = (near - za) / (zb - za)
    cut = a + s[:, None] * (b - a)
    cut[:, 2] = near
    return np.concatenate([front, cut])


def _noise_table(seed: int = 7) -> np.ndarray:
    """A periodic (256 * 256,) table in [-1, 1]: fine cells plus 4 x 4-cell coarse blocks."""
    rng = np.random.default_rng(seed)
    fine = rng.uniform(-1.0, 1.0, (256, 256))
    coarse = np.kron(rng.uniform(-1.0, 1.0, (64, 64)), np.ones((4, 4)))
    return (0.65 * fine + 0.35 * coarse).astype(np.float32).ravel()


class CameraModel:
    """Renders ``CameraFrame`` s of a scene for a camera config."""

    def __init__(self, cfg: CameraConfig, grass: GrassConfig, scene: Scene) -> None:
        self.cfg = cfg
        self.grass = grass
        self.intrinsics = CameraIntrinsics(cfg.width, cfg.height, cfg.fx, cfg.fy, cfg.cx, cfg.cy)
        self.directions, self.dz = pixel_directions(cfg)
        self._soa = np.ascontiguousarray(self.directions.T)
        # Farthest a point with 0 < z < NEAR can be from the camera and still project into the image
        # (one pixel of margin, doubled for safety).
        ax = (max(cfg.cx, cfg.width - 1 - cfg.cx) + 1.0) / cfg.fx
        ay = (max(cfg.cy, cfg.height - 1 - cfg.cy) + 1.0) / cfg.fy
        self._near_reach = 2.0 * NEAR * float(np.sqrt(1.0 + ax * ax + ay * ay))
        H, W = cfg.height, cfg.width
        self._coarse = (np.arange(0, H, 2)[:, None] * W + np.arange(0, W, 2)[None, :]).ravel()
        self._coarse_shape = ((H + 1) // 2, (W + 1) // 2)
        self._noise = _noise_table()
        self._colour = self._triangle_colours(scene)
        self._sky_row = scene.n_triangles  # the scene's sentinel row
        self._grass_row = scene.n_triangles + 1
        textured = np.isin(scene.tri_label, [int(c) for c in TEXTURED])
        textured[self._sky_row] = False
        self._textured = np.concatenate([textured, [True]])

    def _triangle_colours(self, scene: Scene) -> np.ndarray:
        """Albedo x Lambert term per triangle, then the sky, then grass: (T+2, 3) float32 in 0-255."""
        sun = np.asarray(self.cfg.sun_direction, dtype=float)
        sun /= np.linalg.norm(sun)
        lambert = np.clip(scene.tri_normal.astype(float) @ sun, 0.0, 1.0)
        shade = self.cfg.ambient + (1.0 - self.cfg.ambient) * lambert
        albedo = np.zeros((256, 3))
        for cls, rgb in ALBEDO.items():
            albedo[int(cls)] = rgb
        colour = albedo[scene.tri_label] * shade[:, None] * 255.0
        colour[-1] = self.cfg.sky_rgb
        # grass returns have no triangle: one more row after the sky sentinel, lit as if half facing the sun
        light = self.cfg.ambient + 0.5 * (1.0 - self.cfg.ambient)
        grass = np.asarray(ALBEDO[SemanticClass.GRASS]) * 255.0 * light
        return np.concatenate([colour, grass[None]]).astype(np.float32)

    def _texture(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Multiplicative texture factor (M,) float32 at surface points (x, y, z each (M,))."""
        k = np.float32(1.0 / TEXTURE_CELL)
        a = np.floor((x + z) * k).astype(np.int32)
        b = np.floor((y - z) * k).astype(np.int32)
        a &= 255
        b &= 255
        b <<= 8
        a |= b
        tex = np.take(self._noise, a)
        tex *= np.float32(self.cfg.texture_contrast)
        tex += np.float32(1.0)
        return tex

    def grass_rays(self, scene: Scene, T_odom_optical: np.ndarray) -> list[np.ndarray]:
        """Pixels that may see each grass box: the bounding rectangle of its projected corners."""
        cfg = self.cfg
        R, o = T_odom_optical[:3, :3], T_odom_optical[:3, 3]
        everything = np.arange(cfg.width * cfg.height)
        out = []
        for g in range(scene.grass.count):
            p = (scene.grass.corners(g) - o) @ R  # optical frame
            z = p[:, 2]
            if np.all(z <= 0.0) or np.min(np.linalg.norm(p, axis=1)) > cfg.max_range:
                out.append(everything[:0])
                continue
            if np.any(z <= NEAR):
                # The box straddles the camera plane: bound the projection of its part in front of the
                # near plane. The sliver between the camera plane and the near plane can only reach the
                # image within ~NEAR of the camera, so a box that close takes every pixel.
                if scene.grass.distance_to(g, o) <= self._near_reach:
                    out.append(everything)
                    continue
                p = front_part(p, NEAR)
                if len(p) == 0:
                    out.append(everything[:0])
                    continue
                z = p[:, 2]
            u = cfg.fx * p[:, 0] / z + cfg.cx
            v = cfg.fy * p[:, 1] / z + cfg.cy
            u0, u1 = max(int(np.floor(u.min())) - 1, 0), min(int(np.ceil(u.max())) + 1, cfg.width - 1)
            v0, v1 = max(int(np.floor(v.min())) - 1, 0), min(int(np.ceil(v.max())) + 1, cfg.height - 1)
            if u0 > u1 or v0 > v1:
                out.append(everything[:0])
                continue
            out.append((np.arange(v0, v1 + 1)[:, None] * cfg.width + np.arange(u0, u1 + 1)[None, :]).ravel())
        return out

    def _solid_image(self, scene: Scene, origin: np.ndarray, ws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Solid hits (distance, triangle) of every pixel, coarse to fine (see the module docstring).

        ``ws``: (3, H*W) float32 unit directions in odom."""
        cfg = self.cfg
        H, W = cfg.height, cfg.width
        n = H * W

        def trace(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            d = np.ascontiguousarray(np.take(ws, idx, axis=1).T)
            o = np.empty_like(d)
            o[:] = origin
            return scene.solid_cast(o, d, cfg.max_range)

        dist_c, tri_c = trace(self._coarse)
        tri, dist = spread(tri_c.reshape(self._coarse_shape), dist_c.reshape(self._coarse_shape), H, W)
        traced = np.zeros(n, dtype=bool)
        traced[self._coarse] = True
        rest = np.flatnonzero(tri == UNKNOWN)
        if len(rest):
            dist[rest], tri[rest] = trace(rest)
            traced[rest] = True
        fill(dist, tri, traced, origin, ws, planes=scene.tri_plane)
        return dist, tri

    def render(
        self, scene: Scene, T_odom_optical: np.ndarray, t: float, rng: np.random.Generator
    ) -> CameraFrame:
        """RGB (H, W, 3) uint8, z-depth (H, W) float32 (inf = sky) and labels (H, W) uint8 of one frame."""
        cfg = self.cfg
        origin = T_odom_optical[:3, 3].astype(np.float32)
        ws = T_odom_optical[:3, :3].astype(np.float32) @ self._soa  # (3, N) unit directions in odom
        dist, tri = self._solid_image(scene, origin, ws)
        rate = self.grass.camera_opacity_per_m
        hits = scene.finish(
            dist,
            tri,
            origin,
            ws.T,
            cfg.max_range,
            grass_rate=rate,
            rng=rng,
            grass_rays=self.grass_rays(scene, T_odom_optical) if rate > 0.0 and scene.grass.count else None,
        )
        grass = hits.grass_index >= 0
        rows = hits.triangle.copy()  # -1 = sky or grass
        rows[rows < 0] = self._sky_row
        rows[grass] = self._grass_row
        rgb, z = shade(
            hits.distance,
            rows,
            origin,
            ws,
            dz=self.dz,
            textured=self._textured,
            colour=self._colour,
            noise=self._noise,
            cell=TEXTURE_CELL,
            contrast=self.cfg.texture_contrast,
        )
        h, w = cfg.height, cfg.width
        return CameraFrame(
            t=t,
            frame="camera_optical",
            rgb=rgb.reshape(h, w, 3),
            intrinsics=self.intrinsics,
            depth=z.reshape(h, w),
            labels=hits.label.reshape(h, w),
            sensor_pose=Pose3D.from_matrix(T_odom_optical),
        )
