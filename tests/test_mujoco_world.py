"""The MuJoCo world: pushes with contact physics, the force limit, and MuJoCo's render vs FOSS's.

Skipped where MuJoCo or an OpenGL context for its renderer is missing (except the checks of that
error itself, which run in a subprocess).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import box, cyl, make_scene, prism

from laxray import Body, Camera, Scene, Shelf
from laxray.motion import blade_path
from laxray.policy.actions import candidates
from laxray.render import render, target_size, visible_fraction
from laxray.scene import TARGET_COLOR
from laxray.sim.generate import HELD_OUT_OCCLUDERS, generate_scene
from laxray.sim.world import FossWorld, make_world

MID = 0.025  # the blade's mid-height (FOSS's blade: 0.01 to 0.04 m)
T2 = 0.005   # half the blade's thickness

try:
    from laxray.sim.mujoco import MujocoWorld

    _WORLD = MujocoWorld()
    _WHY = ""
except Exception as exc:  # MujocoUnavailable, or anything else that stops the world
    _WORLD, _WHY = None, str(exc)

needs_mujoco = pytest.mark.skipif(_WORLD is None, reason=f"MuJoCo world unavailable: {_WHY}")


@pytest.fixture
def world() -> MujocoWorld:
    return _WORLD


def target(i: int, x: float, y: float) -> Body:
    return Body(i, "box", 0.07, center=(x, y), size=(0.07, 0.07), color=TARGET_COLOR)


def agreement(a, b) -> tuple[float, float, float]:
    """Share of pixels labelled alike, share of those (with depth in both) within 1 mm, and
    the largest depth gap among them, metres."""
    same = a.segmentation == b.segmentation
    both = same & np.isfinite(a.depth) & np.isfinite(b.depth)
    gap = np.abs(a.depth.astype(float) - b.depth.astype(float))[both]
    return float(same.mean()), float(np.mean(gap <= 1e-3)), float(gap.max())


# -- pushes --------------------------------------------------------------------------------------


@needs_mujoco
def test_lone_box_pushed_flat_on_its_face_moves_the_push_distance(world):
    scene = make_scene([box(1, 0.0, 0.3, 0.06, 0.06), target(2, 0.2, 0.5)], 2)
    world.reset(scene)
    out = world.execute(blade_path((-0.03 - T2, 0.3), "right", 0.1, mid_height=MID))
    assert out.stopped_by == "completed"
    assert out.moved == (1,)
    assert abs(out.shift[1] - 0.1) < 5e-3
    assert abs(out.distance - 0.1) < 2e-3
    assert abs(math.degrees(out.turn[1])) < 2.0
    assert abs(out.drift[1]) < 5e-3
    assert out.toppled == () and out.target_shift < 1e-4
    moved = world.truth().scene.body(1)
    assert abs(moved.center[0] - 0.1) < 5e-3 and abs(moved.center[1] - 0.3) < 5e-3


@needs_mujoco
@pytest.mark.parametrize("speed", [0.15, 0.3])
def test_a_pushed_body_stops_with_the_blade(speed):
    world = MujocoWorld(speed=speed)
    scene = make_scene([box(1, -0.1, 0.3, 0.05, 0.05), target(2, 0.2, 0.5)], 2)
    world.reset(scene)
    start = -0.1 - 0.025 - T2
    out = world.execute(blade_path((start, 0.3), "right", 0.15, mid_height=MID))
    assert out.stopped_by == "completed"
    blade_face = start + out.distance + T2
    trailing_face = world.truth().scene.body(1).center[0] - 0.025
    # the box has not slid on past where the blade left it (a few mm at most)
    assert -1e-3 < trailing_face - blade_face < 3e-3
    world.close()


@needs_mujoco
def test_the_force_limit_ends_a_push_into_the_wall_without_blowing_up(world):
    scene = make_scene([box(1, 0.2, 0.3, 0.06, 0.06), target(2, -0.2, 0.5)], 2)
    world.reset(scene)
    out = world.execute(blade_path((0.2 - 0.03 - T2, 0.3), "right", 0.2, mid_height=MID))
    assert out.stopped_by == "force"
    assert "force limit" in out.detail
    assert out.distance < 0.2
    after = world.truth().scene.body(1)
    assert np.all(np.isfinite(after.center))
    # the box reached the wall and is not through it (less than 1 mm of contact softness)
    assert 0.3 - 3e-3 < after.center[0] + 0.03 < 0.3 + 1e-3
    assert abs(math.degrees(out.turn[1])) < 5.0
    d = world._data
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


@needs_mujoco
def test_the_blade_itself_stops_at_the_wall(world):
    scene = make_scene([box(1, 0.0, 0.3), target(2, -0.2, 0.5)], 2)
    world.reset(scene)
    out = world.execute(blade_path((0.29, 0.3), "right", 0.05, mid_height=MID))
    assert out.stopped_by == "force" and out.moved == ()
    assert abs(out.distance - 0.005) < 1e-3  # its face reached the wall at x = 0.3
    out = world.execute(blade_path((0.0, 0.65), "right", 0.05, mid_height=MID))
    assert out.refused and "shelf" in out.detail  # a start behind the back wall


@needs_mujoco
def test_a_chain_of_boxes_moves_together(world):
    scene = make_scene([box(1, -0.1, 0.3), box(2, -0.045, 0.3), target(3, 0.2, 0.5)], 3)
    world.reset(scene)
    out = world.execute(blade_path((-0.125 - T2, 0.3), "right", 0.08, mid_height=MID))
    assert out.stopped_by == "completed"
    assert set(out.moved) == {1, 2}
    assert abs(out.shift[1] - 0.08) < 5e-3
    assert 0.07 < out.shift[2] < 0.09


@needs_mujoco
def test_a_lane_into_the_shelf_is_refused_and_nothing_moves(world):
    scene = make_scene([box(1, 0.0, 0.3), target(2, 0.2, 0.5)], 2)
    world.reset(scene)
    before = world.truth()
    out = world.execute(blade_path((0.31, 0.3), "left", 0.05, mid_height=MID))
    assert out.refused and out.moved == () and out.distance == 0.0
    assert "shelf" in out.detail
    after = world.truth()
    assert after.scene.body(1).center == before.scene.body(1).center


@needs_mujoco
def test_a_blade_too_low_is_refused(world):
    scene = make_scene([box(1, 0.0, 0.3), target(2, 0.2, 0.5)], 2)
    world.reset(scene)
    out = world.execute(blade_path((-0.06, 0.3), "right", 0.05, mid_height=0.01))
    assert out.refused and "mid-height" in out.detail


@needs_mujoco
def test_a_body_in_the_lane_is_met_on_the_way_in_and_reported(world):
    # the lane to the start runs through box 1's front half
    scene = make_scene([box(1, 0.0, 0.2, 0.06, 0.06), target(2, 0.2, 0.5)], 2)
    world.reset(scene)
    out = world.execute(blade_path((0.0, 0.3), "right", 0.05, mid_height=MID))
    assert "body 1" in out.detail and "way in" in out.detail
    assert np.all(np.isfinite(world._data.qpos))


@needs_mujoco
def test_a_tall_body_pushed_near_its_top_topples():
    world = MujocoWorld(friction=0.8)
    scene = make_scene([box(1, 0.0, 0.3, 0.03, 0.03, h=0.25), target(2, -0.2, 0.5)], 2)
    world.reset(scene)
    out = world.execute(blade_path((-0.02, 0.3), "right", 0.08, mid_height=0.22))
    assert out.toppled == (1,) and 1 in out.moved
    world.close()


@needs_mujoco
def test_normal_pushes_topple_nothing_and_rarely_touch_the_target(world):
    foss = FossWorld()
    pushes = toppled = disturbed = 0
    for seed in (0, 1, 2):
        scene = generate_scene(6, seed=seed)
        foss.reset(scene)
        for a in candidates(foss.observe()):
            path = blade_path(a.start, a.direction, a.distance, mid_height=MID)
            foss.reset(scene)
            if foss.execute(path).stopped_by != "completed":
                continue  # FOSS says the push meets a wall or the target
            world.reset(scene, seed=seed)
            out = world.execute(path)
            pushes += 1
            toppled += bool(out.toppled)
            disturbed += out.target_shift > 5e-3
    assert pushes >= 10
    assert toppled == 0
    assert disturbed <= 0.1 * pushes


# -- determinism and parameters ------------------------------------------------------------------


@needs_mujoco
def test_seeded_episodes_repeat_exactly():
    scene = generate_scene(6, seed=3, occluders=HELD_OUT_OCCLUDERS)
    foss = FossWorld()
    foss.reset(scene)
    actions = candidates(foss.observe())[:3]
    assert actions

    def episode(w: MujocoWorld, seed: int, look: bool = False):
        w.reset(scene, seed=seed)
        outs = []
        for a in actions:
            if look:  # rendering between pushes must not change what the pushes do
                w.observe()
                w.truth()
            outs.append(w.execute(blade_path(a.start, a.direction, a.distance, mid_height=MID)))
        t = w.truth()
        return ([o.to_dict() for o in outs], t.visible_fraction,
                [b.to_dict() for b in t.scene.bodies], w.describe()["friction"])

    a, b = MujocoWorld(friction_range=(0.2, 0.4)), MujocoWorld(friction_range=(0.2, 0.4))
    first, again, other = episode(a, 7), episode(b, 7, look=True), episode(a, 8)
    assert first == again
    assert any(o["moved"] for o in first[0])
    assert 0.2 <= first[3] <= 0.4
    assert other[3] != first[3]
    a.close()
    b.close()


@needs_mujoco
def test_describe_names_every_physics_parameter():
    w = MujocoWorld(friction_range=(0.25, 0.3), force_limit=30.0)
    w.reset(make_scene([box(1, 0.0, 0.3), target(2, 0.2, 0.5)], 2), seed=1)
    d = w.describe()
    assert d["name"] == "mujoco"
    assert 0.25 <= d["friction"] <= 0.3 and d["friction_range"] == [0.25, 0.3]
    assert d["force_limit"] == 30.0
    for key in ("blade_friction", "density", "speed", "accel", "timestep", "torsional_friction",
                "rolling_friction", "blade"):
        assert key in d
    w.close()


@needs_mujoco
def test_make_world_builds_the_mujoco_world():
    w = make_world("mujoco", friction=0.2)
    assert isinstance(w, MujocoWorld) and w.describe()["friction"] == 0.2


@pytest.mark.parametrize(("options", "match"), [
    ({"friction": -0.1}, "friction must not be negative"),
    ({"friction_range": (0.4, 0.2)}, "lo <= hi"),
    ({"friction_range": (-0.1, 0.2)}, "friction_range must not be negative"),
    ({"bogus": 1}, "unknown MuJoCo world option 'bogus'"),
    ({"timestep": 0.01}, "contact_time"),
    ({"force_limit": 0.0}, "force_limit must be positive"),
])
def test_bad_options_raise_value_error_naming_the_problem(options, match):
    from laxray.sim.mujoco.params import MujocoParams

    with pytest.raises(ValueError, match=match):
        MujocoParams.from_options(**options)
    if _WORLD is not None:
        with pytest.raises(ValueError, match=match):
            MujocoWorld(**options)


def _run(code: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    src = os.path.join(os.path.dirname(__file__), os.pardir, "src")
    full = {**os.environ, **env, "PYTHONPATH": os.path.abspath(src)}
    full = {k: v for k, v in full.items() if v is not None}
    return subprocess.run([sys.executable, "-c", code], env=full, capture_output=True,
                          text=True, timeout=120)


def test_without_mujoco_the_error_names_the_fix():
    code = ("import sys; sys.modules['mujoco'] = None\n"
            "from laxray.sim.mujoco import MujocoWorld, MujocoUnavailable\n"
            "try:\n    MujocoWorld()\nexcept MujocoUnavailable as e:\n    print('ERR', e)\n")
    out = _run(code, {})
    assert "ERR" in out.stdout, out.stderr
    assert "pip install 'laxray[mujoco]'" in out.stdout
    assert "MUJOCO_GL=egl" in out.stdout and "MUJOCO_GL=osmesa" in out.stdout


def test_importing_sets_mujoco_gl_to_egl_unless_set():
    code = ("import os; os.environ.pop('MUJOCO_GL', None)\n"
            "import laxray.sim.mujoco\nprint(os.environ['MUJOCO_GL'])\n")
    assert _run(code, {}).stdout.strip() == "egl"
    code = "import os, laxray.sim.mujoco\nprint(os.environ['MUJOCO_GL'])\n"
    assert _run(code, {"MUJOCO_GL": "osmesa"}).stdout.strip() == "osmesa"


@needs_mujoco
def test_a_backend_that_cannot_render_raises_mujoco_unavailable():
    code = ("from laxray.sim.mujoco import MujocoWorld, MujocoUnavailable\n"
            "try:\n    MujocoWorld()\n    print('MADE')\n"
            "except MujocoUnavailable as e:\n    print('ERR', e)\n")
    out = _run(code, {"MUJOCO_GL": "nonsense"})
    assert "ERR" in out.stdout and "MUJOCO_GL" in out.stdout, out.stdout + out.stderr


# -- rendering -----------------------------------------------------------------------------------

_SCENES = [
    ("paper-0", dict(n_occluders=8, seed=0)),
    ("paper-1", dict(n_occluders=8, seed=1)),
    ("held-out-2", dict(n_occluders=8, seed=2, occluders=HELD_OUT_OCCLUDERS)),
    ("held-out-5", dict(n_occluders=6, seed=5, occluders=HELD_OUT_OCCLUDERS)),
    ("jittered-3", dict(n_occluders=8, seed=3, camera_jitter=True)),
]


@needs_mujoco
@pytest.mark.parametrize(("name", "kwargs"), _SCENES, ids=[n for n, _ in _SCENES])
def test_depth_and_segmentation_agree_with_foss(world, name, kwargs):
    scene = generate_scene(**kwargs)
    world.reset(scene)
    obs = world.observe()
    ref = render(world.truth().scene)  # the bodies as MuJoCo has them (at rest: as placed)
    labels, within, _ = agreement(obs, ref)
    assert labels >= 0.99
    assert within >= 0.999
    assert np.mean(obs.amodal_mask == ref.amodal_mask) >= 0.99
    assert abs(world.truth().visible_fraction - visible_fraction(scene)) < 0.02
    assert not np.isnan(obs.depth).any()


@needs_mujoco
def test_observation_has_foss_fields(world):
    scene = generate_scene(6, seed=4)
    world.reset(scene)
    obs = world.observe()
    ref = render(scene)
    assert obs.depth.dtype == np.float32 and obs.depth.shape == ref.depth.shape
    assert obs.rgb.dtype == np.uint8 and obs.rgb.shape == ref.rgb.shape
    assert obs.segmentation.dtype == np.int32
    assert obs.target_size == target_size(scene)
    assert np.array_equal(obs.target_mask, obs.segmentation == scene.target_id)
    assert not (obs.target_mask & ~obs.amodal_mask).any()
    assert set(np.unique(obs.segmentation)) <= {0, *(b.id for b in scene.bodies)}
    # the shelf's colours where the segmentation says shelf: not black, not a body colour
    assert obs.rgb[obs.segmentation == 0].mean() > 60


@needs_mujoco
@pytest.mark.parametrize(("width", "height", "dx", "dy"), [(256, 256, 7.3, -4.1),
                                                           (320, 240, -11.0, 5.5)])
def test_off_centre_principal_point_and_other_sizes(width, height, dx, dy):
    scene = generate_scene(8, seed=4)
    c = scene.camera
    f = c.fx * width / 256
    cam = Camera(width, height, f, f, (width - 1) / 2 + dx, (height - 1) / 2 + dy,
                 c.camera_to_world)
    scene = scene.with_camera(cam)
    w = MujocoWorld()
    w.reset(scene)
    labels, within, _ = agreement(w.observe(), render(scene))
    assert labels >= 0.99 and within >= 0.999
    w.close()


@needs_mujoco
def test_non_square_pixels_are_refused_with_a_clear_error():
    scene = generate_scene(3, seed=0)
    c = scene.camera
    cam = Camera(c.width, c.height, c.fx, c.fy * 1.1, c.cx, c.cy, c.camera_to_world)
    w = MujocoWorld()
    with pytest.raises(ValueError, match="square pixels"):
        w.reset(scene.with_camera(cam))


@needs_mujoco
def test_truth_after_pushes_matches_the_render_of_the_truth_scene(world):
    # turned boxes, a cylinder and a prism pushed about: the truth scene (planar pose and yaw)
    # rendered by FOSS must look like MuJoCo's frame
    bodies = [box(1, -0.15, 0.25, 0.05, 0.08, yaw=0.4), cyl(2, 0.0, 0.2),
              prism(3, [(0.12, 0.2), (0.2, 0.22), (0.15, 0.3)]), target(4, 0.0, 0.48)]
    scene = make_scene(bodies, 4)
    world.reset(scene)
    for start, direction, dist in [((-0.2, 0.25), "right", 0.06), ((0.22, 0.24), "left", 0.05),
                                   ((-0.04, 0.2), "right", 0.05)]:
        world.execute(blade_path(start, direction, dist, mid_height=MID))
    truth = world.truth()
    moved = [b.id for b in truth.scene.bodies
             if np.hypot(*np.subtract(b.position, scene.body(b.id).position)) > 5e-3]
    assert moved  # the pushes did something
    labels, within, _ = agreement(world.observe(), render(truth.scene))
    assert labels >= 0.99 and within >= 0.99
    assert abs(truth.visible_fraction - visible_fraction(truth.scene)) < 0.02


@needs_mujoco
def test_scene_with_bodies_on_a_wider_shelf(world):
    shelf = Shelf(0.8, 0.5, 0.4)
    cam = Camera.default(0.8, 0.5, 0.4)
    scene = Scene(shelf, cam, (box(1, -0.3, 0.2), target(2, 0.1, 0.3)), 2).validate()
    world.reset(scene)
    labels, within, _ = agreement(world.observe(), render(scene))
    assert labels >= 0.99 and within >= 0.999
    out = world.execute(blade_path((-0.325 - T2, 0.2), "right", 0.1, mid_height=MID))
    assert out.stopped_by == "completed" and abs(out.shift[1] - 0.1) < 5e-3


def test_params_defaults_are_the_documented_ones():
    from laxray.sim.mujoco.params import MujocoParams

    p = MujocoParams()
    assert (p.friction, p.blade_friction, p.density, p.force_limit) == (0.3, 0.25, 500.0, 40.0)
    assert p.to_dict()["friction_range"] is None
    assert MujocoParams(friction_range=(0.1, 0.2)).to_dict()["friction_range"] == [0.1, 0.2]


def test_package_exports():
    import laxray.sim.mujoco as pkg

    assert {"MujocoWorld", "MujocoParams", "MujocoUnavailable"} <= set(pkg.__all__)
    assert issubclass(pkg.MujocoUnavailable, RuntimeError)


@needs_mujoco
def test_two_worlds_render_their_own_scenes_when_interleaved():
    a, b = MujocoWorld(), MujocoWorld()
    sa, sb = generate_scene(8, seed=1), generate_scene(8, seed=2)
    a.reset(sa)
    b.reset(sb)
    first_a = a.observe()
    first_b = b.observe()
    for scene, obs in ((sa, first_a), (sb, first_b)):
        labels, within, _ = agreement(obs, render(scene))
        assert labels >= 0.99 and within >= 0.999
    a.close()
    b.close()
