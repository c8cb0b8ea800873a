"""The target-pose prior: a pose inside a seen body's likely depth weighs less."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_decides_alike, box, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render
from laxray.policy.actions import body_views
from laxray.policy.pose_prior import footprint_points, pose_weights
from laxray.policy.reveal import Reveal
from laxray.search import search

SIZE = (0.07, 0.07, 0.07)


def one_box_view():
    """A 0.08 m cube at (0, 0.2): its front face at y = 0.16 is seen."""
    obs = render(make_scene([box(1, 0.0, 0.2, sx=0.08, sy=0.08),
                             box(2, 0.2, 0.45, sx=0.07, sy=0.07, h=0.07)], 2)).without_truth()
    return [v for v in body_views(obs) if v.label == 1]


def test_footprint_points_lie_in_the_footprint():
    poses = np.array([[0.0, 0.3, 0.0], [0.1, 0.2, 0.7]])
    pts = footprint_points(poses, (0.07, 0.04), n=4)
    assert pts.shape == (2, 16, 2)
    for p, q in zip(poses, pts, strict=True):
        c, s = np.cos(p[2]), np.sin(p[2])
        u = c * (q[:, 0] - p[0]) + s * (q[:, 1] - p[1])
        w = -s * (q[:, 0] - p[0]) + c * (q[:, 1] - p[1])
        assert (np.abs(u) < 0.035).all() and (np.abs(w) < 0.02).all()


def test_a_pose_right_behind_a_seen_body_weighs_less_than_one_far_behind_or_beside():
    views = one_box_view()
    poses = np.array([[0.0, 0.22, 0.0],    # inside the cube
                      [0.0, 0.45, 0.0],    # far behind it
                      [-0.2, 0.22, 0.0]])  # beside it, nothing in front
    w = pose_weights(poses, SIZE, views, (0.7, 1.3), floor=0.1)
    assert w[0] == pytest.approx(0.1)
    assert w[1] == pytest.approx(1.0) and w[2] == pytest.approx(1.0)


def test_the_weight_grows_with_the_room_behind_the_front():
    views = one_box_view()
    ys = np.linspace(0.2, 0.4, 21)
    w = pose_weights(np.column_stack([np.zeros(21), ys, np.zeros(21)]), SIZE, views)
    assert (np.diff(w) >= -1e-12).all() and w[0] < w[-1]


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 1.0))
def test_weights_lie_between_the_floor_and_one(seed, floor):
    obs = render(generate_scene(6, seed)).without_truth()
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-0.25, 0.25, 50), rng.uniform(0.05, 0.55, 50),
                             rng.uniform(0, np.pi, 50)])
    w = pose_weights(poses, SIZE, body_views(obs), floor=floor)
    assert w.shape == (50,) and (w >= floor - 1e-12).all() and (w <= 1 + 1e-12).all()


def test_bad_prior_parameters_are_refused():
    with pytest.raises(ValueError, match="depth_factor"):
        pose_weights(np.zeros((1, 3)), SIZE, [], (1.2, 0.8))
    with pytest.raises(ValueError, match="floor"):
        pose_weights(np.zeros((1, 3)), SIZE, [], floor=1.5)
    with pytest.raises(ValueError, match="prior_depth"):
        Reveal(prior_depth=(0.0, 1.0))
    with pytest.raises(ValueError, match="prior_floor"):
        Reveal(prior_floor=-0.1)


def test_a_floor_of_one_is_the_uniform_belief():
    scene = generate_scene(6, 812)
    a = search(scene, Reveal(), max_steps=4)
    b = search(scene, Reveal(pose_prior=True, prior_floor=1.0), max_steps=4)
    assert a.actions == b.actions


def test_reveal_with_the_prior_is_seeded_and_reads_only_the_observation():
    assert_decides_alike(lambda: Reveal(pose_prior=True), 813)


def test_imagined_targets_are_drawn_in_proportion_to_the_weights():
    from laxray.policy.hypotheses import Imagination

    obs = render(make_scene([box(1, 0.0, 0.2, sx=0.08, sy=0.08),
                             box(2, 0.2, 0.45, sx=0.07, sy=0.07, h=0.07)], 2)).without_truth()
    poses = np.array([[-0.2, 0.45, 0.0], [0.0, 0.45, 0.0], [0.15, 0.5, 0.3]])
    im = Imagination(obs, body_views(obs))
    scenes = im.scenes(poses, 12, np.random.default_rng(0), weights=np.array([0.0, 1.0, 0.0]))
    assert len(scenes) == 12
    assert all(s.target.center == (0.0, 0.45) for s in scenes)
