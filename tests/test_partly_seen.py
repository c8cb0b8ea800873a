"""A target part of which is seen: the grid's cells, poses fitted to the view, the imagined
scenes' thresholds (``gain``) and the endgame's short pushes up to the wall."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, make_scene

from laxray import render
from laxray.perception.belief import ExactPerception
from laxray.perception.occupancy import ExactOccupancy, pose_disagreement, pose_table
from laxray.policy.actions import body_views
from laxray.policy.endgame import Endgame
from laxray.policy.hypotheses import fitted_poses
from laxray.render import target_pixels, visible_fraction
from laxray.sim.physics import push


def _partly_seen():
    """A cube 68 % seen beside the body in front of it."""
    s = make_scene([box(1, -0.03, 0.2, sx=0.08, sy=0.08),
                    box(2, 0.02, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    assert 0.5 < visible_fraction(s) < 0.9
    return s, obs


def _true_pose(scene) -> np.ndarray:
    t = scene.target
    return np.array([t.center[0], t.center[1], t.yaw])


def test_cells_are_half_the_grid_steps():
    _, obs = _partly_seen()
    table = pose_table(obs.camera, obs.shelf, obs.target_size)
    cells = table.cells
    assert cells.shape == table.poses.shape and np.all(cells >= 0)
    for yaw in np.unique(table.poses[:, 2])[:2]:
        rows = table.poses[:, 2] == yaw
        xs = np.unique(table.poses[rows, 0])
        assert np.allclose(cells[rows, 0], 0.5 * (xs[1] - xs[0]))
    yaws = np.unique(table.poses[:, 2])
    assert np.allclose(cells[:, 2], 0.5 * (yaws[1] - yaws[0]))


def test_the_true_pose_agrees_with_the_view_and_a_moved_one_does_not():
    scene, obs = _partly_seen()
    true = _true_pose(scene)
    moved = np.array([true + [0.015, 0.0, 0.0], true + [0.0, 0.0, 0.3]])
    violations, missing = pose_disagreement(obs, np.vstack([true, moved]))
    assert violations[0] <= 0.01 and missing[0] <= 0.01
    assert np.all(violations[1:] + missing[1:] > 0.03)
    assert pose_disagreement(obs, np.zeros((0, 3)))[0].shape == (0,)


def test_fitted_poses_agree_with_the_view_better_than_the_grid():
    scene, obs = _partly_seen()
    table = pose_table(obs.camera, obs.shelf, obs.target_size)
    keep = ExactOccupancy().consistency(obs, table).keep
    poses, cells = table.poses[keep], table.cells[keep]
    fitted = fitted_poses(obs, poses, cells, np.random.default_rng(0))
    grid_bad = sum(pose_disagreement(obs, poses)).min()
    fit_bad = sum(pose_disagreement(obs, fitted))
    assert len(fitted) >= 1 and fit_bad[0] <= grid_bad and fit_bad[0] < 0.02
    # they stay in the surviving poses' cells, near the true pose
    assert np.linalg.norm(fitted[0, :2] - _true_pose(scene)[:2]) < 0.01
    # the same generator, the same poses
    again = fitted_poses(obs, poses, cells, np.random.default_rng(0))
    assert np.array_equal(fitted, again)


def test_with_no_target_seen_the_poses_are_kept_as_they_are():
    s = make_scene([box(1, 0.0, 0.2, sx=0.16, sy=0.08, h=0.25),
                    box(2, 0.0, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    assert not obs.target_mask.any()
    table = pose_table(obs.camera, obs.shelf, obs.target_size)
    poses = table.poses[:5]
    assert np.array_equal(fitted_poses(obs, poses, table.cells[:5],
                                       np.random.default_rng(0)), poses)


def test_gain_asks_each_scene_for_what_the_real_target_lacks():
    scene, obs = _partly_seen()
    shown_more = make_scene([box(1, -0.06, 0.2, sx=0.08, sy=0.08),
                             box(2, 0.02, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    assert visible_fraction(shown_more) > visible_fraction(scene)
    plain, gain = Endgame(gain=False), Endgame()
    assert np.allclose(plain.thresholds(obs, [scene, shown_more]), plain.success)
    goal = gain.thresholds(obs, [scene, shown_more])
    assert goal[0] == pytest.approx(gain.success)  # the true scene: as it is
    visible, total = target_pixels(shown_more)
    seen = int(np.count_nonzero(obs.target_mask))
    assert goal[1] == pytest.approx(gain.success + (visible - seen) / total)
    assert goal[1] > gain.success


def _at_the_wall():
    """A cube 5 mm from the left wall, a target 88 % seen behind its edge."""
    s = make_scene([box(1, -0.255, 0.2, sx=0.08, sy=0.08),
                    box(2, -0.227, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    return s, render(s).without_truth()


def test_short_pushes_up_to_the_wall_are_offered_with_both_options():
    scene, obs = _at_the_wall()
    views = body_views(obs)
    assert 0.85 < visible_fraction(scene) < 0.9
    for kw, wanted in (({"end_shortest": None, "end_wall_gap": None}, False),
                       ({"end_wall_gap": None}, False), ({"end_shortest": None}, False),
                       ({}, True)):
        pol = Endgame(**kw)
        pol.reset(ExactPerception())
        _, actions = pol.feasible(obs)
        left = [a for a in actions + pol.end_options(obs, views, actions)
                if a.label == 1 and a.direction == "left"]
        assert bool(left) == wanted, kw
        for a in left:  # the body ends at the wall, and the target shows
            after, r = push(scene, None, a.direction, a.distance, start=a.start)
            assert r.moved == (1,) and visible_fraction(after) >= 0.9


def test_the_new_options_are_checked():
    with pytest.raises(ValueError, match="end_shortest"):
        Endgame(end_shortest=0.0)
    with pytest.raises(ValueError, match="end_wall_gap"):
        Endgame(end_wall_gap=-0.001)
