"""Figures of shelf scenes and observations (matplotlib, Agg).

Nothing here touches matplotlib's global state: figures are built as
:class:`matplotlib.figure.Figure` objects on an Agg canvas, never through ``pyplot``, so the
module works on a machine without a display and leaves an interactive session's backend alone.
matplotlib is imported only when a function runs.

Image panels place pixel centres at integer coordinates, the OpenCV convention the camera uses;
the top-down view is drawn in the shelf (world) frame, metres, x to the right and y into the
shelf (up the page), so left and right agree with the camera images.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..observation import Observation
from ..scene import TARGET_COLOR, Scene, write_atomic

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Size of :func:`demo_figure`'s picture: inches and dots per inch (1000 x 920 pixels).
DEMO_FIGSIZE = (10.0, 9.2)
DEMO_DPI = 100

_WALL_COLOR = "0.25"
_FLOOR_COLOR = tuple(c / 255 for c in (205, 190, 165))
_TARGET = tuple(c / 255 for c in TARGET_COLOR)
_TARGET_EDGE = (0.0, 0.35, 0.0)
_OUTLINE = (0.3, 1.0, 0.3)


def _agg_figure(figsize: tuple[float, float], dpi: float) -> Figure:
    """A figure on its own Agg canvas (no pyplot, no global backend switch)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike, *, dpi: float | None = None) -> Path:
    """Write a figure atomically (a temporary file in the same folder, then a rename).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to write.
    path : str or os.PathLike
        Output file; its suffix picks the format (``.png`` when it has none).
    dpi : float, optional
        Resolution; the figure's own by default.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    p = Path(path)
    fmt = p.suffix[1:].lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi if dpi is not None else fig.dpi)
    return write_atomic(p, buf.getvalue())


def segmentation_colors(n: int) -> np.ndarray:
    """Distinct RGB colours (floats in [0, 1]) for segmentation labels ``0 .. n``.

    Label 0 (the shelf) is dark grey; body ids take the tab20 and tab20b qualitative colours in
    turn, without their greens (green is the target's colour): 34 before any repeats, more
    than a generated scene's 31 bodies.

    Parameters
    ----------
    n : int
        Largest label.

    Returns
    -------
    numpy.ndarray
        ``(n + 1, 3)`` colours, row ``k`` for label ``k``.
    """
    from matplotlib import colormaps

    tab20 = [c for i, c in enumerate(colormaps["tab20"].colors) if i not in (4, 5)]
    tab20b = [c for i, c in enumerate(colormaps["tab20b"].colors) if i not in (4, 5, 6, 7)]
    pool = np.array(tab20 + tab20b)[:, :3]
    out = np.empty((n + 1, 3))
    out[0] = (0.18, 0.18, 0.18)
    if n:
        out[1:] = pool[(np.arange(n)) % len(pool)]
    return out


def _label_point(mask: np.ndarray) -> tuple[float, float] | None:
    """A pixel of ``mask`` near its centroid (on the region even when it is not convex)."""
    vv, uu = np.nonzero(mask)
    if len(uu) == 0:
        return None
    k = int(np.argmin((uu - uu.mean()) ** 2 + (vv - vv.mean()) ** 2))
    return float(uu[k]), float(vv[k])


def _outline(ax: Axes, mask: np.ndarray | None, **style) -> bool:
    """Contour of a boolean mask at pixel centres; False when there is nothing to draw."""
    if mask is None or not mask.any() or mask.all():
        return False
    ax.contour(mask.astype(float), levels=[0.5], **style)
    return True


def _text_style() -> dict:
    from matplotlib import patheffects

    return {"path_effects": [patheffects.withStroke(linewidth=2.5, foreground="black")],
            "color": "white", "fontsize": 8, "ha": "center", "va": "center"}


def topdown(ax: Axes, scene: Scene, *, camera: bool = True, labels: bool = True,
            title: str | None = "top-down view (shelf frame)") -> Axes:
    """Draw the shelf seen from above, in world coordinates (metres).

    The floor is shaded, the side and back walls are thick lines and the open front (y = 0) a
    dashed one. Every body footprint is drawn exactly: boxes and prisms as their polygons,
    cylinders as circles; occluders in their own colours, the target in green with a dark
    outline. The camera's optical centre is a marker, with the two edge rays of its image's
    principal row (the horizontal field of view) and its optical axis projected onto the floor.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on; its aspect is set equal and its limits to the shelf (and camera).
    scene : Scene
        The scene to draw.
    camera : bool
        Draw the camera and its field of view.
    labels : bool
        Write each body's id at its reference point.
    title : str or None
        Axes title.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    from matplotlib.patches import Circle, Polygon, Rectangle

    shelf = scene.shelf
    hw, depth = shelf.width / 2, shelf.depth
    ax.add_patch(Rectangle((-hw, 0.0), shelf.width, depth, facecolor=_FLOOR_COLOR,
                           edgecolor="none", zorder=0))
    ax.plot([-hw, -hw, hw, hw], [0.0, depth, depth, 0.0], color=_WALL_COLOR, lw=3.5,
            solid_capstyle="butt", zorder=1, label="walls")
    ax.plot([-hw, hw], [0.0, 0.0], color=_WALL_COLOR, lw=1.0, ls="--", zorder=1)
    ax.text(0.0, -0.012, "open front", ha="center", va="top", fontsize=7, color=_WALL_COLOR)

    text = _text_style()
    for b in scene.bodies:
        is_target = b.id == scene.target_id
        face = _TARGET if is_target else tuple(c / 255 for c in b.color)
        style = {"facecolor": face, "edgecolor": _TARGET_EDGE if is_target else "black",
                 "lw": 2.0 if is_target else 0.8, "zorder": 3 if is_target else 2}
        shape = b.shape
        if b.kind == "cylinder":
            patch = Circle(tuple(shape.vertices[0]), shape.radius, **style)
        else:
            patch = Polygon(shape.vertices, closed=True, **style)
        if is_target:
            patch.set_label(f"target (id {b.id})")
        ax.add_patch(patch)
        if labels:
            x, y = b.position
            ax.text(x, y, str(b.id), zorder=4, **text)

    xs, ys = [-hw, hw], [0.0, depth]
    if camera:
        cam = scene.camera
        o = cam.position
        ax.plot(o[0], o[1], marker="^", ms=9, color="black", ls="none", zorder=5,
                label="camera")
        reach = depth - o[1]
        rot = cam.rotation
        for k, u in enumerate((-0.5, cam.width - 0.5)):
            d = rot @ np.array([(u - cam.cx) / cam.fx, 0.0, 1.0])
            end = _ray_end(o, d, reach)
            ax.plot([o[0], end[0]], [o[1], end[1]], color="black", lw=0.9, zorder=5,
                    label="field of view" if k == 0 else None)
        end = _ray_end(o, rot[:, 2], reach)
        ax.plot([o[0], end[0]], [o[1], end[1]], color="black", lw=0.7, ls=":", zorder=5,
                label="optical axis")
        xs.append(float(o[0]))
        ys.append(float(o[1]))
    m = 0.06 * max(shelf.width, shelf.depth)
    ax.set_xlim(min(xs) - m, max(xs) + m)
    ax.set_ylim(min(ys) - m, max(ys) + m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), right")
    ax.set_ylabel("y (m), into the shelf")
    if title:
        ax.set_title(title)
    ax.legend(loc="lower right", fontsize=7, framealpha=0.85)
    return ax


def _ray_end(origin: np.ndarray, direction: np.ndarray, reach: float) -> np.ndarray:
    """Point where the floor projection of a ray has advanced ``reach`` along +y (or a
    ``reach``-long segment when it does not go into the shelf)."""
    d = np.asarray(direction[:2], dtype=float)
    n = float(np.linalg.norm(d))
    if n < 1e-12:
        return origin[:2].copy()
    d = d / n
    s = reach / d[1] if d[1] > 1e-6 else reach
    return origin[:2] + s * d


def segmentation_image(segmentation: np.ndarray) -> np.ndarray:
    """Colour a label image with :func:`segmentation_colors`.

    Parameters
    ----------
    segmentation : numpy.ndarray
        ``(h, w)`` non-negative integer labels.

    Returns
    -------
    numpy.ndarray
        ``(h, w, 3)`` float RGB in [0, 1].
    """
    seg = np.asarray(segmentation)
    return segmentation_colors(int(seg.max()) if seg.size else 0)[seg]


def demo_figure(scene: Scene, obs: Observation, path: str | os.PathLike, *,
                title: str | None = None, dpi: float = DEMO_DPI) -> Path:
    """Write a four-panel picture of one scene: RGB, depth, segmentation and top-down view.

    The depth panel has a colour bar in metres (depth along the optical axis). The
    segmentation panel gives every body id its own colour and label, outlines the target's
    visible pixels with a solid line and, when ``obs`` carries the ground-truth amodal mask,
    the whole target with a dashed one. The top-down panel is :func:`topdown`.

    Parameters
    ----------
    scene : Scene
        Ground truth of the shelf.
    obs : Observation
        What the camera sees of it (:func:`laxray.render`).
    path : str or os.PathLike
        Output image (PNG unless the suffix says otherwise), written atomically.
    title : str, optional
        Figure title; by default the occluder count, target id and visible fraction.
    dpi : float
        Dots per inch; the picture is ``DEMO_FIGSIZE * dpi`` pixels (1000 x 920 at 100).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    fig = _agg_figure(DEMO_FIGSIZE, dpi)
    (ax_rgb, ax_depth), (ax_seg, ax_top) = fig.subplots(2, 2)

    ax_rgb.imshow(obs.rgb, interpolation="nearest")
    ax_rgb.set_title("RGB (camera view)")

    from matplotlib import colormaps

    cmap = colormaps["viridis"].with_extremes(bad="white")
    depth = np.ma.masked_invalid(obs.depth)
    im = ax_depth.imshow(depth, cmap=cmap, interpolation="nearest")
    fig.colorbar(im, ax=ax_depth, label="depth along the optical axis (m)", shrink=0.9)
    ax_depth.set_title("depth")

    if obs.segmentation is not None:
        ax_seg.imshow(segmentation_image(obs.segmentation), interpolation="nearest")
        text = _text_style()
        for body_id in np.unique(obs.segmentation):
            if body_id == 0:
                continue
            pt = _label_point(obs.segmentation == body_id)
            if pt is not None:
                ax_seg.text(pt[0], pt[1], str(int(body_id)), **text)
    else:
        ax_seg.imshow(np.zeros(obs.shape), cmap="gray", vmin=0, vmax=1)
    seen = _outline(ax_seg, obs.target_mask, colors=[_OUTLINE], linewidths=1.8)
    hidden = _outline(ax_seg, obs.amodal_mask, colors=[_OUTLINE], linewidths=1.2,
                      linestyles="--")
    what = []
    if seen:
        what.append("solid: target seen")
    if hidden:
        what.append("dashed: whole target")
    ax_seg.set_title("segmentation" + (f" ({', '.join(what)})" if what else ""), fontsize=10)

    for ax in (ax_rgb, ax_depth, ax_seg):
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")

    topdown(ax_top, scene)

    if title is None:
        amodal = int(obs.amodal_mask.sum()) if obs.amodal_mask is not None else 0
        frac = f", {obs.target_mask.sum() / amodal:.0%} of it visible" if amodal else ""
        title = (f"laxray: {len(scene.occluders)} occluders, target id {scene.target_id}"
                 f"{frac}")
    fig.suptitle(title)
    return save_figure(fig, path, dpi=dpi)


# ---------------------------------------------------------------------------------------------
# occupancy: the 1D distribution P along the bottom of an image, and the 2D p over the RGB image

#: Size of :func:`occupancy_figure`'s picture: inches and dots per inch (1000 x 500 pixels).
OCCUPANCY_FIGSIZE = (10.0, 5.0)
OCCUPANCY_DPI = 100
#: Share of the image height that the peak of a :func:`draw_P` curve reaches.
P_STRIP_FRACTION = 0.25
#: Colours of the 1D curves in the paper's figures: the previous step's ``P``, the current
#: observation's, and their min-fusion.
P_COLORS = {"previous": "#3c8cff", "current": "yellow", "min": "white"}


def draw_P(ax: Axes, P: np.ndarray, height: int, color: str = P_COLORS["current"], *,  # noqa: N802, N803
           scale: float | None = None, fraction: float = P_STRIP_FRACTION, fill: bool = True,
           alpha: float = 0.45, linewidth: float = 1.5, label: str | None = None,
           ) -> tuple:
    """Draw a 1D distribution over image columns along the bottom edge of an image axis.

    As in the paper's figures, ``P(x)`` is a curve rising from the image's bottom edge: column
    ``u`` of the image is at ``x = u`` (pixel centres at integers), and the curve's height is
    ``fraction * height`` pixels where ``P`` equals ``scale``. The axis limits are left as they
    were, so the image keeps its frame.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        An axis showing an image (``imshow``, origin at the top).
    P : numpy.ndarray
        ``(width,)`` non-negative values, one per image column (need not sum to 1).
    height : int
        Image height in pixels; the curve stands on its bottom edge (``y = height - 0.5``).
    color : str
        Line and fill colour (:data:`P_COLORS` has the paper's: previous blue, current yellow,
        min-fused white).
    scale : float, optional
        The value of ``P`` drawn at the full strip height; ``P.max()`` by default. Give curves
        that are to be compared (previous, current, fused) the same scale.
    fraction : float
        Share of the image height the strip takes.
    fill : bool
        Fill the area under the curve (translucent) besides drawing the line.
    alpha : float
        Opacity of the fill.
    linewidth : float
        Width of the line.
    label : str, optional
        Legend label of the line.

    Returns
    -------
    tuple
        ``(line, fill)``: the :class:`~matplotlib.lines.Line2D` and the fill's
        :class:`~matplotlib.collections.PolyCollection` (None without ``fill``), for an
        animation to update or remove.
    """
    q = np.nan_to_num(np.asarray(P, dtype=float).ravel(), nan=0.0, posinf=0.0, neginf=0.0)
    q = np.clip(q, 0.0, None)
    if scale is None:
        scale = float(q.max()) if q.size else 0.0
    base = height - 0.5
    top = q / scale * fraction * height if scale > 0 else np.zeros_like(q)
    u = np.arange(q.size, dtype=float)
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    poly = None
    if fill:
        poly = ax.fill_between(u, base, base - top, color=color, alpha=alpha, linewidth=0,
                               zorder=4)
    (line,) = ax.plot(u, base - top, color=color, lw=linewidth, zorder=5, label=label)
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    return line, poly


def occupancy_figure(obs: Observation, belief_or_p, P: np.ndarray | None,  # noqa: N803
                     path: str | os.PathLike, *, title: str | None = None,
                     dpi: float = OCCUPANCY_DPI) -> Path:
    """Write a two-panel picture of the target occupancy of an observation.

    Left, the depth image with the 1D distribution ``P(x)`` drawn along its bottom edge
    (:func:`draw_P`, yellow), as in the paper's figures. Right, the 2D occupancy ``p(u, v)``
    as a heat map over the RGB image (pixels where the target cannot be are left clear). Both
    outline the target's visible pixels, if any.

    Parameters
    ----------
    obs : Observation
        The observation (with or without the ground truth).
    belief_or_p : Belief or numpy.ndarray
        A :class:`~laxray.perception.belief.Belief` (its fused ``p'_t`` is drawn) or a 2D
        ``(h, w)`` occupancy ``p``.
    P : numpy.ndarray or None
        ``(w,)`` distribution over image columns; ``None`` derives it (the belief's
        ``P_normalised``, or the normalised column sums of ``p``).
    path : str or os.PathLike
        Output image (PNG unless the suffix says otherwise), written atomically.
    title : str, optional
        Figure title; by default the entropy of ``P``.
    dpi : float
        Dots per inch; the picture is ``OCCUPANCY_FIGSIZE * dpi`` pixels (1000 x 500 at 100).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    from matplotlib import colormaps

    from ..perception.belief import column_distribution, entropy

    if hasattr(belief_or_p, "fused"):
        p = np.asarray(belief_or_p.fused, dtype=float)
        if P is None:
            P = belief_or_p.P_normalised  # noqa: N806
    else:
        p = np.asarray(belief_or_p, dtype=float)
    h, w = obs.shape
    if p.shape != (h, w):
        raise ValueError(f"occupancy has shape {p.shape} but the image is {h} x {w} "
                         "(height x width)")
    if P is None:
        P = column_distribution(p)  # noqa: N806
    P = np.asarray(P, dtype=float)  # noqa: N806
    if P.shape != (w,):
        raise ValueError(f"P has {P.size} entries but the image is {w} pixels wide")

    fig = _agg_figure(OCCUPANCY_FIGSIZE, dpi)
    ax_depth, ax_p = fig.subplots(1, 2)

    cmap = colormaps["viridis"].with_extremes(bad="white")
    im = ax_depth.imshow(np.ma.masked_invalid(obs.depth), cmap=cmap, interpolation="nearest")
    fig.colorbar(im, ax=ax_depth, label="depth along the optical axis (m)", shrink=0.85)
    draw_P(ax_depth, P, h, P_COLORS["current"], label="P(x)")
    ax_depth.legend(loc="upper right", fontsize=7, framealpha=0.85)
    ax_depth.set_title("depth, with P(x) along the bottom edge", fontsize=9)

    ax_p.imshow(obs.rgb, interpolation="nearest")
    heat = np.ma.masked_less_equal(p, 0.0)
    vmax = float(p.max()) if p.size and p.max() > 0 else 1.0
    hm = ax_p.imshow(heat, cmap=colormaps["inferno"], alpha=0.7, vmin=0.0, vmax=vmax,
                     interpolation="nearest")
    fig.colorbar(hm, ax=ax_p, label="occupancy p (share per pixel)", shrink=0.85)
    ax_p.set_title("occupancy p(u, v) over the RGB image", fontsize=9)

    for ax in (ax_depth, ax_p):
        _outline(ax, obs.target_mask, colors=[_OUTLINE], linewidths=1.2)
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")

    if title is None:
        title = f"target occupancy: entropy of P = {entropy(P):.3f} nats"
    fig.suptitle(title)
    return save_figure(fig, path, dpi=dpi)


__all__ = ["DEMO_DPI", "DEMO_FIGSIZE", "OCCUPANCY_DPI", "OCCUPANCY_FIGSIZE", "P_COLORS",
           "P_STRIP_FRACTION", "demo_figure", "draw_P", "occupancy_figure", "save_figure",
           "segmentation_colors", "segmentation_image", "topdown"]
