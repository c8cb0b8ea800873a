"""The planner's shortcuts: the target's visible fraction from moved bodies alone, pushes from a
known blade start, and packed arrays patched after a push, each equal to the full computation."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import Blade, generate_scene, push
from laxray.render import visible_fraction
from laxray.scene import PackedBodies
from laxray.sim.physics import default_start, direction_vector, push_from
from laxray.target_view import TargetView

push_st = st.tuples(st.integers(0, 20), st.sampled_from(["left", "right"]),
                    st.floats(0.0, 0.4))


def _pushes(scene, pushes):
    """Scenes after each push of ``pushes`` (occluders by position in the list), with the
    indices of the bodies moved since ``scene``."""
    out, moved = [], set()
    for k, direction, dist in pushes:
        occ = scene.occluders
        body = occ[k % len(occ)]
        scene, r = push(scene, body.id, direction, dist)
        moved |= {scene._index[m] for m in r.moved}
        out.append((scene, frozenset(moved)))
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([2, 4, 6, 8]), st.lists(push_st, max_size=5))
def test_target_view_is_the_rendered_fraction(seed, count, pushes):
    scene = generate_scene(count, seed)
    view = TargetView(scene)
    assert view.fraction(scene) == visible_fraction(scene)
    for new, moved in _pushes(scene, pushes):
        assert view.fraction(new, moved) == visible_fraction(new)
        # naming bodies that did not move changes nothing
        assert view.fraction(new, set(moved) | {0, 1}) == visible_fraction(new)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([4, 8]), st.integers(0, 20),
       st.sampled_from(["left", "right"]), st.floats(0.0, 0.5))
def test_push_from_is_push(seed, count, k, direction, dist):
    scene = generate_scene(count, seed)
    body = scene.occluders[k % len(scene.occluders)]
    blade = Blade()
    d = direction_vector(direction)
    start = default_start(scene, body.id, d, blade)
    a, ra = push(scene, body.id, direction, dist, blade=blade)
    b, rb = push_from(scene, (float(d[0]), float(d[1])), float(dist), blade, start)
    assert ra == rb
    assert [x.position for x in a.bodies] == [x.position for x in b.bodies]
    if not ra.refused:
        # a start known to take the blade gives the same push without testing it again
        c, rc = push_from(scene, (float(d[0]), float(d[1])), float(dist), blade, start,
                          placed=True)
        assert rc == ra


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([2, 5, 8]), st.lists(push_st, min_size=1,
                                                                    max_size=4))
def test_patched_packed_arrays_match_a_fresh_pack(seed, count, pushes):
    scene = generate_scene(count, seed)
    _ = scene.packed  # packed before the pushes: later scenes patch it
    for new, _moved in _pushes(scene, pushes):
        fresh = PackedBodies.from_bodies(new.bodies)
        for name in ("ids", "verts", "nverts", "radii", "heights", "colors"):
            np.testing.assert_array_equal(getattr(new.packed, name), getattr(fresh, name))
