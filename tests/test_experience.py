"""Experience: a push already made from the same layout is predicted by the frame it gave."""

from __future__ import annotations

import numpy as np
from conftest import box, make_scene

from laxray import push, render
from laxray.perception.belief import ExactPerception
from laxray.policy import candidates
from laxray.policy.actions import Action
from laxray.policy.experience import Experience, same_layout, same_push
from laxray.policy.reveal import Reveal


def hidden_row():
    """A tall box in front, another straight behind it (hidden), the target behind both."""
    return make_scene([box(1, 0.0, 0.2, sx=0.08, sy=0.08, h=0.2),
                       box(2, 0.0, 0.35, sx=0.09, sy=0.08, h=0.2),
                       box(3, 0.0, 0.5, sx=0.07, sy=0.07, h=0.07)], 3)


def right_push(obs, reveal: bool = False):
    """The longest push of box 1 to the right, of the paper's candidates or REVEAL's."""
    if reveal:
        pol = Reveal()
        pol.reset(ExactPerception())
        pushes = pol.feasible(obs)[1]
    else:
        pushes = candidates(obs, max_distance=0.15)
    return max((a for a in pushes if a.label == 1 and a.direction == "right"),
               key=lambda a: a.distance)


def test_same_layout_and_same_push():
    d = np.full((40, 50), 0.6, np.float32)
    assert same_layout(d, d.copy())
    noisy = d + np.random.default_rng(0).normal(0, 0.002, d.shape).astype(np.float32)
    assert same_layout(d, noisy)
    moved = d.copy()
    moved[:, :10] = 0.4  # a fifth of the image changed
    assert not same_layout(d, moved)
    holes = d.copy()
    holes[:30] = np.nan  # too little read in both to tell
    assert not same_layout(d, holes)
    assert not same_layout(d, d[:, :-1])
    a = Action(1, "left", 0.1, (0.05, 0.2))
    assert same_push(a, Action(7, "left", 0.103, (0.052, 0.198)))  # labels may differ
    assert not same_push(a, Action(1, "right", 0.1, (0.05, 0.2)))
    assert not same_push(a, Action(1, "left", 0.12, (0.05, 0.2)))
    assert not same_push(a, Action(1, "left", 0.1, (0.07, 0.2)))


def test_experience_returns_the_frame_a_push_gave_from_that_layout():
    s1 = hidden_row()
    obs1 = render(s1).without_truth()
    a = right_push(obs1)
    s2, _ = push(s1, None, a.direction, a.distance, start=a.start)
    obs2 = render(s2).without_truth()
    ex = Experience()
    ex.made(a)  # no frame observed yet: nothing to note
    ex.observe(obs1)
    assert ex.outcome(obs1, a) is None and len(ex) == 0
    ex.made(a)
    assert ex.outcome(obs1, a) is None  # not known until the next frame
    ex.observe(obs2)
    assert len(ex) == 1
    assert ex.outcome(render(s1).without_truth(), a) is obs2  # the layout again
    assert ex.outcome(obs2, a) is None  # another layout
    other = Action(a.label, "left", a.distance, a.start)
    assert ex.outcome(obs1, other) is None  # another push
    ex.reset()
    assert len(ex) == 0 and ex.outcome(obs1, a) is None


def test_reveal_expects_nothing_more_from_a_push_that_showed_a_hidden_body():
    s1 = hidden_row()
    obs1 = render(s1).without_truth()
    a = right_push(obs1, reveal=True)
    s2, r = push(s1, None, a.direction, a.distance, start=a.start)
    assert r.moved == (1,)
    obs2 = render(s2).without_truth()
    assert (obs2.segmentation == 2).sum() > 100 and not obs2.target_mask.any()

    def reveal_of_the_push(experience: bool) -> float:
        pol = Reveal(experience=experience)
        pol.reset(ExactPerception())
        for obs in (obs1, obs2, render(s1).without_truth()):  # back at the first layout
            views, actions = pol.feasible(obs)
            table, poses = pol.surviving(obs)
            ranked = pol.ranked(obs, table, poses, actions, views)
            if obs is obs1:
                pol.remember(a, views)
            elif obs is obs2:  # a push back to where box 1 stood (not a same_push of a)
                pol.remember(next(p for p in actions if p.direction == "left"), views)
        return next(r for _, r, _, p in ranked if same_push(p, a))

    # the empty-shelf guess expects many poses behind box 1 to show; the frame the push gave
    # shows box 2 in front of them (what it leaves is the few poses the grid cannot rule out
    # although most of their pixels are in view)
    guessed, known = reveal_of_the_push(False), reveal_of_the_push(True)
    assert guessed > 0.3 and known < 0.1


