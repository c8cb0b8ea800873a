"""The memory of bodies a push left short of its plan (laxray.policy.stops)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import box, make_scene

from laxray import push, render
from laxray.policy import candidates, make_policy
from laxray.policy.actions import Action, body_views
from laxray.policy.stops import StopMemory


def _scene():
    # body 1 is deeper than it looks (0.25 m) and reaches back beside the target, so a push
    # of it to the right, planned up to body 2 (about 8 cm), is stopped by the target after
    # about 2.5 cm
    return make_scene([box(1, -0.1, 0.3, sx=0.08, sy=0.25), box(2, 0.08, 0.2, sx=0.1, sy=0.05),
                       box(3, 0.0, 0.45, sx=0.07, sy=0.07, h=0.07)], target_id=3)


def _right_of_1(obs, policy=None):
    views = body_views(obs)
    acts = policy.options(obs, views) if policy is not None else candidates(obs, views=views)
    return views, [a for a in acts if 1 in (a.label, *a.group) and a.direction == "right"
                   and dict(a.planned_moves).get(1, 0.0) > 0]


def test_a_body_stopped_short_is_not_pushed_further_that_way():
    s = _scene()
    obs = render(s).without_truth()
    views, right = _right_of_1(obs)
    a = max(right, key=lambda a: a.distance)
    s2, r = push(s, None, a.direction, a.distance, start=a.start)
    assert r.stopped_by == "target"
    mem = StopMemory()
    mem.before(a, views)
    obs2 = render(s2).without_truth()
    views2 = body_views(obs2)
    mem.after(views2)
    assert mem.stops and all(s[0] == "right" for s in mem.stops)
    # every push that would move body 1 further right is refused, but for a shallower blade
    again = Action(1, "right", 0.1, (a.start[0] + 0.01, a.start[1] + 0.03))
    assert mem.blocks(again, views2)
    assert mem.blocks(a, views2)
    assert not mem.blocks(Action(1, "right", 0.1, (a.start[0], a.start[1] - 0.03)), views2)
    # the other way is not, and neither is a push of another body
    assert not mem.blocks(Action(1, "left", 0.1, (0.05, 0.25)), views2)
    assert not mem.blocks(Action(2, "right", 0.05, (0.06, 0.2)), views2)
    # moved away from where it stopped, body 1 may be pushed that way again
    s3, _ = push(s2, 1, "left", 0.08)
    assert not mem.blocks(again, body_views(render(s3).without_truth()))
    # what is kept survives its JSON form
    back = StopMemory()
    back.restore(json.loads(json.dumps(mem.state())))
    assert back.stops == mem.stops and back.blocks(again, views2)


def test_a_push_that_goes_as_planned_is_not_kept():
    s = make_scene([box(1, -0.1, 0.3), box(2, 0.2, 0.5, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    views = body_views(obs)
    a = next(a for a in candidates(obs, views=views) if a.label == 1 and a.direction == "right")
    s2, r = push(s, None, a.direction, a.distance, start=a.start)
    assert r.stopped_by == "completed"
    mem = StopMemory()
    mem.before(a, views)
    mem.after(body_views(render(s2).without_truth()))
    assert mem.stops == []


def test_reveal_with_stops_offers_no_push_into_a_known_stop():
    s = _scene()
    pol = make_policy("reveal", stops=True)
    pol.reset()
    obs = render(s).without_truth()
    views, right = _right_of_1(obs, pol)
    a = max(right, key=lambda a: a.distance)
    pol.feasible(obs)
    pol.remember(a, views)
    s2, r = push(s, None, a.direction, a.distance, start=a.start)
    assert r.stopped_by == "target"
    obs2 = render(s2).without_truth()
    _, offered = pol.feasible(obs2)
    assert offered
    assert not any(dict(b.planned_moves).get(1, 0.0) > 0 for b in offered
                   if b.direction == "right")
    # the plain rule (a push from about the same place) leaves some of them offered
    plain = make_policy("reveal")
    plain.reset()
    plain.feasible(obs)
    plain.remember(a, views)
    _, offered = plain.feasible(obs2)
    assert any(dict(b.planned_moves).get(1, 0.0) > 0 for b in offered if b.direction == "right")
    # and the kept stops go through the policy's episode state
    meta, arrays = pol.episode_state()
    again = make_policy("reveal", stops=True)
    again.reset()
    again.restore_episode(json.loads(json.dumps(meta)), arrays)
    assert again._stops.stops == pol._stops.stops


def _stopped_by_the_target():
    """The first generated scene (6 occluders) with a push of REVEAL's that the hidden target
    stops after the body has moved, the target still unseen: scene, policy, push, frames."""
    from laxray import generate_scene
    from laxray.policy.reveal import Reveal

    for seed in range(100):
        s = generate_scene(6, seed)
        obs = render(s).without_truth()
        pol = Reveal(stop_poses=True)
        pol.reset()
        views = body_views(obs)
        for a in pol.options(obs, views):
            s2, r = push(s, None, a.direction, a.distance, start=a.start)
            obs2 = render(s2).without_truth()
            if (r.stopped_by == "target" and a.label in r.moved and r.distance < a.distance - 0.03
                    and not obs2.target_mask.any()):
                return s, pol, a, (obs, views), obs2
    raise AssertionError("no such push in 100 scenes")


def test_a_stop_narrows_the_poses_to_those_beside_the_stopped_body():
    """After a push into the hidden target (``stop_poses``), the poses left are some of those
    the view leaves open, the true pose's neighbours among them."""
    from laxray.policy.reveal import Reveal
    from laxray.policy.stops import grid_step

    s, pol, a, (obs, views), obs2 = _stopped_by_the_target()
    pol.surviving(obs, views)
    pol.remember(a, views)
    views2, _ = pol.feasible(obs2)
    assert pol._stop_leads.leads
    table, narrowed = pol.surviving(obs2, views2)
    plain = Reveal()
    plain.reset()
    plain.surviving(obs, views)
    _, wide = plain.surviving(obs2, views2)
    assert 0 < len(narrowed) < len(wide) and set(narrowed) <= set(wide)
    # the open grid poses nearest the true one (within half a step each way) are kept
    dx, dy = grid_step(table.poses)
    tx, ty = s.target.position
    near = np.flatnonzero((np.abs(table.poses[:, 0] - tx) <= dx / 2 + 1e-9)
                          & (np.abs(table.poses[:, 1] - ty) <= dy / 2 + 1e-9))
    open_near = np.intersect1d(near, wide)
    assert len(open_near) and set(open_near) <= set(narrowed)


