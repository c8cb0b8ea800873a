"""ENDGAME: REVEAL with its last pushes widened and chosen on imagined scenes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, cyl, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render
from laxray.perception.belief import ExactPerception
from laxray.policy import make_policy
from laxray.policy.actions import body_views, predict
from laxray.policy.endgame import Endgame, _key
from laxray.policy.options import push_options
from laxray.policy.reveal import Reveal
from laxray.policy.risk import shipped_risk_model
from laxray.render import visible_fraction
from laxray.search import search
from laxray.sim.physics import push


def test_registry_and_arguments():
    assert make_policy("endgame").name == "endgame"
    for bad in ({"poses": -1}, {"samples": 0}, {"top": 0}, {"later": 1.5}, {"depth": 0},
                {"margin": -0.1}, {"end_insertions": (0.0,)}, {"end_margin": -0.01},
                {"stall": -1}, {"fruitless": "bodys"}, {"fruitless_after": 0}):
        with pytest.raises(ValueError):
            Endgame(**bad)


def test_without_an_endgame_it_is_reveal():
    scene = generate_scene(6, 5)
    assert search(scene, Endgame(poses=0)).actions == search(scene, Reveal(solid=True)).actions
    plain = Reveal(solid=True, sweep=True, risk_model=shipped_risk_model(sweep=True))
    assert (search(scene, Endgame(poses=0, sweep=True)).actions
            == search(scene, plain).actions)


def test_with_sweep_endgame_offers_rows_pushed_all_the_way_and_ranks_them_with_their_model():
    assert Endgame(sweep=True).risk_model is shipped_risk_model(sweep=True)
    assert not Endgame().sweep and Endgame().risk_model is shipped_risk_model()
    given = shipped_risk_model()
    assert Endgame(sweep=True, risk_model=given).risk_model is given
    named = make_policy("endgame-sweep")
    assert named.name == "endgame-sweep" and named.sweep
    assert named.risk_model is shipped_risk_model(sweep=True)
    post = make_policy("posterior")
    assert not post.sweep and post.risk_model is shipped_risk_model(learned_poses=True)
    made = shipped_risk_model(sweep=True).meta
    assert made["spec"]["sweep"] and made["command"].startswith("laxray train-risk --sweep")
    with pytest.raises(ValueError, match="learned poses with sweep"):
        shipped_risk_model(learned_poses=True, sweep=True)
    # two cubes side by side, a target behind: the row pushed to the right wall is offered
    s = make_scene([box(1, -0.05, 0.2, sx=0.07, sy=0.07), box(2, 0.05, 0.2, sx=0.07, sy=0.07),
                    box(3, 0.0, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=3)
    obs = render(s).without_truth()
    keys = {}
    for sweep in (False, True):
        pol = Endgame(sweep=sweep)
        pol.reset(ExactPerception())
        keys[sweep] = {_key(a): a for a in pol.feasible(obs)[1]}
    new = [a for k, a in keys[True].items() if k not in keys[False]]
    rows = [a for a in new if a.label == 1 and a.direction == "right" and a.group == (2,)]
    assert rows
    hw = s.shelf.width / 2
    assert all(0.0 < hw - (0.05 + 0.035 + a.shifts[-1]) < 0.03 for a in rows)


def test_with_stall_the_endgame_is_played_after_pushes_that_ruled_out_nothing():
    many, few = np.arange(500), np.arange(10)
    pol, off = Endgame(stall=2), Endgame()
    for p in (pol, off):
        p.reset(ExactPerception())
        assert p._in_endgame(few) and not p._in_endgame(many)
        assert not p._in_endgame(few[:0])
    # the run is counted from the observations: a push after which the same poses survive
    scene = generate_scene(6, 5)
    obs = render(scene).without_truth()
    pol.reset(ExactPerception())
    views, actions = pol.feasible(obs)
    for k in range(3):
        _, poses = pol.surviving(obs)
        pol.fruitful(actions)
        assert pol._fruitless_run == k
        assert pol._in_endgame(poses) == (k >= 2 or len(poses) <= pol.poses)
        pol.remember(actions[0], views)
        pol.feasible(obs)
    assert off._fruitless_run == 0


def test_the_endgame_offers_each_blade_depth_and_the_push_up_to_the_wall():
    # a cube 0.04 m from the left wall, a target behind it
    s = make_scene([box(1, -0.22, 0.2, sx=0.08, sy=0.08),
                    box(2, -0.2, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    views = body_views(obs)
    pol = Endgame()
    pol.reset(ExactPerception())
    _, actions = pol.feasible(obs)
    extra = pol.end_options(obs, views, actions)
    left = [a for a in actions if a.label == 1 and a.direction == "left"]
    more = [a for a in extra if a.label == 1 and a.direction == "left"]
    assert left and more
    # further than any ordinary push: the wall_margin is not kept
    assert max(a.distance for a in more) > max(a.distance for a in left) + 0.015
    # the blade at three depths behind the body's front
    assert len({round(a.start[1], 3) for a in more + left}) == 3
    keys = [(a.label, a.direction, round(a.distance, 3), a.start, a.group) for a in extra]
    assert len(keys) == len(set(keys))


def test_last_offered_is_the_set_the_decision_chose_among():
    s = make_scene([box(1, -0.22, 0.2, sx=0.08, sy=0.08),
                    box(2, -0.2, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    for pol in (Endgame(), Endgame(poses=0)):
        pol.reset(ExactPerception())
        views, actions = pol.feasible(obs)
        choice = pol.choose(obs, None, actions, views)
        keys = {_key(a) for a in pol.last_offered}
        assert choice is not None and _key(choice) in keys
        assert {_key(a) for a in actions} <= keys
        if pol.poses == 0:  # REVEAL: its own pushes, its choice first
            assert len(pol.last_offered) == len(actions)
            assert pol.last_offered[0] == choice
        else:  # the endgame: the widened pushes too
            _, poses = pol.surviving(obs, views)
            assert pol._in_endgame(poses)
            extra = pol.end_options(obs, views, actions)
            assert extra and {_key(a) for a in extra} <= keys


#: The registered policies built on Endgame; each must pass the properties every policy has.
ENDGAMES = ["endgame", "endgame-sweep", "endgame-stops", "endgame-poses"]


@pytest.mark.parametrize("name", ENDGAMES)
def test_seeded_decisions_repeat_exactly(name):
    scene = generate_scene(8, 11)
    first = search(scene, make_policy(name, poses=10**6, samples=4, seed=3))
    again = search(scene, make_policy(name, poses=10**6, samples=4, seed=3))
    assert first.actions == again.actions and first.success == again.success


@pytest.mark.parametrize("name", ENDGAMES)
@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 100_000), n=st.sampled_from([4, 6, 8]))
def test_endgame_reads_only_the_observation_and_never_covers_a_revealed_target(name, seed, n):
    scene = generate_scene(n, seed, max_visible=0.6)
    obs = render(scene).without_truth()
    assert obs.amodal_mask is None
    perc = ExactPerception()
    pol = make_policy(name, poses=10**6, samples=4, top=4)  # the endgame at every decision
    pol.reset(perc)
    a = pol.decide(obs, perc.update(obs))
    if a is not None:
        assert predict(obs, a).target_mask.sum() >= obs.target_mask.sum()
        # the top 4 of REVEAL's order, and the further pushes (end_sweep, end_reach) beyond
        assert 1 <= len(pol.last_scores) <= len(pol.last_offered)
        # NaN: a push that could no longer beat REVEAL's choice by the margin
        assert all(0.0 <= x <= 1.0 for x in pol.last_scores if x == x)


def test_scores_cut_short_only_what_cannot_beat_reveals_choice():
    scene = generate_scene(8, 11, max_visible=0.6)
    obs = render(scene).without_truth()
    perc = ExactPerception()
    pol = Endgame(poses=10**6, samples=6, later=0.5, margin=0.05)
    pol.reset(perc)
    perc.update(obs)
    table, poses = pol.surviving(obs)
    views, actions = pol.feasible(obs)
    head = pol.order(obs, table, poses, actions, views)[:8]
    full = pol.scores(obs, views, table.poses[poses], head)
    for keep in (0, 3):
        cut = pol.scores(obs, views, table.poses[poses], head, keep=keep)
        done = np.isfinite(cut)
        assert done[keep] and np.array_equal(cut[done], full[done])
        assert np.all(full[~done] < full[keep] + pol.margin)
        # the push the rule takes is the same
        best = int(np.argmax(np.where(done, cut, -np.inf)))
        assert (full.max() >= full[keep] + pol.margin) == (cut[best] >= cut[keep] + pol.margin)
        if full.max() >= full[keep] + pol.margin:
            assert best == int(np.argmax(full))


@pytest.mark.parametrize("name", ENDGAMES)
def test_no_feasible_push_is_none_not_an_error(name):
    # one cylinder jammed between the walls: no blade fits beside it
    s = make_scene([cyl(1, 0.0, 0.3, r=0.29, h=0.1), box(2, 0.25, 0.56, sx=0.07, sy=0.07,
                                                            h=0.07)], target_id=2)
    obs = render(s).without_truth()
    perc = ExactPerception()
    pol = make_policy(name, poses=10**6)
    pol.reset(perc)
    assert pol.decide(obs, perc.update(obs)) is None
    assert search(s, name).end == "no-action"


def test_with_no_push_of_reveals_own_left_spare_offers_the_widened_ones():
    # a box 0.54 m wide across the middle of the 0.6 m shelf, the target behind it: each side
    # leaves 0.03 m, within REVEAL's wall margin, so REVEAL's own set is empty
    s = make_scene([box(1, 0.0, 0.2, sx=0.54, sy=0.08),
                    box(2, 0.0, 0.45, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    off = Endgame(spare=False)
    off.reset(ExactPerception())
    assert off.feasible(obs)[1] == []
    assert search(s, Endgame(spare=False)).end == "no-action"
    pol = Endgame()
    perc = ExactPerception()
    pol.reset(perc)
    views, actions = pol.feasible(obs)
    assert actions
    assert {a.direction for a in actions} == {"left", "right"}
    assert actions == pol.end_options(obs, views, [])
    assert pol.decide(obs, perc.update(obs)) in actions
    assert search(s, Endgame()).steps > 0
    assert not make_policy("posterior").spare  # measured without it


@pytest.mark.parametrize("seed", [5, 21])
def test_spare_changes_nothing_while_reveals_own_pushes_are_left(seed):
    scene = generate_scene(6, seed)
    on, off = search(scene, Endgame()), search(scene, Endgame(spare=False))
    if off.end != "no-action":
        assert on.actions == off.actions and on.end == off.end
    else:
        assert on.actions[: len(off.actions)] == off.actions


def test_with_end_loops_no_widened_push_repeats_one_made_from_the_same_state():
    scene = generate_scene(8, 11, max_visible=0.6)
    obs = render(scene).without_truth()
    perc = ExactPerception()
    pol = Endgame(poses=10**6, samples=4, top=6, margin=0.0, end_loops=True, end_retry=None)
    pol.reset(perc)
    belief = perc.update(obs)
    made = []
    for _ in range(3):  # the same frame each time: as if every push had moved nothing
        a = pol.decide(obs, belief)
        assert a is not None
        made.append((a.direction, frozenset((a.label, *a.group))))
    assert len(set(made)) == 3
    assert pol.looped(obs) == set(made)


@pytest.mark.parametrize("early", [False, True])
def test_with_end_retry_a_push_comes_again_only_with_a_shallower_blade(early):
    # the same frame each time, as if every push had moved nothing: a push of the same bodies
    # the same way is made again only with its blade end_retry nearer the front; in the
    # endgame (every pose counts as few), or before it with early_retry (none does)
    retry, retried = 0.005, 0
    for seed in (11, 12, 13):
        obs = render(generate_scene(8, seed, max_visible=0.6)).without_truth()
        perc = ExactPerception()
        pol = Endgame(poses=0 if early else 10**6, samples=4, top=6, margin=0.0,
                      end_retry=retry, early_retry=early)
        pol.reset(perc)
        belief = perc.update(obs)
        made: dict[tuple, list[float]] = {}
        for _ in range(5):
            a = pol.decide(obs, belief)
            assert a is not None
            key = (a.direction, frozenset((a.label, *a.group)))
            if key in made:
                assert a.start[1] <= min(made[key]) - retry + 1e-12
                retried += 1
            made.setdefault(key, []).append(a.start[1])
    assert retried > 0  # the rule was exercised


def test_end_retry_must_be_non_negative():
    with pytest.raises(ValueError, match="end_retry"):
        Endgame(end_retry=-0.01)


def test_end_sweep_scores_the_rows_pushed_all_the_way_in_the_endgame_only():
    # two cubes side by side, a target behind: the row pushed to the right wall
    s = make_scene([box(1, -0.05, 0.2, sx=0.07, sy=0.07), box(2, 0.05, 0.2, sx=0.07, sy=0.07),
                    box(3, 0.0, 0.4, sx=0.07, sy=0.07, h=0.07)], target_id=3)
    obs = render(s).without_truth()
    pol = Endgame(poses=10**6, end_sweep=True, samples=4)
    pol.reset(ExactPerception())
    views, actions = pol.feasible(obs)
    assert not pol.sweep  # REVEAL's own set has no row pushed all the way
    far = pol.sweeps(obs, views, actions)
    plain = {_key(a) for a in actions + pol.end_options(obs, views, actions)}
    assert far and not {_key(a) for a in far} & plain
    assert any(a.label == 1 and a.direction == "right" and a.group == (2,) for a in far)
    pol.choose(obs, None, actions, views)
    offered = {_key(a) for a in pol.last_offered}
    assert {_key(a) for a in far} <= offered
    # every one of them is scored, beyond the top of REVEAL's order
    assert len(pol.last_scores) >= min(pol.top, len(pol.last_offered))
    off = Endgame(poses=0, end_sweep=True)  # outside the endgame: REVEAL's choice, its set
    off.reset(ExactPerception())
    off.choose(obs, None, actions, views)
    assert {_key(a) for a in off.last_offered} <= {_key(a) for a in actions}
    assert not {_key(a) for a in off.last_offered} & {_key(a) for a in far}


def test_end_reach_offers_the_push_back_off_a_target_a_body_stands_against():
    # a cylinder standing against a target turned deep behind it (as after a push the
    # target stopped): its seen front face lies within the cylinder's guessed depth
    s = make_scene([cyl(1, 0.078, 0.14, r=0.036),
                    box(2, 0.062, 0.249, sx=0.14, sy=0.07, yaw=1.5, h=0.035)], target_id=2)
    obs = render(s).without_truth()
    assert 0 < obs.target_mask.sum()
    views = body_views(obs)
    with pytest.raises(ValueError, match="back"):
        push_options(obs, views, back="deep")
    guessed = push_options(obs, views)
    seen = push_options(obs, views, back="seen")
    assert not [a for a in guessed if a.direction == "left"]
    lefts = [a for a in seen if a.direction == "left"]
    assert lefts
    # in FOSS the cylinder does go back that way, and shows more of the target
    after, out = push(s, None, "left", lefts[0].distance, start=lefts[0].start)
    assert out.stopped_by == "completed" and 1 in out.moved
    assert visible_fraction(after) > visible_fraction(s)
    pol = Endgame(end_reach=True)
    pol.reset(ExactPerception())
    views, actions = pol.feasible(obs)
    extra = pol.end_options(obs, views, actions)
    far = pol.reaching(obs, views, actions + extra)
    assert [a for a in far if a.label == 1 and a.direction == "left"]
    assert not {_key(a) for a in far} & {_key(a) for a in actions + extra}
