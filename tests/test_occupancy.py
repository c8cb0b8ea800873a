"""Exact occupancy: the true pose is always kept, the bare shelf carries no mass; fusion and
entropy follow the paper."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import box, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render
from laxray.perception.belief import (
    Belief,
    ExactPerception,
    column_distribution,
    entropy,
    fuse_min,
)
from laxray.perception.occupancy import (
    PAPER_GRID,
    ExactOccupancy,
    GridSpec,
    bare_shelf_pixels,
    pose_table,
)
from laxray.render import background


def nearest_pose(table, scene, grid: GridSpec) -> int:
    """Index of the grid pose that stands for the true target pose."""
    t = scene.target
    square = abs(t.size[0] - t.size[1]) < 1e-9
    period = math.pi / 2 if square else math.pi
    yaw = t.yaw % period
    k = int(round(yaw / (period / grid.nrot))) % grid.nrot
    rows = np.arange(len(table.poses)) // (grid.nx * grid.ny) == k
    cand = np.flatnonzero(rows)
    d = np.abs(table.poses[cand, 0] - t.center[0]) / np.ptp(table.poses[cand, 0]) + \
        np.abs(table.poses[cand, 1] - t.center[1]) / np.ptp(table.poses[cand, 1])
    return int(cand[np.argmin(d)])


def shows_bare_shelf(obs) -> np.ndarray:
    """Ground truth: pixels where the renderer drew the empty shelf (segmentation 0) at the
    empty shelf's depth (float32 rounding)."""
    bg = background(obs.camera, obs.shelf)[0]
    return (obs.segmentation == 0) & (np.abs(obs.depth - bg) <= 1e-4 * bg)


def target_alone_depth(scene, camera=None) -> np.ndarray:
    """The true target's own surface depth on every pixel (the shelf's elsewhere)."""
    return render(replace(scene, bodies=(scene.target,)), camera).depth


def check_true_pose_kept(seed, n, max_visible, jitter):
    scene = generate_scene(n, seed, max_visible=max_visible, camera_jitter=jitter)
    obs = render(scene)
    occ = ExactOccupancy()
    table = occ.table(obs)
    cons = occ.consistency(obs.without_truth(), table)
    assert not cons.fallback
    assert cons.keep[nearest_pose(table, scene, PAPER_GRID)]
    p = occ(obs.without_truth())
    assert p.sum() == pytest.approx(1.0)
    # the true location carries mass on (nearly) all of its pixels
    assert (p[obs.amodal_mask] > 0).mean() >= 0.95
    # no mass where the camera sees the bare shelf at its own depth (the issue asks <= 1 %;
    # the zeroing makes it none)
    bare = shows_bare_shelf(obs)
    assert bare.any()
    assert p[bare].sum() <= 0.01
    assert not p[bare].any()
    # exact up to depth_tol: the depth-only test takes a true target pixel only where the
    # target's own surface lies within depth_tol of the empty shelf's
    zeroed = occ.bare(obs.without_truth()) & obs.amodal_mask
    bg = background(obs.camera, obs.shelf)[0]
    own = target_alone_depth(scene)
    assert (own[zeroed] >= bg[zeroed] - occ.depth_tol).all()
    assert not (zeroed & obs.target_mask).any()


@settings(max_examples=300)
@given(st.integers(0, 1_000_000), st.sampled_from([2, 4, 6, 8]), st.sampled_from([0.0, 0.6]))
def test_true_pose_is_always_kept(seed, n, max_visible):
    check_true_pose_kept(seed, n, max_visible, jitter=False)


@settings(max_examples=25)
@given(st.integers(0, 1_000_000), st.sampled_from([2, 8]), st.sampled_from([0.0, 0.6]))
def test_true_pose_is_kept_from_jittered_cameras(seed, n, max_visible):
    check_true_pose_kept(seed, n, max_visible, jitter=True)