def test_the_stop_poses_state_survives_its_json_form():
    from laxray.policy.reveal import Reveal

    _, pol, a, (obs, views), obs2 = _stopped_by_the_target()
    pol.surviving(obs, views)
    pol.remember(a, views)
    views2, _ = pol.feasible(obs2)
    meta, arrays = pol.episode_state()
    back = Reveal(stop_poses=True)
    back.reset()
    back.restore_episode(json.loads(json.dumps(meta)), arrays)
    assert back._stop_leads.leads == pol._stop_leads.leads
    assert np.array_equal(back.surviving(obs2, views2)[1], pol.surviving(obs2, views2)[1])


def test_with_stop_for_the_narrowing_ends_after_that_many_decisions():
    from laxray.policy.reveal import Reveal

    s, pol, a, (obs, views), obs2 = _stopped_by_the_target()
    short = Reveal(stop_poses=True, stop_for=1)
    for p in (pol, short):
        p.reset()
        p.surviving(obs, views)
        p.remember(a, views)
    narrowed = []
    for p in (pol, short):
        views2, _ = p.feasible(obs2)
        narrowed.append(p.surviving(obs2, views2)[1])
        assert p._stop_leads.since == 0
    assert np.array_equal(narrowed[0], narrowed[1])
    # a push made from there (one that moves nothing keeps the stopped bodies where they are)
    nothing = Action(a.label, "left" if a.direction == "right" else "right", 0.01, a.start)
    after = []
    for p in (pol, short):
        p.remember(nothing, views2)
        views3, _ = p.feasible(obs2)
        after.append(p.surviving(obs2, views3)[1])
    assert np.array_equal(after[0], narrowed[0])  # as long as the bodies stand there
    assert len(after[1]) > len(narrowed[1])  # one decision only
    with pytest.raises(ValueError, match="stop_for"):
        Reveal(stop_for=0)
