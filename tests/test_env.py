"""The Gymnasium environments and the agents that play the paper's policies on them."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import box, make_scene
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import laxray
from laxray import generate_scene, render
from laxray.envs import (
    CONTINUOUS_ENV_ID,
    ENV_ID,
    ShelfSearchContinuousEnv,
    ShelfSearchEnv,
    observation_from_dict,
    observation_to_dict,
    slot_labels,
)
from laxray.envs.agents import Agent, agent, run_episode
from laxray.search import search
from laxray.sim import target_size_from_aspect
from laxray.viz.episode import frame_size


def positions(scene) -> list[tuple[float, float]]:
    return [b.position for b in scene.bodies]


def same(a, b) -> bool:
    """Deep equality of observations / infos (arrays compared exactly)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


@pytest.fixture
def wall_scene():
    """A target behind one wide box: pushing the box right reveals it."""
    return make_scene([box(1, -0.05, 0.12, sx=0.14, sy=0.04, h=0.12),
                       box(2, -0.05, 0.35, sx=0.05, sy=0.05, h=0.07)], target_id=2)


# ---------------------------------------------------------------------------------------------
# registration and the Gymnasium API


def test_import_registers_both_ids_without_importing_the_env_or_torch() -> None:
    code = ("import sys, gymnasium, laxray; "
            f"assert {ENV_ID!r} in gymnasium.registry; "
            f"assert {CONTINUOUS_ENV_ID!r} in gymnasium.registry; "
            "assert 'laxray.envs' not in sys.modules; assert 'torch' not in sys.modules; "
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "ok"


def test_lazy_attributes() -> None:
    assert laxray.ShelfSearchEnv is ShelfSearchEnv
    assert laxray.ShelfSearchContinuousEnv is ShelfSearchContinuousEnv
    assert laxray.agent is agent
    with pytest.raises(AttributeError):
        laxray.no_such_thing  # noqa: B018


@pytest.mark.parametrize("env_id", [ENV_ID, CONTINUOUS_ENV_ID])
def test_check_env_passes_without_warnings(env_id: str) -> None:
    env = gym.make(env_id, occluders=3, occupancy=True).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)  # the render check makes an rgb_array copy through the spec
    assert [str(w.message) for w in caught] == []


def test_reset_observation_is_in_the_space_and_hidden() -> None:
    env = gym.make(ENV_ID, occluders=6)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert set(obs) == {"depth", "rgb", "segmentation", "target_mask", "K", "camera_to_world",
                        "shelf", "target_size"}
    assert info["visible_fraction"] == 0.0 and info["step"] == 0 and info["push"] is None
    assert info["action_mask"].dtype == np.int8 and info["action_mask"].any()
    scene = env.unwrapped.scene
    assert len(scene.occluders) == 6
    # every visible occluder has a slot; its label is a body id in simulation
    views = slot_labels(observation_from_dict(obs))
    assert set(views[views > 0]) <= {b.id for b in scene.occluders}


@settings(max_examples=5)
@given(seed=st.integers(0, 10_000),
       actions=st.lists(st.integers(-2, 2 * 30 + 2), min_size=1, max_size=10))
def test_same_seed_and_actions_give_the_same_episode(seed: int, actions: list[int]) -> None:
    a, b = (ShelfSearchEnv(occluders=4, occupancy=True) for _ in range(2))
    first = [a.reset(seed=seed)]
    second = [b.reset(seed=seed)]
    for act in actions:
        first.append(a.step(act))
        second.append(b.step(act))
    assert same(first, second)
    assert positions(a.scene) == positions(b.scene)


def test_seeds_give_different_scenes_and_an_unseeded_reset_continues_the_stream() -> None:
    env = ShelfSearchEnv(occluders=4)
    env.reset(seed=1)
    s1 = positions(env.scene)
    env.reset()
    assert positions(env.scene) != s1
    env.reset(seed=2)
    assert positions(env.scene) != s1
    env.reset(seed=1)
    assert positions(env.scene) == s1


def test_env_pickles_and_goes_on_alike() -> None:
    env = gym.make(ENV_ID, occluders=4)
    obs, info = env.reset(seed=5)
    action = int(np.flatnonzero(info["action_mask"])[0])
    info = env.step(action)[-1]
    copy = pickle.loads(pickle.dumps(env))
    assert isinstance(copy.unwrapped, ShelfSearchEnv) and copy.unwrapped is not env.unwrapped
    nxt = int(np.flatnonzero(info["action_mask"])[-1])
    assert same(env.step(nxt), copy.step(nxt))
    assert same(env.reset(), copy.reset())  # the random stream was pickled too