def test_bare_shelf_is_zeroed_and_nothing_else_changes():
    scene = generate_scene(6, 41)
    obs = render(scene).without_truth()
    on, off = ExactOccupancy(), ExactOccupancy(bare_shelf=False)
    counts, cons = on.counts(obs)
    plain, _ = off.counts(obs)
    bare = on.bare(obs)
    assert off.bare(obs) is None
    # the same pose set; the sum of its masks, less the bare pixels
    np.testing.assert_array_equal(cons.keep, off.consistency(obs).keep)
    np.testing.assert_array_equal(counts, np.where(bare, 0.0, plain))
    # the old sum put a good share of its mass there
    assert plain[bare].sum() > 0.01 * plain.sum()
    np.testing.assert_allclose(on(obs), counts / counts.sum())


def test_bare_shelf_pixels_from_depth_alone():
    scene = generate_scene(4, 7, max_visible=0.6)
    obs = render(scene)
    bg = background(obs.camera, obs.shelf)[0]
    bare = bare_shelf_pixels(obs.depth, obs.camera, obs.shelf, 0.005, obs.target_mask)
    # every pixel the renderer drew as bare shelf, and only pixels within 5 mm of the shelf
    assert bare[shows_bare_shelf(obs)].all()
    assert (obs.depth[bare] >= bg[bare] - 0.005).all()
    assert not (bare & obs.target_mask).any()
    # a missing reading is unknown, not bare; a reading deeper than the shelf is bare
    depth = obs.depth.copy()
    v, u = np.argwhere(bare)[len(np.argwhere(bare)) // 2]
    depth[v, u] = np.nan
    depth[v, u + 1] += 0.05
    again = bare_shelf_pixels(depth, obs.camera, obs.shelf, 0.005, obs.target_mask)
    assert not again[v, u] and again[v, u + 1]
    nan_obs = replace(obs.without_truth(), depth=depth)
    assert ExactPerception(allow_missing=True).update(nan_obs).p.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="camera is 256 x 256"):
        bare_shelf_pixels(obs.depth[:10], obs.camera, obs.shelf)


@settings(max_examples=10)
@given(st.integers(0, 1_000_000), st.sampled_from([4, 8]))
def test_predicted_views_put_no_mass_where_a_push_would_show_the_shelf(seed, n):
    from laxray.policy.actions import body_views, candidates, predict

    scene = generate_scene(n, seed)
    obs = render(scene).without_truth()
    perc = ExactPerception()
    b0 = perc.update(obs)
    views = body_views(obs)
    by_label = {v.label: v for v in views}
    bg = background(obs.camera, obs.shelf)[0].astype(np.float32)
    preds = [predict(obs, a, by_label[a.label]) for a in candidates(obs, views=views)]
    for pred, b in zip(preds, perc.update_many(preds, b0), strict=True):
        # the pixels a push is predicted to uncover onto the empty shelf hold nothing
        shown = (pred.depth == bg) & (obs.depth < bg - 0.005)
        assert not b.p[shown].any() and not b.fused[shown].any()


def test_pixels_seen_bare_stay_empty_under_pose_fusion():
    from laxray import push

    scene = generate_scene(4, 5)
    for fusion in ("min", "poses"):
        perc = ExactPerception(fusion=fusion)
        obs = render(scene).without_truth()
        b = perc.update(obs)
        seen = perc.occupancy.bare(obs)
        s = scene
        for body in (1, 2, 3):
            s, _ = push(s, body, "right", 0.1)
            o = render(s).without_truth()
            b = perc.update(o, b)
            seen |= perc.occupancy.bare(o)
            assert not b.fused[seen].any()


def test_noisy_frames_keep_the_true_target_covered():
    from laxray.perception.frame import robot_view
    from laxray.robot.sensor import PRIMESENSE

    rng = np.random.default_rng(3)
    perc = ExactPerception(allow_missing=True)
    for seed in range(4):
        scene = generate_scene(6, 900 + seed)
        truth = render(scene)
        frame = PRIMESENSE.apply_to_observation(truth, rng)
        noisy = robot_view(frame, PRIMESENSE.effective_sigma)
        p = perc.update(noisy.without_truth()).p
        assert (p[truth.amodal_mask] > 0).mean() >= 0.95
        # the bare shelf that has a reading is still recognised through the noise (the
        # projector's shadows beside the bodies have none: robot_view fills them from the
        # colour-matched neighbour, and where that leaves them unknown they keep their mass)
        bare = shows_bare_shelf(truth) & np.isfinite(frame.depth)
        assert p[bare].sum() <= 0.01