def test_break_loops_drops_a_push_repeated_with_the_same_poses_from_the_same_layout():
    s1 = hidden_row()
    obs1 = render(s1).without_truth()
    pol = Reveal(break_loops=True)
    pol.reset(ExactPerception())
    views, actions = pol.feasible(obs1)
    pol.surviving(obs1)
    assert pol.unlooped(obs1, actions) == actions  # nothing made yet
    a = right_push(obs1, reveal=True)
    pol.remember(a, views)
    # back at the same layout with the same poses: every push moving box 1 (with the same
    # bodies) to the right is dropped, the rest kept
    again = render(s1).without_truth()
    pol.feasible(again)
    pol.surviving(again)
    left = pol.unlooped(again, actions)
    assert left and len(left) < len(actions)
    assert all(not (p.direction == a.direction and {p.label, *p.group} == {a.label, *a.group})
               for p in left)
    assert [p for p in actions if p not in left] and all(
        p.direction == a.direction for p in actions if p not in left)
    # a pose ruled out since: a new state, nothing dropped
    pol._alive[np.flatnonzero(pol._alive)[0]] = False
    assert pol.unlooped(again, actions) == actions
    # every push a repeat: all kept (a push is still made)
    pol.reset(ExactPerception())
    pol.feasible(obs1)
    pol.surviving(obs1)
    only = [p for p in actions if p.direction == a.direction and p.label == a.label
            and not p.group]
    pol.unlooped(obs1, only)
    pol.remember(only[0], views)
    pol.surviving(obs1)
    assert pol.unlooped(obs1, only) == only
    # another layout (box 1 pushed away): nothing dropped
    s2, _ = push(s1, None, a.direction, a.distance, start=a.start)
    obs2 = render(s2).without_truth()
    pol.reset(ExactPerception())
    pol.feasible(obs1)
    pol.surviving(obs1)
    pol.unlooped(obs1, actions)
    pol.remember(a, views)
    alive = pol._alive.copy()
    views2, actions2 = pol.feasible(obs2)
    pol._alive = alive  # the same poses, another layout
    assert pol.unlooped(obs2, actions2) == actions2
    # without the option nothing is ever dropped
    off = Reveal()
    off.reset(ExactPerception())
    off.feasible(obs1)
    off.surviving(obs1)
    off.remember(a, views)
    off.surviving(obs1)
    assert off.unlooped(obs1, actions) == actions


def test_fruitless_bars_the_body_of_a_push_that_ruled_out_no_pose():
    obs = render(hidden_row()).without_truth()
    pol = Reveal(fruitless="label")
    pol.reset(ExactPerception())
    views, actions = pol.feasible(obs)
    pol.surviving(obs)
    assert pol.fruitful(actions) == actions  # no push made yet
    a = right_push(obs, reveal=True)
    pol.remember(a, views)
    pol.feasible(obs)
    pol.surviving(obs)  # the same poses: the push ruled out none
    left = pol.fruitful(actions)
    assert left and all(p.label != a.label for p in left)
    assert all(p in left for p in actions if p.label != a.label)
    # kept between calls (laxray plan), and given up once a push rules out a pose
    meta, arrays = pol.episode_state()
    again = Reveal(fruitless="label")
    again.reset(ExactPerception())
    again.restore_episode(meta, arrays)
    assert again._barred == {a.label}
    pol.remember(left[0], views)
    pol.feasible(obs)
    pol.surviving(obs)
    pol._alive[np.flatnonzero(pol._alive)[0]] = False
    assert pol.fruitful(actions) == actions
    # every push barred: all kept (a push is still made)
    pol.reset(ExactPerception())
    pol.feasible(obs)
    pol.surviving(obs)
    only = [p for p in actions if p.label == a.label]
    pol.fruitful(only)
    pol.remember(only[0], views)
    pol.surviving(obs)
    assert pol.fruitful(only) == only


def test_fruitless_after_waits_for_pushes_in_a_row_and_is_off_by_default():
    obs = render(hidden_row()).without_truth()
    for kw, barred_after in (({"fruitless": "label", "fruitless_after": 2}, 2), ({}, None)):
        pol = Reveal(**kw)
        pol.reset(ExactPerception())
        views, actions = pol.feasible(obs)
        a = right_push(obs, reveal=True)
        for k in range(1, 4):
            pol.surviving(obs)
            left = pol.fruitful(actions)
            if barred_after is not None and k > barred_after:
                assert all(p.label != a.label for p in left)
            else:
                assert left == actions
            pol.remember(a, views)
            pol.feasible(obs)