# ---------------------------------------------------------------------------------------------
# actions, reward, termination


def test_discrete_push_reveals_and_terminates(wall_scene) -> None:
    env = ShelfSearchEnv(scene=wall_scene)
    obs, info = env.reset(seed=0)
    assert info["scene_seed"] is None and info["visible_fraction"] < 0.9
    slot = int(np.flatnonzero(info["slots"] == 1)[0])
    assert info["action_mask"][2 * slot + 1] == 1  # right
    obs, reward, terminated, truncated, info = env.step(2 * slot + 1)
    assert reward == -1.0 and terminated and not truncated
    assert info["visible_fraction"] >= 0.9 and not info["invalid"]
    p = info["push"]
    assert p["body"] == 1 and p["label"] == 1 and p["direction"] == "right"
    assert p["moved"] == [1] and p["stopped_by"] in ("completed", "wall")
    assert env.scene.body(1).position[0] > wall_scene.body(1).position[0] + 0.05
    # the episode is over: a further step is a flagged no-op, free
    obs2, reward, terminated, truncated, info = env.step(2 * slot)
    assert reward == 0.0 and terminated and info["invalid"]
    assert "over" in info["invalid_reason"]


@pytest.mark.parametrize("action", [-1, 60, 10**9, 2.0, "1", None, True, np.array([1, 2]),
                                    {"direction": 0}])
def test_invalid_discrete_action_is_a_flagged_no_op(action) -> None:
    env = ShelfSearchEnv(occluders=4)
    env.reset(seed=7)
    before = positions(env.scene)
    obs, reward, terminated, truncated, info = env.step(action)
    assert info["invalid"] and info["invalid_reason"] and info["push"] is None
    assert reward == -1.0 and not terminated and not truncated and info["step"] == 1
    assert positions(env.scene) == before


def test_masked_actions_are_no_ops_and_the_budget_truncates() -> None:
    env = ShelfSearchEnv(occluders=4, max_pushes=10)
    obs, info = env.reset(seed=11)
    masked = int(np.flatnonzero(info["action_mask"] == 0)[0])
    before = positions(env.scene)
    for k in range(1, 11):
        obs, reward, terminated, truncated, info = env.step(masked)
        assert info["invalid"] and reward == -1.0 and not terminated
        assert truncated == (k == 10)
        masked = int(np.flatnonzero(info["action_mask"] == 0)[0])
    assert positions(env.scene) == before
    with pytest.raises(gym.error.ResetNeeded):
        ShelfSearchEnv().step(0)


@pytest.mark.parametrize("action", [
    {"direction": 2, "start": [0.0, 0.1], "distance": [0.1]},
    {"direction": 0, "start": [0.5, 0.1], "distance": [0.1]},
    {"direction": 0, "start": [0.0, -0.1], "distance": [0.1]},
    {"direction": 0, "start": [0.0, 0.1], "distance": [float("nan")]},
    {"direction": 0, "start": [0.0, 0.1], "distance": [-0.1]},
    {"direction": 0, "start": [0.0], "distance": [0.1]},
    {"direction": 0, "start": ["a", "b"], "distance": [0.1]},
    {"direction": 0, "start": [0.0, 0.1]},
    3,
])
def test_invalid_continuous_action_is_a_flagged_no_op(action) -> None:
    env = ShelfSearchContinuousEnv(occluders=4)
    env.reset(seed=7)
    before = positions(env.scene)
    obs, reward, terminated, truncated, info = env.step(action)
    assert info["invalid"] and info["invalid_reason"] and info["push"] is None
    assert reward == -1.0 and "action_mask" not in info
    assert positions(env.scene) == before


def test_continuous_push_and_a_refused_one(wall_scene) -> None:
    env = ShelfSearchContinuousEnv(scene=wall_scene)
    env.reset()
    # blade tip inside body 1: refused, nothing moves, but it is a push the robot tried
    obs, reward, terminated, truncated, info = env.step(
        {"direction": 1, "start": np.array([-0.05, 0.12]), "distance": np.array([0.1])})
    assert not info["invalid"] and info["push"]["stopped_by"] == "refused"
    assert info["push"]["body"] is None and reward == -1.0
    # left of body 1, pushing right
    x0 = wall_scene.body(1).shape.bounds[0]
    obs, reward, terminated, truncated, info = env.step(
        {"direction": 1, "start": np.array([x0 - 0.006, 0.12]), "distance": np.array([0.15])})
    assert info["push"]["body"] == 1 and info["push"]["label"] is None
    assert info["push"]["moved"] == [1] and terminated