def test_visible_target_concentrates_the_distribution():
    cam_scene = make_scene([box(1, -0.2, 0.2), box(2, 0.1, 0.4, sx=0.07, sy=0.07, h=0.07)],
                           target_id=2)
    obs = render(cam_scene)
    p = ExactOccupancy()(obs.without_truth())
    # every kept pose explains the visible target: most mass sits on the true mask
    assert p[obs.amodal_mask].sum() > 0.6
    hidden = generate_scene(6, 3)
    ph = ExactOccupancy()(render(hidden).without_truth())
    assert (ph > 0).sum() > (p > 0).sum()


def test_finer_grid_is_sharper():
    scene = generate_scene(6, 11)
    obs = render(scene).without_truth()
    coarse = ExactOccupancy()(obs)
    fine = ExactOccupancy(grid=GridSpec(28, 32, 8))(obs)
    assert (fine > 0).sum() <= (coarse > 0).sum() * 1.05


def test_pose_table_is_cached_and_sized():
    scene = generate_scene(2, 0)
    obs = render(scene)
    a = pose_table(obs.camera, obs.shelf, obs.target_size)
    b = pose_table(obs.camera, obs.shelf, obs.target_size)
    assert a is b and len(a) == 14 * 16 * 8
    assert (np.diff(a.core_start) <= np.diff(a.start)).all()
    assert (np.diff(a.start) <= np.diff(a.grown_start)).all()
    with pytest.raises(ValueError, match="positive integer"):
        GridSpec(0, 4, 4)


def test_fusion_equations():
    p0 = np.array([[0.5, 0.25], [0.0, 0.25]])
    p1 = np.array([[0.0, 0.5], [0.0, 0.5]])
    fused = fuse_min(p1, p0)
    np.testing.assert_allclose(fused, [[0.0, 0.25], [0.0, 0.25]])
    P = fused.sum(axis=0)
    assert entropy(P) == pytest.approx(-0.5 * math.log(0.5))
    np.testing.assert_allclose(column_distribution(fused), [0.0, 1.0])
    # a real view never empties the belief; a predicted one may (a certain reveal)
    disjoint = np.array([[1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(fuse_min(disjoint, p1), disjoint)
    assert not fuse_min(disjoint, p1, fallback=False).any()
    assert entropy(np.zeros(3)) == 0.0


def test_beliefs_lose_mass_over_pushes():
    from laxray import push

    scene = generate_scene(4, 5)
    for fusion in ("min", "poses"):
        perc = ExactPerception(fusion=fusion)
        b = perc.update(render(scene).without_truth())
        assert b.P.sum() == pytest.approx(1.0)
        s = scene
        alive = b.alive.sum()
        for body in (1, 2, 3):
            s, r = push(s, body, "right", 0.1)
            b2 = perc.update(render(s).without_truth(), b)
            assert b2.P.sum() <= b.P.sum() + 1e-9
            assert b2.step == b.step + 1
            if fusion == "poses":
                assert b2.alive.sum() <= alive
                alive = b2.alive.sum()
            b = b2
        assert isinstance(b, Belief) and b.fusion == fusion


def test_bad_observations_are_refused():
    scene = generate_scene(2, 1)
    obs = render(scene)
    perc = ExactPerception()
    with pytest.raises(ValueError, match="amodal"):
        perc.update(obs)
    robot = obs.without_truth()
    with pytest.raises(ValueError, match="camera is 256 x 256"):
        perc.update(replace(robot, depth=robot.depth[:100]))
    nan = robot.depth.copy()
    nan[10, 10] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        perc.update(replace(robot, depth=nan))
    assert ExactPerception(allow_missing=True).update(replace(robot, depth=nan)).P.sum() > 0
    with pytest.raises(ValueError, match="no valid reading"):
        perc.update(replace(robot, depth=np.full_like(nan, np.nan)))
    with pytest.raises(ValueError, match="said to be visible"):
        perc.update(robot, target_visible=True)
    with pytest.raises(ValueError, match="unknown fusion"):
        ExactPerception(fusion="max")
