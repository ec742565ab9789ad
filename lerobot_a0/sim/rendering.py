"""Offscreen RGB-D rendering of one fixed camera, tuned for speed.

One OpenGL context lives as long as the renderer; `bind(model)` swaps the per-model GPU context
(cheap, ~20 ms) so every reset can compile a fresh scene without paying for a new GL context.
Colour and depth are read from the same draw call. Shadows, reflections and multisampling are
off (the scene also sets ``offsamples=0``): ~4x faster at 224 px and invisible to a 224 px policy.
"""

from __future__ import annotations

import contextlib

import mujoco
import numpy as np


class RgbdRenderer:
    def __init__(self, height: int, width: int):
        self.height, self.width = int(height), int(width)
        self._gl = mujoco.GLContext(self.width, self.height)
        self._gl.make_current()
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._model: mujoco.MjModel | None = None
        self._context: mujoco.MjrContext | None = None
        self._scene: mujoco.MjvScene | None = None

    def bind(self, model: mujoco.MjModel) -> None:
        if model.vis.global_.offwidth < self.width or model.vis.global_.offheight < self.height:
            raise ValueError(
                f"The model's offscreen buffer ({model.vis.global_.offwidth}x{model.vis.global_.offheight}) "
                f"is smaller than the requested image ({self.width}x{self.height}); raise <visual><global "
                "offwidth/offheight> in the scene."
            )
        self._gl.make_current()
        if self._context is not None:
            self._context.free()
        self._model = model
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # what `_metric_depth` inverts
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        flags = mujoco.mjtRndFlag
        for flag in (flags.mjRND_SHADOW, flags.mjRND_REFLECTION, flags.mjRND_SKYBOX):
            self._scene.flags[flag] = False

    def render(
        self, data: mujoco.MjData, camera: str, depth: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB uint8 (H, W, 3) and, if asked, depth float32 (H, W) in metres along the optical axis."""
        if self._model is None:
            raise RuntimeError("RgbdRenderer.render called before bind(model).")
        self._gl.make_current()
        self._camera.fixedcamid = self._model.camera(camera).id
        mujoco.mjv_updateScene(
            self._model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        mujoco.mjr_render(self._rect, self._scene, self._context)
        rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        raw_depth = np.empty((self.height, self.width), dtype=np.float32) if depth else None
        mujoco.mjr_readPixels(rgb, raw_depth, self._rect, self._context)
        rgb = np.ascontiguousarray(np.flipud(rgb))  # OpenGL rows start at the bottom
        if raw_depth is None:
            return rgb, None
        return rgb, np.ascontiguousarray(np.flipud(self._metric_depth(raw_depth)))

    def _metric_depth(self, buffer: np.ndarray) -> np.ndarray:
        # MuJoCo renders with reversed Z: window depth 1 at the near plane, 0 at the far plane.
        extent = self._model.stat.extent
        near = np.float32(self._model.vis.map.znear * extent)
        far = np.float32(self._model.vis.map.zfar * extent)
        c = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
        return (d / (buffer.astype(np.float64) + c)).astype(np.float32)

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None
        self._model = None

    def __del__(self):
        with contextlib.suppress(Exception):  # interpreter shutdown: the GL library may already be gone
            self.close()