# ---------------------------------------------------------------------------------------------
# options


def test_reset_options() -> None:
    env = ShelfSearchEnv(occluders=6)
    env.reset(seed=0, options={"occluders": 2})
    assert len(env.scene.occluders) == 2
    env.reset(seed=0)
    assert len(env.scene.occluders) == 6  # options hold for one episode
    env.reset(seed=0, options={"target_aspect": "2:1"})
    assert env.scene.target.size == pytest.approx(target_size_from_aspect("2:1")[:2])
    obs, _ = env.reset(seed=0, options={"camera_jitter": True})
    default = ShelfSearchEnv().reset(seed=0)[0]["camera_to_world"]
    assert not np.allclose(obs["camera_to_world"], default)
    assert env.observation_space.contains(obs)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"occluder": 2})
    with pytest.raises(ValueError, match="occluders"):
        ShelfSearchEnv(occluders=31)


def test_scene_option_and_scene_file(tmp_path, wall_scene) -> None:
    path = tmp_path / "s.json"
    laxray.save_scene(wall_scene, path)
    env = ShelfSearchEnv(occluders=3)
    for given_scene in (wall_scene, str(path)):
        env.reset(options={"scene": given_scene})
        assert positions(env.scene) == positions(wall_scene)
    small = wall_scene.with_camera(laxray.Camera(64, 64, 60.0, 60.0, 31.5, 31.5,
                                                 wall_scene.camera.camera_to_world))
    with pytest.raises(ValueError, match="64 x 64"):
        env.reset(options={"scene": small})
    fitted = ShelfSearchEnv(scene=small)
    obs, _ = fitted.reset()
    assert obs["depth"].shape == (64, 64) and fitted.observation_space.contains(obs)


def test_occupancy_observation_is_the_fused_P() -> None:
    env = ShelfSearchEnv(occluders=4, occupancy=True)
    obs, info = env.reset(seed=2)
    assert obs["P"].shape == (256,) and obs["P"].dtype == np.float32
    assert 0.99 < float(obs["P"].sum()) <= 1.0 + 1e-5
    np.testing.assert_allclose(obs["P"], env.belief.P, rtol=1e-6, atol=1e-9)
    assert info["entropy"] == pytest.approx(env.belief.entropy)


def test_sensor_noise_option_gives_search_noise_frames() -> None:
    from laxray.robot.sensor import PRIMESENSE

    scene = generate_scene(4, 21)
    env = ShelfSearchContinuousEnv(sensor_noise=True)
    obs, info = env.reset(options={"scene": scene, "noise_seed": 3})
    assert info["noise_seed"] == 3 and env.observation_space.contains(obs)
    clean = render(scene)
    assert not np.array_equal(obs["rgb"], clean.rgb)  # colour noise
    assert (obs["depth"] == 0).any()  # missing readings
    # the segmentation is the robot's own, not the renderer's
    assert not np.array_equal(obs["segmentation"], clean.segmentation)
    a = Agent("dar", "continuous")
    run = run_episode(env, a, options={"scene": scene, "noise_seed": 3})
    ep = search(scene, "dar", noise=PRIMESENSE, noise_seed=3)
    assert [i["push"]["start"] for i in run.infos[1:]] == [x["start"] for x in ep.actions]
    assert run.success == ep.success
    with pytest.raises(ValueError, match="sensor_noise"):
        ShelfSearchEnv(sensor_noise="loud")


# ---------------------------------------------------------------------------------------------
# observations and agents


def test_observation_round_trip_is_exact() -> None:
    obs = render(generate_scene(5, 4)).without_truth()
    back = observation_from_dict(observation_to_dict(obs))
    assert np.array_equal(back.depth, obs.depth) and back.depth.dtype == np.float32
    assert np.array_equal(back.rgb, obs.rgb)
    assert np.array_equal(back.segmentation, obs.segmentation)
    assert np.array_equal(back.target_mask, obs.target_mask)
    assert back.camera == obs.camera and back.shelf == obs.shelf
    assert back.target_size == obs.target_size
    holes = obs.depth.copy()
    holes[:3] = np.nan
    d = observation_to_dict(type(obs)(**{**obs.__dict__, "depth": holes}))
    assert (d["depth"][:3] == 0).all() and np.isnan(observation_from_dict(d).depth[:3]).all()


