"""MuJoCo's own OpenGL renderer, set to the scene camera's intrinsics and pose exactly.

The model's camera sits at the scene camera's optical centre with MuJoCo's axes (looking along
-z, y up: the OpenCV axes turned by diag(1, -1, -1)). Its frustum is then overwritten with the
pinhole intrinsics: the image spans pixel coordinates [-0.5, width - 0.5] x [-0.5, height - 0.5]
(OpenCV pixel centres at integers, :doc:`docs/frames.md`), so a principal point off the image
centre is rendered exactly; MuJoCo's frustum takes one focal length, so pixels must be square
(fx == fy). No multisampling: every pixel is the surface at its centre ray, as in FOSS's ray
caster.

Three passes per frame: a flat segmentation pass (geom id colours) that also gives the depth
buffer, a lit colour pass, and a pass that draws the target alone for its amodal mask. Depth is
MuJoCo's reversed-z float depth buffer turned into metres along the optical axis (the camera
frame's z, REP 118), the same quantity as FOSS's depth; NaN where no geometry is drawn.

GL contexts are cached by image size for the life of the process (they are costly to create);
the MuJoCo render context (meshes, fonts) belongs to one compiled model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...camera import Camera
from .model import GROUP_OCCLUDER, GROUP_SHELF, GROUP_TARGET, Layout
from .runtime import unavailable

_CONTEXTS: dict[tuple[int, int], Any] = {}


def gl_context(mujoco: Any, width: int, height: int) -> Any:
    """A current OpenGL context for offscreen images of this size (cached).

    Raises
    ------
    MujocoUnavailable
        When no context can be made (no EGL/OSMesa library, no display for GLFW).
    """
    key = (int(width), int(height))
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        try:
            cls = mujoco.GLContext
        except AttributeError as exc:  # mujoco found no GL backend at import
            raise unavailable("loading an OpenGL backend", exc) from None
        try:
            ctx = cls(*key)
            ctx.make_current()
        except Exception as exc:  # backends raise RuntimeError, OSError, ImportError ...
            raise unavailable("creating an OpenGL context", exc) from None
        _CONTEXTS[key] = ctx
    else:
        ctx.make_current()
    return ctx


_PROBED: set[tuple[int, int]] = set()


def probe(mujoco: Any, width: int = 256, height: int = 256) -> None:
    """Check once per process and image size that MuJoCo can render here.

    Makes the (cached) GL context and a MuJoCo render context for an empty model, which is
    where a backend without a usable display or library fails.

    Raises
    ------
    MujocoUnavailable
        Naming what failed and the fix.
    """
    key = (int(width), int(height))
    if key in _PROBED:
        return
    gl_context(mujoco, *key)
    try:
        model = mujoco.MjModel.from_xml_string(
            f'<mujoco><visual><global offwidth="{key[0]}" offheight="{key[1]}"/></visual>'
            '<worldbody/></mujoco>')
        con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50.value)
        con.free()
    except Exception as exc:
        raise unavailable("creating MuJoCo's render context", exc) from None
    _PROBED.add(key)


@dataclass(frozen=True)
class Frame:
    """One rendered frame.

    Attributes
    ----------
    depth : numpy.ndarray
        ``(h, w)`` float32 metres along the optical axis, NaN where nothing is drawn.
    rgb : numpy.ndarray
        ``(h, w, 3)`` uint8.
    segmentation : numpy.ndarray
        ``(h, w)`` int32 scene body ids, 0 for the shelf and anything else.
    amodal : numpy.ndarray
        ``(h, w)`` bool, the target's pixels with nothing in front.
    """

    depth: np.ndarray
    rgb: np.ndarray
    segmentation: np.ndarray
    amodal: np.ndarray


class SceneRenderer:
    """Renders one compiled shelf model from its scene camera.

    Parameters
    ----------
    mujoco : module
        The ``mujoco`` module.
    model : mujoco.MjModel
        Built by :func:`laxray.sim.mujoco.model.build`.
    layout : Layout
        Where the scene's bodies are in ``model``.
    camera : Camera
        The scene camera (intrinsics and pose; the model's camera holds the same pose).
    target_id : int
        The scene's target body id.
    """

    def __init__(self, mujoco: Any, model: Any, layout: Layout, camera: Camera,
                 target_id: int) -> None:
        self._mj = mujoco
        self._model = model
        self._camera = camera
        w, h = camera.width, camera.height
        self._ctx = gl_context(mujoco, w, h)
        try:
            self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50.value)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
        except Exception as exc:
            raise unavailable("creating MuJoCo's render context", exc) from None
        self._con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._rect = mujoco.MjrRect(0, 0, w, h)
        self._scn = mujoco.MjvScene(model, maxgeom=max(64, 2 * model.ngeom))
        flags = mujoco.mjtRndFlag
        for f in (flags.mjRND_SHADOW, flags.mjRND_REFLECTION, flags.mjRND_SKYBOX,
                  flags.mjRND_FOG, flags.mjRND_HAZE):
            self._scn.flags[f] = 0
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = layout.camera
        self._all = self._option(mujoco, (GROUP_SHELF, GROUP_OCCLUDER, GROUP_TARGET))
        self._alone = self._option(mujoco, (GROUP_TARGET,))
        labels = np.zeros(model.ngeom, dtype=np.int32)
        for body_id, g in zip(layout.body_ids, layout.mj_geoms, strict=True):
            labels[g] = body_id
        self._labels = labels
        self._target_geom = layout.mj_geoms[layout.index(target_id)]
        self._rgb = np.empty((h, w, 3), dtype=np.uint8)
        self._depth = np.empty((h, w), dtype=np.float32)
        near = float(model.vis.map.znear * model.stat.extent)
        far = float(model.vis.map.zfar * model.stat.extent)
        self._near, self._far = near, far
        # the pinhole frustum at the near plane (GL: x right, y up)
        fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
        self._frustum = (near * ((w - 1) / 2 - cx) / fx,       # centre
                         -near * (h - 0.5 - cy) / fy,           # bottom
                         near * (cy + 0.5) / fy)                # top

    @staticmethod
    def _option(mujoco: Any, groups: tuple[int, ...]) -> Any:
        opt = mujoco.MjvOption()
        for g in range(len(opt.geomgroup)):
            opt.geomgroup[g] = 1 if g in groups else 0
        for g in range(len(opt.sitegroup)):
            opt.sitegroup[g] = 0
        return opt

    def _update(self, data: Any, option: Any) -> None:
        mj = self._mj
        mj.mjv_updateScene(self._model, data, option, None, self._cam,
                           mj.mjtCatBit.mjCAT_ALL.value, self._scn)
        centre, bottom, top = self._frustum
        for i in range(2):
            c = self._scn.camera[i]
            c.frustum_center, c.frustum_bottom, c.frustum_top = centre, bottom, top
            c.frustum_near, c.frustum_far = self._near, self._far

    def _segment(self, segment: bool) -> None:
        flags = self._mj.mjtRndFlag
        self._scn.flags[flags.mjRND_SEGMENT] = int(segment)
        self._scn.flags[flags.mjRND_IDCOLOR] = int(segment)

    def _ids(self) -> np.ndarray:
        """Geom index per pixel of the id-colour buffer just read (-1: nothing drawn)."""
        img = self._rgb.astype(np.int64)
        seg = img[..., 0] | (img[..., 1] << 8) | (img[..., 2] << 16)
        lut = np.full(self._scn.ngeom + 1, -1, dtype=np.int64)
        for i in range(self._scn.ngeom):
            g = self._scn.geoms[i]
            if g.segid >= 0 and g.objtype == self._mj.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = g.objid
        return np.flipud(lut[seg])

    def render(self, data: Any) -> Frame:
        """Depth, colour, segmentation and the target's amodal mask of ``data``'s state."""
        mj = self._mj
        self._ctx.make_current()
        # another model's render context may have bound its own framebuffer since
        mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
        # pass 1: flat id colours, and the depth buffer
        self._update(data, self._all)
        self._segment(True)
        mj.mjr_render(self._rect, self._scn, self._con)
        mj.mjr_readPixels(self._rgb, self._depth, self._rect, self._con)
        geoms = self._ids()
        z = self._depth.astype(np.float64)
        far, near = np.float32(self._far), np.float32(self._near)
        c = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
        depth = np.flipud(d / (z + c)).astype(np.float32)
        depth[geoms < 0] = np.nan
        seg = np.where(geoms >= 0, self._labels[np.maximum(geoms, 0)], 0).astype(np.int32)
        # pass 2: lit colours
        self._segment(False)
        mj.mjr_render(self._rect, self._scn, self._con)
        mj.mjr_readPixels(self._rgb, None, self._rect, self._con)
        rgb = np.flipud(self._rgb).copy()
        # pass 3: the target alone
        self._update(data, self._alone)
        self._segment(True)
        mj.mjr_render(self._rect, self._scn, self._con)
        mj.mjr_readPixels(self._rgb, None, self._rect, self._con)
        amodal = self._ids() == self._target_geom
        return Frame(depth, rgb, seg, amodal)

    def close(self) -> None:
        """Free the render context (the cached GL context stays for the next model)."""
        if self._con is not None:
            self._ctx.make_current()
            self._con.free()
            self._con = None


__all__ = ["Frame", "SceneRenderer", "gl_context", "probe"]
