"""Scene generation: the paper's distributions, hidden targets, determinism."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

from laxray import Camera, GenerationError, generate_scene, render, visible_fraction
from laxray.sim.generate import (
    CUBOID_HEIGHT,
    CUBOID_SIDE,
    CYLINDER_HEIGHT,
    CYLINDER_RADIUS,
    target_size_from_aspect,
)
from laxray.sim.physics import Blade, overlaps


@given(st.integers(0, 100_000), st.sampled_from([0, 1, 2, 4, 6, 8]))
def test_generated_scene_meets_the_constraints(seed, n):
    s = generate_scene(n, seed, max_visible=0.0 if n else 1.0)
    assert len(s.bodies) == n + 1
    assert s.target.kind == "box" and s.target.size == (0.07, 0.07) and s.target.height == 0.07
    assert s.target.color == (40, 190, 60)
    assert overlaps(s, tol=0.0) == []
    hw = s.shelf.width / 2
    t = Blade().thickness
    for b in s.bodies:
        x0, y0, x1, y1 = b.shape.bounds
        assert x0 >= -hw + t - 1e-12 and x1 <= hw - t + 1e-12
        assert y0 >= t - 1e-12 and y1 <= s.shelf.depth - t + 1e-12
        if b.id == s.target_id:
            continue
        if b.kind == "box":
            assert b.size[0] == b.size[1]
            assert CUBOID_SIDE[0] <= b.size[0] <= CUBOID_SIDE[1]
            assert b.height == CUBOID_HEIGHT
        else:
            assert b.kind == "cylinder"
            assert CYLINDER_RADIUS[0] <= b.radius <= CYLINDER_RADIUS[1]
            assert CYLINDER_HEIGHT[0] <= b.height <= CYLINDER_HEIGHT[1]
    if n > 0:
        assert visible_fraction(s) == 0.0
        obs = render(s)
        assert not obs.target_mask.any() and obs.amodal_mask.any()


def test_same_seed_same_scene_across_processes():
    here = [json.dumps(generate_scene(n, 42, camera_jitter=True).to_dict()) for n in (2, 8)]
    code = ("import json, laxray; print(json.dumps([json.dumps(laxray.generate_scene(n, 42, "
            "camera_jitter=True).to_dict()) for n in (2, 8)]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert json.loads(out) == here
    assert generate_scene(4, 1).to_dict() != generate_scene(4, 2).to_dict()


def test_max_visible_allows_partly_visible_targets():
    fracs = [visible_fraction(generate_scene(2, s, max_visible=0.5)) for s in range(20)]
    assert all(f <= 0.5 for f in fracs)
    assert any(f > 0 for f in fracs)


def test_jitter_moves_the_camera_but_keeps_the_floor_in_view():
    a = generate_scene(4, 3)
    b = generate_scene(4, 3, camera_jitter=True)
    assert a.camera != b.camera
    for seed in range(10):
        cam = generate_scene(2, seed, camera_jitter=True).camera
        hw = 0.3
        assert cam.sees([[-hw, 0, 0], [hw, 0, 0], [-hw, 0.6, 0], [hw, 0.6, 0]])
    assert Camera.default().sees([[-0.3, 0, 0], [0.3, 0, 0], [-0.3, 0.6, 0], [0.3, 0.6, 0]],
                                 margin=2.0)


def test_target_aspect_sizes():
    for aspect, ratio in (("1:2", 0.5), ("1:1", 1.0), ("2:1", 2.0), ("3:1", 3.0), ("4:1", 4.0)):
        sx, sy, h = target_size_from_aspect(aspect)
        assert sx / h == pytest.approx(ratio)
        assert sx * sy * h == pytest.approx(0.07**3)
    s = generate_scene(4, 0, target_aspect="2:1")
    assert s.target.size[0] / s.target.height == pytest.approx(2.0)
    with pytest.raises(ValueError, match="W:H"):
        target_size_from_aspect("wide")


def test_bad_arguments_and_impossible_requests():
    with pytest.raises(ValueError, match="between 0 and 30"):
        generate_scene(31, 0)
    with pytest.raises(ValueError, match="without occluders"):
        generate_scene(0, 0)
    with pytest.raises(ValueError, match="integer"):
        generate_scene(2.5, 0)
    with pytest.raises(GenerationError):
        generate_scene(1, 0, max_layouts=3, cylinder_fraction=0.0)
    with pytest.raises(GenerationError, match="does not fit"):
        generate_scene(1, 0, target_size=(1.0, 1.0, 0.1))


def test_yaw_is_in_range():
    s = generate_scene(8, 5)
    for b in s.bodies:
        if b.kind == "box":
            assert 0 <= b.yaw <= math.pi