@pytest.mark.parametrize("policy, kind, seeds", [
    ("der-2", "continuous", (1,)), ("der-2", "discrete", (2,)), ("dar", "discrete", (1, 2)),
    ("uniform", "continuous", (1, 2))])
def test_agent_plays_the_episode_search_plays(policy: str, kind: str, seeds) -> None:
    for seed in seeds:
        scene = generate_scene(6, seed)
        env = (ShelfSearchContinuousEnv if kind == "continuous" else ShelfSearchEnv)()
        run = run_episode(env, agent(policy, env), options={"scene": scene})
        ep = search(scene, policy)
        pushes = [i["push"] for i in run.infos[1:]]
        assert [(p["label"] if kind == "discrete" else p["body"], p["direction"])
                for p in pushes] == [(a["label"], a["direction"]) for a in ep.actions]
        assert [p["start"] for p in pushes] == [a["start"] for a in ep.actions]
        assert run.success == ep.success and run.steps == ep.steps
        assert run.end == ep.end
        assert run.rewards == [-1.0] * ep.steps


def test_agent_reads_only_the_action_space_and_the_observation() -> None:
    class SpaceOnly:  # no scene, no reset, no step: all agent() may look at
        action_space = gym.spaces.Discrete(2 * 12)

    a = agent("der-1", SpaceOnly())
    assert a.kind == "discrete" and a.max_slots == 12
    obs = render(generate_scene(4, 8)).without_truth()
    action = a.act(observation_to_dict(obs), {"step": 0})
    assert 0 <= action < 24
    planned = a.planned
    slot, d = divmod(action, 2)
    assert slot_labels(obs, 12)[slot] == planned.label
    assert ("left", "right")[d] == planned.direction
    cont = agent("der-1", kind="continuous").act(observation_to_dict(obs))
    assert set(cont) == {"direction", "start", "distance"}
    assert ShelfSearchContinuousEnv().action_space.contains(cont)
    with pytest.raises(ValueError, match="does not match"):
        agent("dar", SpaceOnly(), kind="continuous")
    with pytest.raises(ValueError, match="unknown policy"):
        agent("no-such-policy")


def test_agent_resets_its_belief_on_a_new_episode() -> None:
    env = ShelfSearchEnv(occluders=4)
    a = agent("dar", env)
    obs, info = env.reset(seed=1)
    a.act(obs, info)
    first = a.belief
    obs, info = env.reset(seed=2)
    a.act(obs, info)
    assert a.belief.step == 1 and a.belief is not first


# ---------------------------------------------------------------------------------------------
# rendering


def test_render_rgb_array_is_the_episode_frame(wall_scene) -> None:
    assert ShelfSearchEnv(scene=wall_scene).render() is None
    env = gym.make(ENV_ID, scene=wall_scene, render_mode="rgb_array")
    obs, info = env.reset()
    start = env.render()
    slot = int(np.flatnonzero(info["slots"] == 1)[0])
    env.step(2 * slot + 1)
    after = env.render()
    for frame in (start, after):
        assert frame.shape == (*frame_size(), 3) and frame.dtype == np.uint8
        assert float(frame.std()) > 20  # not blank
        assert len(np.unique(frame[::5, ::5].reshape(-1, 3), axis=0)) > 100

    def blade_green(frame: np.ndarray) -> int:  # the blade's and the arrow's pure green
        f = frame.astype(int)
        return int(((f[..., 1] > 200) & (f[..., 0] < 30) & (f[..., 2] < 30)).sum())

    assert blade_green(start) == 0 and blade_green(after) > 200
    with pytest.raises(ValueError, match="render_mode"):
        ShelfSearchEnv(render_mode="human")


def test_example_runs(monkeypatch, capsys) -> None:
    import runpy
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "gym_agent.py"
    monkeypatch.setattr(sys, "argv", ["gym_agent.py", "--policy", "dar", "--episodes", "1",
                                      "--occluders", "2"])
    runpy.run_path(str(example), run_name="__main__")
    out = capsys.readouterr().out
    assert "dar: found the target in" in out and "episode 0:" in out
