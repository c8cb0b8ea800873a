"""The floor below a seen body point holds no target (``Reveal(solid=True)``)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_decides_alike, box, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import render
from laxray.bench.conditions import get_condition
from laxray.policy.actions import body_views
from laxray.policy.base import make_policy
from laxray.policy.reveal import Reveal
from laxray.policy.solid import Columns, floor_points, inside_seen

SIZE = (0.07, 0.07, 0.07)


def test_a_pose_over_a_point_is_inside_and_one_beside_it_is_not():
    pts = np.array([[0.0, 0.2]])
    poses = np.array([[0.0, 0.2, 0.0],      # centred on the point
                      [0.031, 0.2, 0.0],    # the point 1 mm inside the footprint's edge
                      [0.0, 0.28, 0.0],     # the point in front of the footprint
                      [0.04, 0.2, np.pi / 4]])  # turned: the point inside its corner region
    inside = inside_seen(poses, np.arange(4), SIZE, pts, margin=0.0)
    assert inside.tolist() == [True, True, False, True]
    # shrunk by 5 mm, the point 1 mm inside the edge no longer counts
    assert inside_seen(poses, np.arange(4), SIZE, pts, margin=0.005).tolist() == \
        [True, False, False, True]
    assert inside_seen(poses, np.array([2, 0]), SIZE, pts).tolist() == [False, True]


def test_nothing_to_test_and_bad_margins():
    assert inside_seen(np.zeros((3, 3)), np.arange(3), SIZE, np.zeros((0, 2))).tolist() == \
        [False] * 3
    assert inside_seen(np.zeros((3, 3)), np.arange(3), SIZE, np.zeros((1, 2)),
                       margin=0.04).tolist() == [False] * 3
    with pytest.raises(ValueError, match="margin"):
        inside_seen(np.zeros((1, 3)), np.arange(1), SIZE, np.zeros((1, 2)), margin=-0.01)
    with pytest.raises(ValueError, match="solid_margin"):
        Reveal(solid_margin=-0.001)
    assert floor_points([]).shape == (0, 2)


def test_the_top_of_a_seen_box_rules_out_the_poses_inside_it():
    # a tall box, its top seen from the camera above the shelf; the target hidden behind it
    obs = render(make_scene([box(1, 0.0, 0.2, sx=0.2, sy=0.12, h=0.2),
                             box(2, 0.0, 0.4, sx=0.07, sy=0.07, h=0.07)], 2)).without_truth()
    assert not obs.target_mask.any()
    pts = floor_points([v for v in body_views(obs) if v.label == 1])
    # its floor points reach its back
    assert pts[:, 1].max() > 0.22
    # REVEAL keeps them by default; the default endgame (and posterior's explicit opt-out)
    for plain, solid in [(Reveal(), Reveal(solid=True)),
                         (make_policy("posterior"), make_policy("endgame"))]:
        plain.reset(), solid.reset()
        table, a = plain.surviving(obs)
        _, b = solid.surviving(obs)
        assert set(b) < set(a)
        # a pose centred in the box is hidden from the camera, and ruled out only by the rule
        i = int(np.argmin(np.hypot(table.poses[:, 0], table.poses[:, 1] - 0.2)))
        assert i in set(a) and i not in set(b)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from(["paper", "held-out-shapes", "aspect-4:1",
                                                  "camera-jitter"]),
       st.sampled_from([2, 6, 8]))
def test_the_true_target_is_never_over_a_seen_body_point(seed, condition, count):
    scene = get_condition(condition).scene(count, seed)
    obs = render(scene).without_truth()
    t = scene.target
    pose = np.array([[t.center[0], t.center[1], t.yaw]])
    assert not inside_seen(pose, np.arange(1), t.size + (t.height,),
                           floor_points(body_views(obs)))[0]


def test_reveal_with_the_rule_is_seeded_and_reads_only_the_observation():
    assert_decides_alike(lambda: Reveal(solid=True), 815)


def test_a_tall_body_seen_over_a_short_one_fills_what_the_short_one_vacates():
    scene = make_scene([box(1, 0.0, 0.15, sx=0.12, sy=0.05, h=0.08),
                        box(2, 0.0, 0.3, sx=0.16, sy=0.06, h=0.25),
                        box(3, 0.2, 0.5, sx=0.07, sy=0.07, h=0.07)], 3)
    obs = render(scene).without_truth()
    views = body_views(obs)
    short = next(v for v in views if v.label == 1)
    fill = Columns(obs, views).fill({1}).ravel()[short.pixels]
    truth = render(make_scene([scene.bodies[1], scene.bodies[2]], 3)).depth.ravel()[short.pixels]
    covered = np.isfinite(fill)
    # most of what the short box hides is the tall box's column, and the fill says so
    assert covered.mean() > 0.3
    assert np.abs(fill[covered] - truth[covered]).max() < 0.01
    # with both bodies moved, nothing is known behind them
    assert not np.isfinite(Columns(obs, views).fill({1, 2})).any()


def test_the_columns_are_no_deeper_than_what_is_behind_a_removed_body():
    import dataclasses

    errs = []
    for seed in (891, 2200, 4001, 4002, 4003, 4004):  # 891, 2200: the worst hypothesis drew
        scene = get_condition("held-out-shapes").scene(8, seed)
        obs = render(scene).without_truth()
        views = body_views(obs)
        cols = Columns(obs, views)
        for v in views:
            fill = cols.fill({v.label}, v.pixels).ravel()[v.pixels]
            rest = dataclasses.replace(scene, bodies=tuple(b for b in scene.bodies
                                                           if b.id != v.label))
            truth = render(rest).depth.ravel()[v.pixels]
            ok = np.isfinite(fill)
            errs.append(truth[ok] - fill[ok])
    err = np.concatenate(errs)
    # what the columns show stands there: the camera sees it, or something nearer (a pixel
    # on a face seen at a slant may be a centimetre off; benchmarks/solid_poses.py)
    assert len(err) > 1000
    assert (err <= 0.005).mean() >= 0.95 and (err <= 0.01).mean() >= 0.98
    assert (err <= 0.05).all()


def test_the_fill_at_some_pixels_is_the_whole_fill_there():
    obs = render(get_condition("held-out-shapes").scene(8, 31)).without_truth()
    views = body_views(obs)
    cols = Columns(obs, views)
    for v in views[:3]:
        whole, who = cols.nearest({v.label})
        part, pwho = cols.nearest({v.label}, v.pixels)
        assert np.array_equal(whole.ravel()[v.pixels], part.ravel()[v.pixels])
        assert np.array_equal(who.ravel()[v.pixels], pwho.ravel()[v.pixels])
        rest = np.setdiff1d(np.arange(whole.size), v.pixels)
        assert np.isinf(part.ravel()[rest]).all() and not pwho.ravel()[rest].any()


def test_a_lone_point_counts_only_without_support():
    from laxray.policy.actions import BodyView

    cluster = np.array([[0.0, 0.2, 0.1], [0.002, 0.2, 0.1], [0.0, 0.202, 0.1]])
    lone = np.array([[0.1, 0.3, 0.18]])
    views = [BodyView(1, np.arange(3), cluster), BodyView(2, np.arange(1), lone)]
    assert len(floor_points(views)) == 4
    kept = floor_points(views, support=2)
    assert len(kept) == 3 and not np.isclose(kept[:, 0], 0.1).any()
    with pytest.raises(ValueError, match="support"):
        floor_points(views, support=0)
    with pytest.raises(ValueError, match="solid_support"):
        Reveal(solid_support=0)
