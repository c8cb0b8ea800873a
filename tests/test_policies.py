"""Push candidates, predicted observations, the policies and the search loop."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, cyl, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, push, render
from laxray.perception.belief import ExactPerception
from laxray.policy import available, candidates, make_policy, predict
from laxray.policy.actions import Action, body_views
from laxray.policy.base import Policy
from laxray.search import search


def test_candidates_start_at_the_edge_and_stop_before_neighbours():
    s = make_scene([box(1, -0.1, 0.3), box(2, 0.05, 0.3), box(3, 0.0, 0.55, h=0.07)],
                   target_id=3)
    obs = render(s).without_truth()
    acts = {(a.label, a.direction): a for a in candidates(obs)}
    right = acts[(1, "right")]
    # the blade stands left of body 1 and the push stops short of body 2 (gap 0.1 m)
    assert right.start[0] < -0.125
    assert 0.08 < right.body_shift < 0.1
    left = acts[(1, "left")]
    assert left.start[0] > -0.075
    assert -left.body_shift == pytest.approx(-0.125 + 0.3 - 0.005, abs=0.01)
    # pushing as planned moves the body as expected and nothing else
    s2, r = push(s, None, right.direction, right.distance, start=right.start)
    assert r.moved == (1,) and r.stopped_by == "completed"
    moved = s2.body(1).center[0] - s.body(1).center[0]
    assert moved == pytest.approx(right.body_shift, abs=0.003)


def test_prediction_matches_the_simulator_when_nothing_is_behind():
    s = make_scene([cyl(1, -0.1, 0.25, r=0.04), box(2, 0.2, 0.5, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    a = next(a for a in candidates(obs) if a.label == 1 and a.direction == "right")
    pred = predict(obs, a)
    s2, _ = push(s, None, a.direction, a.distance, start=a.start)
    real = render(s2)
    m_pred, m_real = pred.segmentation == 1, real.segmentation == 1
    iou = (m_pred & m_real).sum() / (m_pred | m_real).sum()
    assert iou > 0.9
    both = m_pred & m_real
    err = np.abs(pred.depth[both] - real.depth[both])
    # the moved visible surface is not quite the surface seen after the move (a cylinder turns
    # another side to the camera), so allow a little at the rim
    assert np.median(err) < 0.002 and np.percentile(err, 95) < 0.01
    # uncovered pixels show the empty shelf, as in the real image here
    gone = (obs.segmentation == 1) & ~m_pred
    assert np.abs(pred.depth[gone] - real.depth[gone]).max() < 1e-4


def test_blocked_lane_is_not_offered():
    # body 2 stands in front of body 1's left side: no right push of body 1
    s = make_scene([box(1, 0.0, 0.4), box(2, -0.03, 0.2, sx=0.06, sy=0.06),
                    box(3, 0.2, 0.55, h=0.07)], target_id=3)
    obs = render(s).without_truth()
    assert (1, "right") not in {(a.label, a.direction) for a in candidates(obs)}


def test_registry():
    names = available()
    for n in ("uniform", "dar", "der-1", "der-2", "der-3"):
        assert make_policy(n).name == n
    assert make_policy("der-5").n == 5
    assert "dar" in names
    with pytest.raises(ValueError, match="unknown policy 'nope'.*dar"):
        make_policy("nope")


@given(st.integers(0, 100_000), st.sampled_from([2, 4, 6]))
def test_dar_never_covers_a_revealed_target(seed, n):
    scene = generate_scene(n, seed, max_visible=0.6)
    obs = render(scene).without_truth()
    perc = ExactPerception()
    pol = make_policy("dar")
    pol.reset(perc)
    a = pol.decide(obs, perc.update(obs))
    if a is not None:
        assert predict(obs, a).target_mask.sum() >= obs.target_mask.sum()


class Spy(Policy):
    name = "spy"

    def choose(self, obs, belief, actions, views):
        self.seen = obs
        return actions[0]


class Never(Policy):
    name = "never"

    def choose(self, obs, belief, actions, views):
        return None


def test_search_record_and_no_truth_reaches_the_policy():
    scene = generate_scene(4, 2)
    spy = Spy()
    ep = search(scene, spy, max_steps=2)
    assert spy.seen.amodal_mask is None
    assert ep.steps == len(ep.actions) == len(ep.records) <= 2
    d = ep.to_dict()
    for key in ("success", "steps", "actions", "records", "end"):
        assert key in d
    for r in ep.records:
        assert 0.0 <= r.visible_fraction <= 1.0 and r.decision_time >= 0


def test_search_ends_when_no_push_is_possible():
    ep = search(generate_scene(4, 2), Never())
    assert ep.end == "no-action" and ep.steps == 0 and not ep.success


def test_search_with_a_visible_target_needs_no_push():
    s = make_scene([box(1, -0.2, 0.2), box(2, 0.1, 0.4, sx=0.07, sy=0.07, h=0.07)],
                   target_id=2)
    ep = search(s, "dar")
    assert ep.success and ep.steps == 0 and ep.end == "revealed"


def test_search_arguments():
    s = generate_scene(2, 0)
    with pytest.raises(ValueError, match="unknown perception"):
        search(s, "dar", perception="magic")
    with pytest.raises(ValueError, match="success"):
        search(s, "dar", success=1.5)


@pytest.mark.parametrize("policy", ["uniform", "dar", "der-1", "der-2"])
def test_policies_find_the_target_in_easy_scenes(policy):
    wins = [search(generate_scene(2, 500 + k), policy).success for k in range(8)]
    assert sum(wins) >= 6


def test_der3_runs_and_finds_targets():
    wins = [search(generate_scene(2, 700 + k), "der-3", max_steps=4).success for k in range(2)]
    assert sum(wins) >= 1


def test_pose_fusion_search():
    ep = search(generate_scene(4, 9), "der-1", fusion="poses")
    assert ep.steps >= 1


def test_failed_push_is_not_repeated():
    # body 1 is pressed against the right wall: pushing it right cannot move it
    s = make_scene([box(1, 0.3 - 0.026, 0.3, h=0.15), box(2, -0.2, 0.5, h=0.07)],
                   target_id=2)
    obs = render(s).without_truth()
    views = body_views(obs)
    assert views
    ep = search(s, "dar", max_steps=4)
    pushes = [(a["label"], a["direction"], round(a["start"][0], 2)) for a in ep.actions]
    assert len(pushes) == len(set(pushes)) or ep.success


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 30), st.sampled_from(["left", "right"]), st.floats(0.01, 0.3),
       st.floats(-0.3, 0.3), st.floats(0.0, 0.6), st.floats(0.0, 0.02),
       st.lists(st.integers(1, 30), max_size=3), st.booleans())
def test_action_round_trips_through_its_dict(label, direction, distance, x, y, approach,
                                             group, with_shifts):
    shifts = tuple(0.1 + 0.01 * k for k in range(len(group) + 1)) if with_shifts else ()
    a = Action(label, direction, distance, (x, y), approach, tuple(group), shifts)
    assert Action.from_dict(a.to_dict()) == a
