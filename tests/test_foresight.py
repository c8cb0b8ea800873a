"""Scenes imagined from an observation, and FORESIGHT, which vets REVEAL's pushes on them."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, cyl, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render
from laxray.perception.belief import ExactPerception
from laxray.policy import make_policy
from laxray.policy.actions import BodyView, body_views, predict
from laxray.policy.base import DEFAULT_POLICY
from laxray.policy.foresight import Foresight
from laxray.policy.hypotheses import SLIVER, Imagination, simplified
from laxray.search import search
from laxray.sim.physics import overlaps


def _surviving(obs):
    pol = Foresight()
    pol.reset(ExactPerception())
    table, alive = pol.surviving(obs)
    return table.poses[alive]


def test_imagined_scenes_look_like_the_observation():
    scene = generate_scene(6, 3)
    obs = render(scene).without_truth()
    views = body_views(obs)
    poses = _surviving(obs)
    scenes = Imagination(obs, views).scenes(poses, 8, np.random.default_rng(1))
    assert len(scenes) >= 6
    for s in scenes:
        # every seen body is there, with its seen label, and the target at a surviving pose
        assert {b.id for b in s.occluders} == {v.label for v in views}
        t = s.target
        assert np.min(np.abs(poses[:, :2] - np.array(t.center)).sum(axis=1)) < 1e-9
        assert [o for o in overlaps(s) if o[2] > 0.003] == []
        # rendered, the imagined scene shows what the camera showed (the target stays hidden)
        d0, d1 = obs.depth, render(s).depth
        both = np.isfinite(d0) & np.isfinite(d1)
        assert np.mean(np.abs(d0[both] - d1[both]) < 0.005) > 0.97


def test_a_clearance_keeps_every_imagined_body_off_the_target():
    scene = generate_scene(8, 5)
    obs = render(scene).without_truth()
    views = body_views(obs)
    poses = _surviving(obs)

    def gaps(im):
        out = []
        for s in im.scenes(poses, 16, np.random.default_rng(2)):
            t = s.target
            out.append(min(t.shape.gap(b.shape) for b in s.bodies if b.id != t.id))
        return np.array(out)

    loose = gaps(Imagination(obs, views))
    kept = gaps(Imagination(obs, views, clearance=0.004))
    assert len(kept) >= 12
    assert kept.min() >= 0.004 - 1e-9
    assert loose.min() < 0.004  # without it, some targets stand against a body
    with pytest.raises(ValueError, match="clearance"):
        make_policy("endgame", clearance=-0.001)


def test_an_imagined_body_reaches_back_by_its_drawn_depth():
    # a cuboid seen face-on: 0.06 wide, its depth drawn between 0.7 and 1.3 of that
    s = make_scene([box(1, 0.0, 0.2, sx=0.06, sy=0.06), box(2, 0.2, 0.5, sx=0.07, sy=0.07,
                                                             h=0.07)], target_id=2)
    obs = render(s).without_truth()
    views = body_views(obs)
    im = Imagination(obs, views, depth_factor=(0.7, 1.3))
    depths = []
    for k in range(10):
        sc = im.scene(np.array([0.2, 0.5, 0.0]), np.random.default_rng(k))
        x0, y0, x1, y1 = sc.body(1).shape.bounds
        depths.append(y1 - y0)
        assert y0 == pytest.approx(0.17, abs=0.004)
    assert 0.7 * 0.06 - 0.005 <= min(depths) and max(depths) <= 1.3 * 0.06 + 0.005
    assert max(depths) - min(depths) > 0.01
    with pytest.raises(ValueError, match="depth_factor"):
        Imagination(obs, views, depth_factor=(0.0, 1.0))


def test_a_body_seen_as_a_line_gets_a_sliver_that_the_target_keeps_off():
    # a body of which the camera shows only a row of points at one depth (a face seen
    # edge-on from above, say): its footprint is that row with a sliver of depth, and the
    # target is not imagined inside the sliver
    s = make_scene([box(1, 0.0, 0.2, sx=0.06, sy=0.06), box(2, 0.2, 0.5, sx=0.07, sy=0.07,
                                                             h=0.07)], target_id=2)
    obs = render(s).without_truth()
    row = np.array([[x, 0.3, 0.05] for x in np.linspace(-0.03, 0.03, 7)])
    line = BodyView(5, np.arange(len(row)), row)
    im = Imagination(obs, [line], depth_factor=(0.01, 0.01), clearance=0.0)
    sc = im.scene(np.array([0.2, 0.5, 0.0]), np.random.default_rng(0))
    x0, y0, x1, y1 = sc.body(5).shape.bounds
    assert (x0, x1) == pytest.approx((-0.03, 0.03), abs=1e-6)
    assert y1 - y0 == pytest.approx(SLIVER, abs=1e-6)
    # a target pose whose front runs 2.5 mm into the sliver (behind the seen row) is refused
    half = 0.035
    assert im.scene(np.array([0.0, 0.3 + 0.003 + half - 0.0005, 0.0]),
                    np.random.default_rng(0)) is None
    assert im.scene(np.array([0.0, 0.3 + SLIVER + half + 0.001, 0.0]),
                    np.random.default_rng(0)) is not None


def test_simplified_keeps_a_convex_polygon_within_its_budget():
    a = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    out = simplified(circle, 8)
    assert len(out) == 8
    e1, e2 = np.roll(out, -1, 0) - out, np.roll(out, -2, 0) - np.roll(out, -1, 0)
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert (cross > 0).all()  # still counter-clockwise and convex


def test_registry_and_arguments():
    assert make_policy("foresight").name == "foresight"
    for bad in ({"samples": 0}, {"top": 0}, {"weight": -1.0}, {"depth": 0}):
        with pytest.raises(ValueError):
            Foresight(**bad)


def test_seeded_decisions_repeat_exactly():
    scene = generate_scene(8, 11)
    first = search(scene, Foresight(seed=3))
    again = search(scene, Foresight(seed=3))
    assert first.actions == again.actions and first.success == again.success


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from([4, 6, 8]))
def test_foresight_reads_only_the_observation_and_never_covers_a_revealed_target(seed, n):
    scene = generate_scene(n, seed, max_visible=0.6)
    obs = render(scene).without_truth()
    assert obs.amodal_mask is None
    perc = ExactPerception()
    pol = Foresight(samples=8)
    pol.reset(perc)
    a = pol.decide(obs, perc.update(obs))
    if a is not None:
        assert predict(obs, a).target_mask.sum() >= obs.target_mask.sum()
        assert len(pol.last_losses) >= 1
        assert all(0.0 <= x <= 1.0 for x in pol.last_losses)


def test_no_feasible_push_is_none_not_an_error():
    # one cylinder jammed between the walls: no blade fits beside it
    s = make_scene([cyl(1, 0.0, 0.3, r=0.29, h=0.1), box(2, 0.25, 0.56, sx=0.07, sy=0.07,
                                                            h=0.07)], target_id=2)
    obs = render(s).without_truth()
    perc = ExactPerception()
    pol = Foresight()
    pol.reset(perc)
    assert pol.decide(obs, perc.update(obs)) is None
    assert search(s, Foresight()).end == "no-action"


def test_the_default_policy_is_registered():
    assert make_policy("default").name == DEFAULT_POLICY


def test_a_hidden_body_stands_only_where_the_view_leaves_it_hidden():
    scene = generate_scene(6, 3)
    obs = render(scene).without_truth()
    views = body_views(obs)
    pol = Foresight()
    pol.reset(ExactPerception())
    table, alive = pol.surviving(obs)
    poses = table.poses[alive]
    hidden = table.poses[np.flatnonzero(pol._view_keep)]
    im = Imagination(obs, views)
    plain = im.scenes(poses, 16, np.random.default_rng(1))
    scenes = im.scenes(poses, 16, np.random.default_rng(1), hidden=hidden, hidden_share=1.0)
    # a drawn hidden pose that overlaps the target or a seen body is left out
    extra = [s for s in scenes if len(s.occluders) == len(views) + 1]
    assert len(extra) >= 2
    for s in extra:
        h = next(b for b in s.occluders if b.id not in {v.label for v in views})
        assert np.min(np.abs(hidden[:, :2] - np.array(h.center)).sum(axis=1)) < 1e-9
        assert [o for o in overlaps(s) if o[2] > 0.003] == []
        # the camera still sees what it saw: the hidden body is not in view
        d0, d1 = obs.depth, render(s).depth
        both = np.isfinite(d0) & np.isfinite(d1)
        assert np.mean(np.abs(d0[both] - d1[both]) < 0.005) > 0.97
    # without hidden bodies asked for, the draws are those of before
    again = im.scenes(poses, 16, np.random.default_rng(1), hidden=hidden, hidden_share=0.0)
    assert [s.target.center for s in again] == [s.target.center for s in plain]
