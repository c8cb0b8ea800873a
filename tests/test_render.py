"""Renderer: analytic depths, masks, visible fraction."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, cyl, make_scene

from laxray import Camera, generate_scene, render, visible_fraction
from laxray.camera import look_at


def test_observation_arrays():
    s = generate_scene(6, 0)
    o = render(s)
    assert o.depth.shape == (256, 256) and o.depth.dtype == np.float32
    assert o.rgb.shape == (256, 256, 3) and o.rgb.dtype == np.uint8
    assert o.segmentation.dtype == np.int32
    assert np.isfinite(o.depth).all() and (o.depth > 0).all()
    assert set(np.unique(o.segmentation)) <= {0} | {b.id for b in s.bodies}
    assert (o.target_mask == (o.segmentation == s.target_id)).all()
    assert not (o.target_mask & ~o.amodal_mask).any()
    assert o.without_truth().amodal_mask is None
    assert o.target_size == (0.07, 0.07, 0.07)


def test_empty_shelf_depth_is_analytic():
    # a camera looking straight into the shelf from the front, level
    cam = Camera(64, 64, 50.0, 50.0, 31.5, 31.5, look_at([0, -0.5, 0.3], [0, 1.0, 0.3]))
    s = make_scene([box(1, 0.0, 0.55, h=0.05)], target_id=1, camera=cam)
    o = render(s)
    # the optical axis (between the four central pixels) meets the back wall at depth 1.1;
    # pixel (31, 31) looks slightly off-axis but depth is along the axis: still 1.1
    assert o.depth[31, 31] == pytest.approx(1.1, abs=1e-6)
    assert o.segmentation[31, 31] == 0
    # straight down the image: the floor z = 0 seen by the ray of row v meets it at depth
    # z = 0.3 / ((v - cy) / fy)
    v = 60
    ray = (v - 31.5) / 50.0
    expect = 0.3 / ray
    if expect < 1.1:
        assert o.depth[v, 10] == pytest.approx(expect, abs=1e-6)


def test_box_front_face_depth():
    cam = Camera(64, 64, 50.0, 50.0, 31.5, 31.5, look_at([0, -0.5, 0.05], [0, 1.0, 0.05]))
    s = make_scene([box(1, 0.0, 0.3, sx=0.2, sy=0.1, h=0.1), box(2, 0.0, 0.55, h=0.07)],
                   target_id=2, camera=cam)
    o = render(s)
    # the front face y = 0.25 is at depth 0.75 on every pixel that sees it
    face = o.segmentation == 1
    assert face.sum() > 50
    np.testing.assert_allclose(o.depth[face], 0.75, atol=1e-6)
    assert visible_fraction(s) == 0.0  # the target is straight behind the wide box


def test_cylinder_silhouette_is_round():
    cam = Camera(128, 128, 100.0, 100.0, 63.5, 63.5, look_at([0, -0.5, 0.5], [0, 0.3, 0.0]))
    s = make_scene([cyl(1, 0.0, 0.3, r=0.05, h=0.05), box(2, 0.2, 0.55, h=0.07)], target_id=2,
                   camera=cam)
    o = render(s)
    m = o.segmentation == 1
    pts = cam.backproject(o.depth)[m]
    r = np.hypot(pts[:, 0] - 0.0, pts[:, 1] - 0.3)
    assert (r <= 0.05 + 1e-6).all()
    top = pts[:, 2] > 0.05 - 1e-6
    assert top.sum() > 0 and (np.abs(pts[~top, 2]) <= 0.05 + 1e-6).all()
    # side pixels lie on the curved surface
    np.testing.assert_allclose(r[~top], 0.05, atol=1e-6)


def test_visible_fraction_partial_and_full():
    cam = Camera.default()
    free = make_scene([box(1, -0.2, 0.2), box(2, 0.1, 0.4, sx=0.07, sy=0.07, h=0.07)],
                      target_id=2, camera=cam)
    assert visible_fraction(free) == 1.0
    o = render(free)
    assert (o.target_mask == o.amodal_mask).all()
    half = make_scene([box(1, 0.07, 0.2, sx=0.06, sy=0.04, h=0.2),
                       box(2, 0.1, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=2, camera=cam)
    f = visible_fraction(half)
    assert 0.0 < f < 1.0
    o = render(half)
    assert f == pytest.approx(o.target_mask.sum() / o.amodal_mask.sum())
