"""Missing depth readings filled from colour-matched neighbours (laxray.perception.fill)."""

from __future__ import annotations

import numpy as np
import pytest

from laxray.perception.fill import fill_missing
from laxray.perception.frame import frame_observation, robot_view
from laxray.render import render
from laxray.robot.sensor import PRIMESENSE
from laxray.sim import generate_scene

WOOD = (205, 190, 165)
RED = (200, 80, 70)
BLUE = (70, 110, 200)


def _frame() -> tuple[np.ndarray, np.ndarray]:
    """A wall at 1 m (wood), a red body at 0.5 m in columns 30-44, on 40 x 60 pixels."""
    depth = np.full((40, 60), 1.0)
    rgb = np.empty((40, 60, 3), dtype=np.uint8)
    rgb[:] = WOOD
    depth[:, 30:45] = 0.5
    rgb[:, 30:45] = RED
    return depth, rgb


def test_shadow_strip_takes_the_farther_surface_and_edge_dropouts_the_body() -> None:
    depth, rgb = _frame()
    seen = depth.copy()
    seen[:, 22:31] = np.nan   # the projector shadow left of the body, and its first column
    out, done = fill_missing(seen, rgb)
    assert done[:, 22:31].all() and not done[:, :22].any() and not done[:, 31:].any()
    np.testing.assert_allclose(out[:, 22:30], 1.0)   # wood-coloured: the wall behind the edge
    np.testing.assert_allclose(out[:, 30], 0.5)      # red: the body's own dropped edge
    np.testing.assert_array_equal(out[~done], depth[~done])


def test_shading_and_colour_noise_do_not_stop_the_fill() -> None:
    depth, rgb = _frame()
    rng = np.random.default_rng(0)
    shaded = rgb.astype(float) * 0.6 + rng.normal(0.0, 2.0, rgb.shape)
    rgb = np.clip(np.round(shaded), 0, 255).astype(np.uint8)
    seen = depth.copy()
    seen[:, 22:30] = np.nan
    out, done = fill_missing(seen, rgb)
    assert done[:, 22:30].all()
    np.testing.assert_allclose(out[:, 22:30], 1.0)


def test_a_third_colour_or_a_long_run_stays_missing() -> None:
    depth, rgb = _frame()
    rgb[:, 24:28] = BLUE              # something the neighbours do not continue
    seen = depth.copy()
    seen[:, 22:30] = np.nan
    out, done = fill_missing(seen, rgb)
    assert not done[:, 24:28].any() and np.isnan(out[:, 24:28]).all()
    assert done[:, 22:24].all() and done[:, 28:30].all()
    _, done = fill_missing(seen, rgb, max_gap=4)   # the run (8 pixels) is too long
    assert not done.any()


def test_one_surface_is_interpolated_in_inverse_depth() -> None:
    u = np.arange(60)
    depth = np.tile(1.0 / (1.0 + 0.002 * u), (10, 1))    # a plane: 1/z affine in u
    rgb = np.empty((10, 60, 3), dtype=np.uint8)
    rgb[:] = WOOD
    seen = depth.copy()
    seen[:, 20:26] = np.nan
    out, done = fill_missing(seen, rgb)
    assert done[:, 20:26].all()
    np.testing.assert_allclose(out, depth, rtol=1e-12)


def test_a_step_between_one_colour_takes_the_nearer_end() -> None:
    depth, rgb = _frame()
    rgb[:] = WOOD                     # body and wall of one colour: which is which is unknown
    seen = depth.copy()
    seen[:, 26:30] = np.nan
    out, done = fill_missing(seen, rgb)
    assert done[:, 26:30].all()
    np.testing.assert_allclose(out[:, 26:30], 0.5)   # never behind a surface that may be there


