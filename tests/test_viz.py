"""Figures: the demo picture and the top-down view."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import box, cyl, make_scene, prism

from laxray import generate_scene, render
from laxray.viz import (
    DEMO_DPI,
    DEMO_FIGSIZE,
    demo_figure,
    segmentation_colors,
    segmentation_image,
    topdown,
)
from laxray.viz.figures import _agg_figure


@pytest.fixture(scope="module")
def scene_obs():
    scene = generate_scene(5, 11)
    return scene, render(scene)


def _read_png(path: Path) -> np.ndarray:
    import matplotlib.image

    return matplotlib.image.imread(path)


def test_demo_figure_png(tmp_path: Path, scene_obs) -> None:
    scene, obs = scene_obs
    out = demo_figure(scene, obs, tmp_path / "demo.png")
    assert out == tmp_path / "demo.png"
    assert {p.name for p in tmp_path.iterdir()} == {"demo.png"}  # no temporary left
    img = _read_png(out)
    w, h = (round(s * DEMO_DPI) for s in DEMO_FIGSIZE)
    assert img.shape[:2] == (h, w)
    assert float(img[..., :3].var()) > 0
    # the picture is not mostly one colour
    assert len(np.unique(img[::7, ::7, :3].reshape(-1, 3), axis=0)) > 50


def test_demo_figure_dpi_and_without_truth(tmp_path: Path, scene_obs) -> None:
    scene, obs = scene_obs
    out = demo_figure(scene, obs.without_truth(), tmp_path / "small.png", dpi=50,
                      title="no amodal mask")
    img = _read_png(out)
    assert img.shape[:2] == (round(DEMO_FIGSIZE[1] * 50), round(DEMO_FIGSIZE[0] * 50))
    assert float(img.var()) > 0


def test_topdown_draws_footprints_exactly() -> None:
    from matplotlib.patches import Circle, Polygon

    pts = [(0.1, 0.3), (0.2, 0.3), (0.15, 0.4)]
    bodies = [box(1, -0.15, 0.2, 0.06, 0.04, yaw=0.4), cyl(2, 0.0, 0.4, r=0.035),
              prism(3, pts), box(4, 0.15, 0.12, 0.07, 0.07, h=0.07)]
    scene = make_scene(bodies, target_id=4)
    fig = _agg_figure((5, 5), 72)
    ax = fig.add_subplot()
    assert topdown(ax, scene) is ax
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    polys = [p for p in ax.patches if isinstance(p, Polygon)]
    assert len(circles) == 1
    assert circles[0].get_radius() == pytest.approx(0.035)
    assert tuple(circles[0].center) == pytest.approx((0.0, 0.4))
    assert len(polys) == 3
    for body, poly in zip((bodies[0], bodies[2], bodies[3]), polys, strict=True):
        xy = poly.get_xy()[:-1]  # closed: the first vertex repeats
        np.testing.assert_allclose(xy, body.shape.vertices)
    target = polys[-1]
    assert target.get_facecolor()[1] > target.get_facecolor()[0]  # green
    labels = {t.get_text() for t in ax.texts}
    assert {"1", "2", "3", "4"} <= labels
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    cam = scene.camera.position
    assert x0 < -0.3 and x1 > 0.3 and y0 < cam[1] and y1 > 0.6
    fig.canvas.draw()


def test_topdown_without_camera() -> None:
    scene = make_scene([box(1, 0.0, 0.3)], target_id=1)
    fig = _agg_figure((4, 4), 72)
    ax = topdown(fig.add_subplot(), scene, camera=False, labels=False, title=None)
    assert ax.get_ylim()[0] > scene.camera.position[1]
    assert not ax.texts or all(t.get_text() == "open front" for t in ax.texts)


def test_segmentation_colors_distinct() -> None:
    c = segmentation_colors(31)
    assert c.shape == (32, 3)
    assert len(np.unique(np.round(c, 6), axis=0)) == 32
    img = segmentation_image(np.array([[0, 1], [31, 2]]))
    assert img.shape == (2, 2, 3)
    np.testing.assert_array_equal(img[1, 0], c[31])



# ---------------------------------------------------------------------------------------------
# occupancy: P along the bottom of an image, and the two-panel figure


def _image_axes(h: int = 40, w: int = 60):
    fig = _agg_figure((4, 3), 72)
    ax = fig.add_subplot()
    ax.imshow(np.zeros((h, w)), cmap="gray")
    return fig, ax


def test_draw_P_along_the_bottom_edge() -> None:
    from laxray.viz import P_STRIP_FRACTION, draw_P

    h, w = 40, 60
    fig, ax = _image_axes(h, w)
    limits = ax.get_xlim(), ax.get_ylim()
    P = np.zeros(w)  # noqa: N806
    P[10:20] = 1.0
    P[15] = 2.0
    line, fill = draw_P(ax, P / P.sum(), h, "yellow", label="current")
    assert (ax.get_xlim(), ax.get_ylim()) == limits  # the image keeps its frame
    x, y = line.get_data()
    np.testing.assert_array_equal(x, np.arange(w))
    base = h - 0.5
    assert y[0] == pytest.approx(base)  # zero mass: on the bottom edge
    assert base - y.min() == pytest.approx(P_STRIP_FRACTION * h)  # the peak: a fixed share
    assert int(np.argmin(y)) == 15
    assert fill is not None and line.get_label() == "current"
    # a shared scale: half the peak value reaches half the strip
    line2, fill2 = draw_P(ax, np.full(w, 0.5), h, "white", scale=1.0, fraction=0.5, fill=False)
    assert fill2 is None
    np.testing.assert_allclose(line2.get_ydata(), base - 0.25 * h)
    # all zero or NaN draws a flat line, no error
    line3, _ = draw_P(ax, np.full(w, np.nan), h, "blue")
    np.testing.assert_allclose(line3.get_ydata(), base)
    fig.canvas.draw()


def test_occupancy_figure(tmp_path: Path, scene_obs) -> None:
    from laxray.perception.belief import ExactPerception
    from laxray.viz import OCCUPANCY_DPI, OCCUPANCY_FIGSIZE, occupancy_figure

    _, obs = scene_obs
    obs = obs.without_truth()
    belief = ExactPerception().update(obs)
    out = occupancy_figure(obs, belief, None, tmp_path / "occ.png")
    assert out == tmp_path / "occ.png"
    assert {p.name for p in tmp_path.iterdir()} == {"occ.png"}
    img = _read_png(out)
    w, h = (round(s * OCCUPANCY_DPI) for s in OCCUPANCY_FIGSIZE)
    assert img.shape[:2] == (h, w)
    assert len(np.unique(img[::5, ::5, :3].reshape(-1, 3), axis=0)) > 50
    # a plain array works too, with or without P
    small = occupancy_figure(obs, belief.p, belief.P_normalised, tmp_path / "small.png", dpi=40,
                             title="p only")
    assert _read_png(small).shape[:2] == (round(OCCUPANCY_FIGSIZE[1] * 40),
                                          round(OCCUPANCY_FIGSIZE[0] * 40))
    with pytest.raises(ValueError, match="shape"):
        occupancy_figure(obs, belief.p[:-1], None, tmp_path / "bad.png")
    with pytest.raises(ValueError, match="entries"):
        occupancy_figure(obs, belief.p, belief.P[:-1], tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()
