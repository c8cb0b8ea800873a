"""Worlds (sim/world.py) and the blade path of a push (motion.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render, visible_fraction
from laxray.motion import WAYPOINT_NAMES, blade_path
from laxray.search import search
from laxray.sim.physics import Blade, push
from laxray.sim.world import WORLDS, FossWorld, World, make_world


@given(x=st.floats(-0.25, 0.25), y=st.floats(0.0, 0.6), d=st.floats(0.0, 0.4),
       direction=st.sampled_from(["left", "right"]))
@settings(max_examples=50, deadline=None)
def test_the_path_enters_along_its_lane_and_pushes_along_x(x, y, d, direction):
    path = blade_path((x, y), direction, d, mid_height=0.025)
    pts = {w.name: w.point for w in path.waypoints}
    assert [w.name for w in path.waypoints] == list(WAYPOINT_NAMES)
    assert pts["pre-insertion"][0] == x and pts["pre-insertion"][1] < 0  # in front of the shelf
    assert np.allclose(pts["insertion"], [x, y, 0.025])
    step = pts["push"] - pts["insertion"]
    assert step[1] == step[2] == 0 and np.sign(step[0]) in (0.0, path.sign)
    assert abs(abs(step[0]) - d) < 1e-12
    assert np.array_equal(pts["retract"], pts["insertion"])
    assert np.array_equal(pts["back-out"], pts["pre-insertion"])


@pytest.mark.parametrize(("direction", "distance"), [("up", 0.1), ("left", -0.1),
                                                     ("right", float("nan"))])
def test_a_bad_path_is_refused(direction, distance):
    with pytest.raises(ValueError, match="direction|distance"):
        blade_path((0.0, 0.1), direction, distance, mid_height=0.025)


def test_foss_world_executes_the_first_order_push():
    scene = generate_scene(6, 4)
    w = FossWorld()
    w.reset(scene)
    assert w.truth().visible_fraction == visible_fraction(scene)
    assert np.array_equal(w.observe().depth, render(scene).depth)
    body = scene.occluders[0]
    x1 = body.shape.vertices[:, 0].max()
    start = (x1 + 0.006, body.position[1])
    expected, r = push(scene, None, "left", 0.08, blade=Blade(), start=start)
    out = w.execute(blade_path(start, "left", 0.08, mid_height=0.025))
    assert (out.distance, out.moved, out.stopped_by) == (r.distance, r.moved, r.stopped_by)
    assert [b.position for b in w.truth().scene.bodies] == [b.position for b in expected.bodies]
    for k in out.moved:
        assert out.drift[k] == 0.0 and out.turn[k] == 0.0
        (a, _), (b, _) = scene.body(k).position, expected.body(k).position
        assert out.shift[k] == pytest.approx(abs(a - b))
    assert out.to_dict()["moved"] == list(r.moved)


def test_make_world_names_the_known_worlds():
    assert isinstance(make_world("foss"), FossWorld)
    with pytest.raises(ValueError, match="unknown world 'bogus' .*foss, mujoco"):
        make_world("bogus")
    w = FossWorld()
    assert make_world(w) is w
    with pytest.raises(ValueError, match="options"):
        make_world(w, friction=0.3)
    assert WORLDS == ("foss", "mujoco")


def test_a_world_needs_a_scene_first():
    with pytest.raises(RuntimeError, match="reset"):
        FossWorld().observe()


def test_search_runs_in_the_world_it_is_given():
    scene = generate_scene(4, 9)

    class Counting(FossWorld):
        pushes = 0

        def execute(self, path):
            Counting.pushes += 1
            return super().execute(path)

    by_name = search(scene, "dar", world="foss")
    given_world = search(scene, "dar", world=Counting())
    assert isinstance(Counting(), World)
    assert Counting.pushes == given_world.steps == by_name.steps
    assert [r.visible_fraction for r in given_world.records] == \
        [r.visible_fraction for r in by_name.records]
    assert all(r.physics == {} for r in by_name.records)
    assert "world" not in by_name.meta