def test_a_receding_bare_shelf_takes_the_shelfs_own_depth() -> None:
    # a side wall seen at a grazing angle: one colour, depth rising steeply along the row
    u = np.arange(60)
    wall = np.tile(1.0 / (1.6 - 0.015 * u), (10, 1))    # 0.63 m to 1.4 m: a plane
    rgb = np.empty((10, 60, 3), dtype=np.uint8)
    rgb[:] = WOOD
    seen = wall.copy()
    seen[:, 15:45] = np.nan           # most of it dropped out
    out, done = fill_missing(seen, rgb)
    assert done[:, 15:45].all()
    assert (out[:, 15:45] < 0.8 * wall[:, 15:45]).any()  # the nearer end: far too near
    out, done = fill_missing(seen, rgb, shelf_depth=wall)
    assert done[:, 15:45].all()
    np.testing.assert_allclose(out, wall)
    # a body of the shelf's colour in front of it: the nearer end still wins where it is not
    # the shelf, so the fill is never behind a surface that may be there
    depth, rgb = _frame()
    rgb[:] = WOOD
    seen = depth.copy()
    seen[:, 26:30] = np.nan
    shelf = np.full(depth.shape, 1.0)
    out, _ = fill_missing(seen, rgb, shelf_depth=shelf)
    np.testing.assert_allclose(out[:, 26:30], 0.5)
    seen[:, 40:44] = np.nan           # a gap inside the body: both ends the body's, kept
    out, _ = fill_missing(seen, rgb, shelf_depth=shelf)
    np.testing.assert_allclose(out[:, 40:44], 0.5)
    with pytest.raises(ValueError, match="shelf depth"):
        fill_missing(seen, rgb, shelf_depth=shelf[:10])


def test_a_frame_without_missing_readings_is_unchanged() -> None:
    depth, rgb = _frame()
    out, done = fill_missing(depth, rgb)
    assert not done.any()
    np.testing.assert_array_equal(out, depth)
    obs = render(generate_scene(6, 3))
    a = frame_observation(obs.depth, obs.rgb, obs.camera, obs.shelf, obs.target_size)
    b = frame_observation(obs.depth, obs.rgb, obs.camera, obs.shelf, obs.target_size,
                          fill=False)
    np.testing.assert_array_equal(a.depth, b.depth)
    np.testing.assert_array_equal(a.segmentation, b.segmentation)


def test_robot_view_fills_most_of_a_noisy_frame_where_the_camera_sees() -> None:
    obs = render(generate_scene(6, 3))
    noisy = PRIMESENSE.apply_to_observation(obs, np.random.default_rng(0))
    missing = ~np.isfinite(noisy.depth)
    view = robot_view(noisy, PRIMESENSE.effective_sigma)
    filled = missing & np.isfinite(view.depth)
    assert filled.sum() >= 0.8 * missing.sum()
    rel = np.abs(view.depth[filled] - obs.depth[filled]) / obs.depth[filled]
    assert (rel <= 0.02).mean() >= 0.8
    # on the bodies a fill is hardly ever behind the true surface (it could rule out a target)
    body = filled & (obs.segmentation > 0)
    behind = (view.depth[body] - obs.depth[body]) / obs.depth[body] > 0.02
    assert behind.mean() <= 0.02
    # the bare shelf (side walls at grazing angles too) takes its own depth
    shelf = filled & (obs.segmentation == 0)
    rel = np.abs(view.depth[shelf] - obs.depth[shelf]) / obs.depth[shelf]
    assert (rel <= 0.02).mean() >= 0.95
    unfilled = robot_view(noisy, PRIMESENSE.effective_sigma, fill=False)
    assert np.isnan(unfilled.depth[missing]).all()


def test_bad_input_is_refused() -> None:
    depth, rgb = _frame()
    with pytest.raises(ValueError, match="colour"):
        fill_missing(depth, rgb[:10])
    with pytest.raises(ValueError, match="max_gap"):
        fill_missing(depth, rgb, max_gap=0)
    with pytest.raises(ValueError, match="jump_rel"):
        fill_missing(depth, rgb, jump_rel=-1.0)
