"""Pushes planned with what the blade's plate sweeps along (``push_options(carry=True)``)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, push, render
from laxray.policy import predict
from laxray.policy.actions import Action
from laxray.policy.options import push_options


def front_and_deep(front_x: float = 0.06, front_width: float = 0.04):
    """Box 1 deep on the shelf, box 2 in front of it and to its right (in the plate's way when
    body 1 is pushed right), the target behind body 1."""
    return make_scene([box(1, -0.05, 0.32, sx=0.06, sy=0.06),
                       box(2, front_x, 0.12, sx=front_width, sy=0.04),
                       box(3, -0.05, 0.5, sx=0.07, sy=0.07, h=0.07)], 3)

def test_the_body_in_the_plates_way_is_planned_and_moves_so():
    scene = front_and_deep()
    obs = render(scene).without_truth()
    plain = [a for a in push_options(obs, fractions=(1.0,)) if a.label == 1
             and a.direction == "right"]
    carried = [a for a in push_options(obs, carry=True, fractions=(1.0,)) if a.label == 1
               and a.direction == "right"]
    assert plain and all(not a.carried and 2 not in a.group for a in plain)
    assert carried and all(a.carried == 1 and a.group[-1] == 2 for a in carried)
    a = max(carried, key=lambda a: a.distance)
    moves = dict(a.planned_moves)
    assert 0 < moves[2] < moves[1]  # met after the blade has travelled part of the way
    after, r = push(scene, None, a.direction, a.distance, start=a.start)
    assert set(r.moved) == {1, 2}
    for label in (1, 2):
        shift = after.body(label).center[0] - scene.body(label).center[0]
        assert shift == pytest.approx(moves[label], abs=0.01)
    # the prediction moves the carried body's pixels too
    pred = predict(obs, a)
    before = np.flatnonzero((obs.segmentation == 2).any(axis=0)).mean()
    assert np.flatnonzero((pred.segmentation == 2).any(axis=0)).mean() > before + 5

def test_a_carried_body_shortens_the_push_before_the_wall():
    # the front body wider than the pushed one: it reaches the wall's margin first, and the
    # push stops there
    scene = front_and_deep(front_x=0.15, front_width=0.1)
    obs = render(scene).without_truth()
    plain = max((a for a in push_options(obs, fractions=(1.0,), wall_margin=0.02)
                 if a.label == 1 and a.direction == "right"), key=lambda a: a.distance)
    carried = [a for a in push_options(obs, carry=True, fractions=(1.0,), wall_margin=0.02)
               if a.label == 1 and a.direction == "right"]
    assert carried
    a = max(carried, key=lambda a: a.distance)
    assert a.carried == 1 and a.distance < plain.distance - 0.01
    x_max = 0.15 + 0.05 + dict(a.planned_moves)[2]
    assert x_max == pytest.approx(scene.shelf.width / 2 - 0.02 - 0.005, abs=2e-3)
    after, r = push(scene, None, a.direction, a.distance, start=a.start)
    assert set(r.moved) == {1, 2} and r.stopped_by == "completed"

def test_carried_round_trips_through_dicts():
    a = Action(1, "right", 0.2, (0.0, 0.3), 0.005, (2,), (0.195, 0.1), 1)
    assert Action.from_dict(a.to_dict()) == a
    assert "carried" not in Action(1, "left", 0.1, (0.0, 0.3)).to_dict()

@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 8))
def test_carry_only_adds_bodies_and_never_lengthens(seed, n):
    """Every carried push is a plain one with bodies added at the end of its group, no longer,
    and every carried body's planned move is positive and at most the blade's travel."""
    obs = render(generate_scene(n, seed)).without_truth()
    plain = {(a.label, a.direction, a.start, a.group) for a in push_options(obs)}
    for a in push_options(obs, carry=True):
        row = a.group[:len(a.group) - a.carried]
        assert (a.label, a.direction, a.start, row) in plain
        for _, d in a.planned_moves[len(a.group) - a.carried + 1:]:
            assert 0 < abs(d) <= a.distance + 1e-9
