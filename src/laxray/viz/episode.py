"""Pictures of an episode: one frame per step as the paper's Fig. 6, and GIF / PNG files.

A frame has three panels side by side:

* the RGB view with the blade (green plate) where the last push left it and a green arrow
  from where it started, over the distance it travelled;
* the depth view with the 1D distributions along its bottom edge: the previous step's fused
  ``P`` (blue), the current view's own distribution (column sums of ``p_t``, yellow) and their
  min-fusion, the new ``P`` (white), all on one scale;
* the shelf from above with the true poses (:func:`laxray.viz.topdown`), the pushed body
  outlined in magenta, where the moved bodies stood before the push dashed, and the blade.

Frames are built on their own Agg canvas (no pyplot) and returned as ``(h, w, 3)`` uint8
arrays of a fixed size (:data:`FRAME_FIGSIZE` x dpi, 960 x 368 at the default 80 dpi), which
is what ``render_mode="rgb_array"`` of :class:`laxray.envs.ShelfSearchEnv` returns and what
``laxray show`` writes.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import convex_hull
from ..observation import Observation
from ..scene import Scene, write_atomic
from ..sim.physics import Blade
from .figures import P_COLORS, _agg_figure, _outline, draw_P, topdown

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from ..perception.belief import Belief

#: Size of a frame: inches and dots per inch (960 x 368 pixels).
FRAME_FIGSIZE = (12.0, 4.6)
FRAME_DPI = 80
_BLADE = (0.0, 0.85, 0.0)
_PUSHED = (1.0, 0.1, 0.65)


def frame_size(dpi: float = FRAME_DPI) -> tuple[int, int]:
    """``(height, width)`` in pixels of a frame at ``dpi``."""
    return round(FRAME_FIGSIZE[1] * dpi), round(FRAME_FIGSIZE[0] * dpi)


def episode_frame(scene: Scene, obs: Observation, *, push: dict | None = None,
                  before: Scene | None = None, belief: Belief | None = None,
                  previous: Belief | None = None, step: int = 0,
                  visible: float | None = None, blade: Blade | None = None,
                  title: str | None = None, dpi: float = FRAME_DPI) -> np.ndarray:
    """One picture of an episode step, as the paper's Fig. 6.

    Parameters
    ----------
    scene : Scene
        The true scene now (for the top-down view).
    obs : Observation
        What the camera sees now.
    push : dict, optional
        What the last push did, as ``info["push"]`` of the environment: ``start``,
        ``direction``, ``distance`` (travelled), ``requested``, ``moved``, ``body``,
        ``stopped_by``. None for the first frame (or a no-op).
    before : Scene, optional
        The scene before that push (dashed outlines of the moved bodies).
    belief, previous : Belief, optional
        The belief now and one step before (the distributions along the depth view).
    step : int
        Pushes so far (for the title).
    visible : float, optional
        True visible fraction of the target (for the title).
    blade : Blade, optional
        Blade geometry to draw (the simulator's default).
    title : str, optional
        Replaces the default title.
    dpi : float
        Resolution; the frame is :func:`frame_size` pixels.

    Returns
    -------
    numpy.ndarray
        ``(h, w, 3)`` uint8 RGB.
    """
    blade = blade or Blade()
    fig = _agg_figure(FRAME_FIGSIZE, dpi)
    fig.set_layout_engine("none")  # fixed panels: the frame size never depends on the text
    ax_rgb, ax_depth, ax_top = (fig.add_axes(r) for r in _panel_rects())
    h, w = obs.shape

    ax_rgb.imshow(obs.rgb, interpolation="nearest")
    if push is not None:
        _draw_blade_image(ax_rgb, obs, push, blade)
    ax_rgb.set_title("RGB, with the blade and the push (green)", fontsize=8)

    from matplotlib import colormaps

    cmap = colormaps["gray"].with_extremes(bad="black")
    ax_depth.imshow(np.ma.masked_invalid(obs.depth), cmap=cmap, interpolation="nearest")
    if belief is not None:
        _draw_distributions(ax_depth, belief, previous, h)
    _outline(ax_depth, obs.target_mask, colors=[(0.3, 1.0, 0.3)], linewidths=1.2)
    ax_depth.set_title("depth, with the target's P(x) along the bottom", fontsize=8)
    for ax in (ax_rgb, ax_depth):
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)

    topdown(ax_top, scene, camera=False, title=None)
    legend = ax_top.get_legend()
    if legend is not None:
        legend.remove()
    _mark_push_topdown(ax_top, scene, before, push, blade)
    ax_top.set_title("top-down, true poses: pushed body magenta,\nbefore the push dashed, "
                     "blade green", fontsize=8)
    ax_top.tick_params(labelsize=6)
    ax_top.set_xlabel("x (m)", fontsize=7, labelpad=1)
    ax_top.set_ylabel("y (m), into the shelf", fontsize=7, labelpad=1)

    fig.suptitle(title if title is not None else _title(push, step, visible), fontsize=10,
                 y=0.985)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return np.ascontiguousarray(rgba[..., :3])


def _panel_rects() -> list[tuple[float, float, float, float]]:
    """Axes rectangles (figure fractions) of the three panels, laid out in pixels at 80 dpi."""
    fw, fh = FRAME_FIGSIZE[0] * 80, FRAME_FIGSIZE[1] * 80
    px = [(8, 10, 300, 300), (318, 10, 300, 300), (676, 38, 270, 270)]
    return [(x / fw, y / fh, w / fw, h / fh) for x, y, w, h in px]


def _title(push: dict | None, step: int, visible: float | None) -> str:
    seen = f"{int(visible * 100 + 1e-9)} % of the target visible" if visible is not None else ""
    if push is None:
        head = "start" if step == 0 else f"step {step}: no push (invalid action)"
        return f"{head}: {seen}" if seen else head
    who = f"body {push['body']}" if push.get("body") is not None else "the blade"
    what = (f"{who} pushed {push['direction']} {push['distance']:.3f} m"
            if push["stopped_by"] != "refused" else
            f"push {push['direction']} refused ({push.get('detail') or 'blade blocked'})")
    if push["stopped_by"] in ("wall", "target"):
        what += f", stopped by the {push['stopped_by']}"
    return f"step {step}: {what}; {seen}" if seen else f"step {step}: {what}"


def _blade_box(blade: Blade, x: float, y_tip: float) -> np.ndarray:
    """The 8 corners of the blade plate inside the shelf, its tip centred at ``(x, y_tip)``."""
    t = blade.thickness / 2
    xs, ys, zs = (x - t, x + t), (0.0, y_tip), (blade.z, blade.z + blade.height)
    return np.array([[a, b, c] for a in xs for b in ys for c in zs])


def _draw_blade_image(ax: Axes, obs: Observation, push: dict, blade: Blade) -> None:
    from matplotlib.patches import FancyArrowPatch, Polygon

    cam = obs.camera
    x0, y_tip = (float(v) for v in push["start"])
    sign = -1.0 if push["direction"] == "left" else 1.0
    x1 = x0 + sign * float(push["distance"])
    refused = push["stopped_by"] == "refused"
    plates = [(x0, {"fill": False, "ls": "--", "lw": 1.0,
                    "edgecolor": "red" if refused else _BLADE})]
    if not refused:
        plates.append((x1, {"facecolor": _BLADE, "alpha": 0.6, "edgecolor": "black",
                            "lw": 0.6}))
    for x, style in plates:
        u, v, z = cam.project(_blade_box(blade, x, y_tip))
        if np.any(z <= 1e-6):
            continue
        hull = convex_hull(np.column_stack([u, v]))
        ax.add_patch(Polygon(hull, closed=True, zorder=6, **style))
    if refused or abs(x1 - x0) < 1e-6:
        return
    zmid = blade.z + blade.height / 2
    u, v, z = cam.project(np.array([[x0, y_tip, zmid], [x1, y_tip, zmid]]))
    if np.all(z > 1e-6):
        ax.add_patch(FancyArrowPatch((u[0], v[0]), (u[1], v[1]), arrowstyle="-|>",
                                     mutation_scale=16, lw=2.5, color=_BLADE, zorder=7))


def _draw_distributions(ax: Axes, belief: Belief, previous: Belief | None, h: int) -> None:
    current = np.asarray(belief.p, dtype=float).sum(axis=0)
    fused = np.asarray(belief.P, dtype=float)
    curves = [("current", current, "current view"), ("min", fused, "min (fused P)")]
    if previous is not None:
        curves.insert(0, ("previous", np.asarray(previous.P, dtype=float), "previous step"))
    scale = max(float(c.max()) for _, c, _ in curves if c.size)
    if not scale > 0:
        return
    for key, curve, label in curves:
        draw_P(ax, curve, h, P_COLORS[key], scale=scale, fill=key != "min",
               alpha=0.35, linewidth=1.6 if key == "min" else 1.2, label=label)
    ax.legend(loc="upper right", fontsize=6, framealpha=0.8, facecolor="0.15",
              edgecolor="0.5", labelcolor="white")


def _mark_push_topdown(ax: Axes, scene: Scene, before: Scene | None, push: dict | None,
                       blade: Blade) -> None:
    from matplotlib.patches import Circle, FancyArrowPatch, Polygon

    if push is None:
        return
    moved = [int(i) for i in push.get("moved", [])]
    body = push.get("body")

    def patch(b, **style):
        shape = b.shape
        if b.kind == "cylinder":
            return Circle(tuple(shape.vertices[0]), shape.radius, **style)
        return Polygon(shape.vertices, closed=True, **style)

    if before is not None:
        for i in moved:
            if before.has_body(i):
                ax.add_patch(patch(before.body(i), fill=False, ls="--", lw=1.0,
                                   edgecolor="black", zorder=3))
    if body is not None and scene.has_body(body):
        ax.add_patch(patch(scene.body(body), fill=False, lw=2.6, edgecolor=_PUSHED, zorder=4))
    x0, y_tip = (float(v) for v in push["start"])
    sign = -1.0 if push["direction"] == "left" else 1.0
    x1 = x0 + sign * float(push["distance"])
    refused = push["stopped_by"] == "refused"
    fp = blade.footprint(x0 if refused else x1, y_tip)
    ax.add_patch(Polygon(fp.vertices, closed=True, facecolor="none" if refused else _BLADE,
                         edgecolor="red" if refused else "black", lw=0.8, zorder=6))
    if not refused and abs(x1 - x0) > 1e-6:
        ax.add_patch(FancyArrowPatch((x0, y_tip), (x1, y_tip), arrowstyle="-|>",
                                     mutation_scale=12, lw=2.0, color=_BLADE, zorder=7))


# ---------------------------------------------------------------------------------------------
# files


def _image(frame: np.ndarray):
    from PIL import Image

    arr = np.asarray(frame)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise ValueError(f"a frame is an (h, w, 3) uint8 array, got {arr.shape} {arr.dtype}")
    return Image.fromarray(arr, "RGB")


def gif_bytes(frames: Sequence[np.ndarray], fps: float = 1.0) -> bytes:
    """An animated GIF of the frames (looping, ``fps`` frames per second).

    Parameters
    ----------
    frames : sequence of numpy.ndarray
        ``(h, w, 3)`` uint8 frames of one size.
    fps : float
        Frames per second.

    Returns
    -------
    bytes
    """
    if not frames:
        raise ValueError("no frames to write")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    images = [_image(f) for f in frames]
    if len({im.size for im in images}) != 1:
        raise ValueError("frames of different sizes")
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=max(int(round(1000 / fps)), 20), loop=0)
    return buf.getvalue()


def write_gif(frames: Sequence[np.ndarray], path: str | os.PathLike, fps: float = 1.0) -> Path:
    """Write :func:`gif_bytes` atomically to ``path``; returns the path."""
    return write_atomic(path, gif_bytes(frames, fps))


def png_bytes(frame: np.ndarray) -> bytes:
    """One frame as PNG."""
    buf = io.BytesIO()
    _image(frame).save(buf, format="PNG")
    return buf.getvalue()


def write_frames(frames: Sequence[np.ndarray], folder: str | os.PathLike,
                 prefix: str = "step") -> list[Path]:
    """Write each frame as ``folder/<prefix>-NN.png`` (NN the step, from 00), atomically.

    Returns
    -------
    list of pathlib.Path
        The files written, in order.
    """
    folder = Path(folder)
    digits = max(2, len(str(len(frames) - 1)))
    return [write_atomic(folder / f"{prefix}-{k:0{digits}d}.png", png_bytes(f))
            for k, f in enumerate(frames)]


__all__ = ["FRAME_DPI", "FRAME_FIGSIZE", "episode_frame", "frame_size", "gif_bytes",
           "png_bytes", "write_frames", "write_gif"]
