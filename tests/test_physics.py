"""First-order pushes: exact contact, chains, walls, the target, the blade; invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import box, cyl, make_scene, prism
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from laxray import Blade, generate_scene, push
from laxray.sim.physics import blade_blocker, default_start, overlaps


def test_single_box_to_wall():
    s = make_scene([box(1, 0.0, 0.3), box(2, 0.0, 0.5, h=0.07)], target_id=2)
    new, r = push(s, 1, "right", 1.0)
    assert r.stopped_by == "wall" and r.detail == "right wall"
    assert new.body(1).center[0] == pytest.approx(0.3 - 0.025)
    assert r.distance == pytest.approx(0.3 - 0.025)
    assert r.moved == (1,)
    assert new.body(2).center == s.body(2).center


def test_partial_push_is_exact():
    s = make_scene([box(1, 0.0, 0.3), box(2, 0.0, 0.5, h=0.07)], target_id=2)
    new, r = push(s, 1, "left", 0.123)
    assert r.stopped_by == "completed"
    assert new.body(1).center == pytest.approx((-0.123, 0.3))


def test_chain_carries_bodies_along():
    s = make_scene([box(1, -0.2, 0.3), cyl(2, 0.0, 0.31, r=0.03), box(3, 0.15, 0.28),
                    box(4, 0.0, 0.5, h=0.07)], target_id=4)
    new, r = push(s, 1, "right", 1.0)
    assert set(r.moved) == {1, 2, 3}
    assert r.stopped_by == "wall"
    # the last box ends against the right wall, the others in contact with each other
    assert new.body(3).shape.bounds[2] == pytest.approx(0.3, abs=1e-7)
    assert new.body(2).shape.gap(new.body(3).shape) == pytest.approx(0.0, abs=1e-6)
    assert new.body(1).shape.gap(new.body(2).shape) == pytest.approx(0.0, abs=1e-6)
    assert overlaps(new) == []


def test_target_stops_the_push_like_a_wall():
    s = make_scene([box(1, -0.2, 0.3), box(2, 0.0, 0.3, h=0.07)], target_id=2)
    new, r = push(s, 1, "right", 0.5)
    assert r.stopped_by == "target"
    assert new.body(2).center == s.body(2).center
    assert new.body(1).shape.gap(new.body(2).shape) == pytest.approx(0.0, abs=1e-6)


def test_bodies_side_by_side_do_not_drag_each_other():
    # body 2 sits just beyond body 1's depth range: a lateral push slides past it
    s = make_scene([box(1, -0.2, 0.3), box(2, 0.0, 0.3501 + 0.025), box(3, 0.0, 0.1, h=0.07)],
                   target_id=3)
    new, r = push(s, 1, "right", 0.4)
    assert r.moved == (1,)


@given(st.booleans(), st.floats(0.0, 0.02), st.floats(-0.01, 0.01), st.floats(0.0, 1.5))
def test_a_body_pushed_away_leaves_the_one_it_touches(cylinder, dx, dy, yaw):
    # body 1 pushes body 2 left, leaving the two touching; pushed back right, with the blade
    # in front of body 2, body 1 must leave body 2 where it stands (it once carried it along
    # about two times in five: the touch a push leaves counted as a collision either way)
    b1 = cyl(1, 0.0, 0.2, r=0.03) if cylinder else box(1, 0.0, 0.2)
    s = make_scene([b1, box(2, -0.08 - dx, 0.25 + dy, yaw=yaw), box(3, 0.2, 0.5, h=0.07)],
                   target_id=3)
    s1, r1 = push(s, 1, "left", 0.1, start=(0.04 if cylinder else 0.03, 0.2))
    assume(set(r1.moved) == {1, 2})
    start = (s1.body(1).center[0] - (0.035 if cylinder else 0.03),
             min(0.2, s1.body(2).shape.bounds[1] - 0.002))
    s2, r2 = push(s1, 1, "right", 0.1, start=start)
    assume(not r2.refused)
    assert r2.moved == (1,)
    assert s2.body(2).center == s1.body(2).center


def test_blade_path_blocked_refuses_push():
    # a body right in front of the pushed one's left side blocks the blade's way in
    s = make_scene([box(1, 0.0, 0.4), box(2, -0.03, 0.2, sx=0.06, sy=0.06),
                    box(3, 0.2, 0.5, h=0.07)], target_id=3)
    assert blade_blocker(s, default_start(s, 1, np.array([1.0, 0.0]))) is not None
    new, r = push(s, 1, "right", 0.1)
    assert r.refused and "body 2" in r.detail
    assert new is s


def test_blade_carries_bodies_in_front():
    # the blade is a plate from the front to the tip: it sweeps what stands in front of the body
    s = make_scene([box(1, 0.0, 0.4), box(2, 0.05, 0.2, sx=0.04, sy=0.04),
                    box(3, -0.2, 0.5, h=0.07)], target_id=3)
    new, r = push(s, 1, "right", 0.1)
    assert set(r.moved) == {1, 2}


def test_prism_and_2d_push():
    tri = [(-0.05, 0.25), (0.05, 0.25), (0.0, 0.33)]
    s = make_scene([prism(1, tri), box(2, 0.2, 0.5, h=0.07)], target_id=2)
    new, r = push(s, 1, (0.0, 1.0), 0.1)  # push deeper into the shelf
    assert r.stopped_by == "completed"
    np.testing.assert_allclose(np.array(new.body(1).footprint) - np.array(tri), [[0, 0.1]] * 3,
                               atol=1e-9)
    # pulling toward the front would need the blade to pass through the body
    _, r2 = push(s, 1, (0.0, -1.0), 0.1)
    assert r2.refused


def test_low_blade_passes_under_nothing_but_high_bodies():
    # a body lower than the blade's lower edge does not interact with the blade
    s = make_scene([box(1, 0.0, 0.4), box(2, -0.03, 0.2, sx=0.06, sy=0.06, h=0.005),
                    box(3, 0.2, 0.5, h=0.07)], target_id=3)
    _, r = push(s, 1, "right", 0.1, blade=Blade(z=0.01))
    assert not r.refused


def test_bad_push_arguments():
    s = make_scene([box(1, 0.0, 0.4), box(2, 0.2, 0.5, h=0.07)], target_id=2)
    with pytest.raises(ValueError, match="target"):
        push(s, 2, "left", 0.1)
    with pytest.raises(ValueError, match="no body"):
        push(s, 9, "left", 0.1)
    with pytest.raises(ValueError, match="non-negative"):
        push(s, 1, "left", -0.1)
    with pytest.raises(ValueError, match="direction"):
        push(s, 1, "up", 0.1)
    with pytest.raises(ValueError, match="non-zero"):
        push(s, 1, (0.0, 0.0), 0.1)


# ---------------------------------------------------------------------------------------------
# properties over generated scenes and random push sequences

push_st = st.tuples(st.integers(1, 8), st.sampled_from(["left", "right"]),
                    st.floats(0.0, 0.4))


def check_invariants(before, after, result):
    assert overlaps(after, tol=1e-6) == []
    after.validate()  # inside the shelf, no overlaps
    assert after.target.to_dict() == before.target.to_dict()
    if result.refused or result.distance == 0:
        assert [b.to_dict() for b in after.bodies] == [b.to_dict() for b in before.bodies]
    assert result.distance <= result.requested + 1e-12
    for b0, b1 in zip(before.bodies, after.bodies, strict=True):
        moved = b0.to_dict() != b1.to_dict()
        assert moved == (b0.id in result.moved)
        if b0.id in result.moved:
            d0, d1 = np.array(b0.position), np.array(b1.position)
            # each body moves along the push direction, never further than the blade
            step = d1 - d0
            assert np.linalg.norm(step) <= result.distance + 1e-9
            assert abs(step[0] * result.direction[1] - step[1] * result.direction[0]) < 1e-9


@given(st.integers(0, 10_000), st.sampled_from([2, 4, 6, 8]), st.lists(push_st, max_size=6))
def test_push_sequences_keep_invariants(seed, n, pushes):
    scene = generate_scene(n, seed)
    for body, direction, dist in pushes:
        if body > n:
            continue
        new, r = push(scene, body, direction, dist)
        check_invariants(scene, new, r)
        scene = new


@given(st.integers(0, 10_000), st.integers(1, 6), st.floats(0, 2 * math.pi),
       st.floats(0.0, 0.3))
def test_2d_pushes_keep_invariants(seed, body, angle, dist):
    scene = generate_scene(6, seed)
    d = (math.cos(angle), math.sin(angle))
    new, r = push(scene, body, d, dist)
    check_invariants(scene, new, r)


@given(st.integers(0, 10_000), st.integers(1, 4), st.sampled_from(["left", "right"]))
def test_zero_push_changes_nothing(seed, body, direction):
    scene = generate_scene(4, seed)
    new, r = push(scene, body, direction, 0.0)
    assert new is scene and r.distance == 0 and r.moved == ()


@given(st.integers(0, 10_000), st.integers(1, 4), st.sampled_from(["left", "right"]),
       st.floats(0.01, 0.3))
def test_push_is_deterministic(seed, body, direction, dist):
    scene = generate_scene(4, seed)
    a, ra = push(scene, body, direction, dist)
    b, rb = push(scene, body, direction, dist)
    assert [x.to_dict() for x in a.bodies] == [x.to_dict() for x in b.bodies]
    assert ra == rb


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 8), st.lists(
    st.tuples(st.integers(0, 7), st.sampled_from(["left", "right"]), st.floats(0.0, 0.4)),
    min_size=1, max_size=4))
def test_planner_layout_key_follows_the_moved_bodies(seed, n, pushes):
    # the planner keys a push's result by updating only the moved bodies' places: the same key
    # as computed afresh
    from laxray.sim.planner import _key, _moved_key

    s = generate_scene(n, seed=seed)
    key = _key(s)
    for k, direction, dist in pushes:
        body = s.occluders[k % len(s.occluders)].id
        new, r = push(s, body, direction, dist)
        key = _moved_key(key, s._index, new, r.moved)
        assert key == _key(new)
        s = new


def _plan_every_push(scene, success=0.9, max_depth=2, short=0.1):
    """The planner's search with no push skipped and every key computed afresh."""
    from laxray.render import visible_fraction
    from laxray.sim.planner import _key

    frontier, seen = [(scene, [])], {_key(scene)}
    for _ in range(max_depth):
        nxt = []
        for state, path in frontier:
            for body in state.occluders:
                for direction in ("left", "right"):
                    for dist in (1.0, short):
                        new, r = push(state, body.id, direction, dist)
                        if r.refused or not r.moved or _key(new) in seen:
                            continue
                        seen.add(_key(new))
                        if visible_fraction(new) >= success:
                            return path + [(body.id, direction, dist)]
                        nxt.append((new, path + [(body.id, direction, dist)]))
        frontier = nxt
    return None


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([4, 6, 8]))
def test_planner_finds_what_trying_every_push_finds(seed, n):
    from laxray.sim.planner import plan

    s = generate_scene(n, seed=seed)
    got = plan(s, max_depth=2)
    assert (None if got is None else [(p.body, p.direction, p.distance) for p in got]) == \
        _plan_every_push(s)
