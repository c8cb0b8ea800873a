"""Gymnasium environments of mechanical search on a FOSS shelf.

Two environments share one simulator loop (:class:`ShelfSearchEnv`):

* ``laxray/ShelfSearch-v0`` (:class:`ShelfSearchEnv`): a ``Discrete`` action over
  (visible-body slot x direction). The slots are the visible occluders from left to right in
  the image; action ``2 * slot + d`` pushes that body left (``d = 0``) or right (``d = 1``)
  with the paper's push for it (blade start and distance from the depth image, as
  :func:`laxray.policy.actions.candidates` computes them). ``info["action_mask"]`` marks the
  actions with such a push.
* ``laxray/ShelfSearchContinuous-v0`` (:class:`ShelfSearchContinuousEnv`): the paper's
  parametrised push ``a(t) = (D, d, (x, z))`` itself: a direction, a blade start point (x
  across the shelf, y into it; the paper's lateral position and depth) and a distance.

The environment is the simulator: it holds the true scene, renders it, pushes in FOSS and
scores with the true visible fraction. What it returns as the observation is what a robot has
(depth, RGB, segmentation, the target's visible mask, the camera and the shelf), never the
scene; :func:`observation_from_dict` turns it back into an :class:`~laxray.Observation` for
perception and policies (:mod:`laxray.envs.agents`).

Each step costs -1 (a no-op too: an invalid action uses a step of the budget, so an episode
always ends); an episode terminates when at least ``success`` (90 %) of the target is visible
and is truncated after ``max_pushes`` (10) steps. See docs/environment.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..camera import Camera
from ..motion import blade_path
from ..observation import Observation
from ..perception.belief import Belief, Perception
from ..perception.frame import robot_view
from ..policy.actions import Action, BodyView, body_views, candidates
from ..robot.sensor import PRIMESENSE, SensorNoise
from ..scene import Scene, Shelf, load_scene
from ..sim.generate import OCCLUDER_SETS, generate_scene
from ..sim.physics import Blade
from ..sim.world import World, make_world
from .spaces import (
    DIRECTIONS,
    MAX_SLOTS,
    observation_from_dict,
    observation_space,
    observation_to_dict,
    slot_labels,
)

#: Registered ids of the two environments (``import laxray`` registers them).
ENV_ID = "laxray/ShelfSearch-v0"
CONTINUOUS_ENV_ID = "laxray/ShelfSearchContinuous-v0"
#: Keys ``reset(options=...)`` understands.
RESET_OPTIONS = ("occluders", "target_aspect", "camera_jitter", "occluder_set", "scene",
                 "max_visible", "sensor_noise", "noise_seed")


# ---------------------------------------------------------------------------------------------
# the environments


class ShelfSearchEnv(gym.Env):
    """Mechanical search on a shelf, with a discrete action over (body slot x direction).

    Parameters
    ----------
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns the episode frame of
        :func:`laxray.viz.episode.episode_frame` (RGB with the blade and the push, depth
        with the 1D distributions, top-down view), ``(352, 960, 3)`` uint8.
    occluders : int
        Occluders of a generated scene (0 to 30); ``reset(options={"occluders": n})``
        overrides it for one episode.
    target_aspect : str or float, optional
        Target box aspect, width:height (e.g. ``"2:1"``); default the paper's 0.07 m cube.
    camera_jitter : bool
        A random camera pose around the default one in every generated scene.
    occluder_set : {"paper", "held-out"}
        Occluder distribution of generated scenes.
    sensor_noise : SensorNoise or bool, optional
        A sensor model (:class:`laxray.robot.sensor.SensorNoise`; True for
        :data:`~laxray.robot.sensor.PRIMESENSE`). Each frame is then corrupted by it, and the
        observation holds what a robot computes from that frame: the noisy depth (no reading:
        0) and RGB, depth-discontinuity segmentation and the colour-detected target
        (:func:`laxray.perception.frame.robot_view`), as ``laxray search --noise`` gives.
    scene : Scene or path, optional
        Play this scene in every episode instead of generating one (its camera and shelf then
        fix the spaces).
    occupancy : bool
        Add ``"P"`` (the fused occupancy over image columns, ``Belief.P``) to the observation.
    max_pushes : int
        Step budget; the episode is truncated after it.
    success : float
        Visible fraction of the target that ends the episode (terminated).
    max_slots : int
        Body slots of the discrete action (``Discrete(2 * max_slots)``).
    perception : str or Perception
        Occupancy model behind ``"P"`` and the picture (``"exact"`` or ``"learned"``).
    blade : Blade, optional
        The blade of a world given by name (its mid-height is the height of the blade path).
    world : str or World
        Where the pushes happen and are judged: ``"foss"`` (default) or ``"mujoco"``
        (:mod:`laxray.sim.world`), or a world object.
    world_options : dict, optional
        Options of a world given by name (e.g. ``{"friction": 0.3}`` for MuJoCo).

    Notes
    -----
    ``info`` holds ``visible_fraction`` (true, after the step), ``step`` (steps taken),
    ``push`` (what the push did: ``body``, ``direction``, ``start``, ``requested``,
    ``distance``, ``moved``, ``stopped_by``, ``detail``; None for a no-op), ``invalid`` and
    ``invalid_reason`` (why an action was a no-op), ``slots`` (label per slot),
    ``action_mask`` (discrete only), ``scene_seed`` (the generated scene's seed; None for a
    given scene) and ``noise_seed`` (None without sensor noise). With ``occupancy`` or a render
    mode also ``entropy``. ``push["body"]`` is the true id of the body the blade pushed (None
    when nothing moved); ``push["label"]`` the segmentation label the discrete action named.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(self, render_mode: str | None = None, *, occluders: int = 6,
                 target_aspect: str | float | None = None, camera_jitter: bool = False,
                 occluder_set: str = "paper", sensor_noise: SensorNoise | bool | None = None,
                 scene: Scene | str | Path | None = None,
                 occupancy: bool = False, max_pushes: int = 10, success: float = 0.9,
                 max_slots: int = MAX_SLOTS, perception: str | Perception = "exact",
                 blade: Blade | None = None, world: str | World = "foss",
                 world_options: dict[str, Any] | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if isinstance(max_pushes, bool) or not isinstance(max_pushes, int) or max_pushes < 1:
            raise ValueError(f"max_pushes must be a positive integer, got {max_pushes!r}")
        if not 0.0 < float(success) <= 1.0:
            raise ValueError(f"success must be a visible fraction in (0, 1], got {success!r}")
        if isinstance(max_slots, bool) or not isinstance(max_slots, int) or max_slots < 1:
            raise ValueError(f"max_slots must be a positive integer, got {max_slots!r}")
        if isinstance(occluders, bool) or not isinstance(occluders, int) \
                or not 0 <= occluders <= 30:
            raise ValueError(f"occluders must be an integer from 0 to 30, got {occluders!r}")
        if occluder_set not in OCCLUDER_SETS:
            raise ValueError(f"unknown occluder_set {occluder_set!r} "
                             f"(known: {', '.join(OCCLUDER_SETS)})")
        self.render_mode = render_mode
        self.defaults = {"occluders": int(occluders), "target_aspect": target_aspect,
                         "camera_jitter": bool(camera_jitter), "occluder_set": occluder_set,
                         "max_visible": 0.0, "sensor_noise": _as_noise(sensor_noise)}
        self.fixed_scene = _as_scene(scene) if scene is not None else None
        self.occupancy = bool(occupancy)
        self.max_pushes = int(max_pushes)
        self.success = float(success)
        self.max_slots = int(max_slots)
        self.blade = blade or Blade()
        self.world: World = world if isinstance(world, World) and not world_options else \
            make_world(world, **{"blade": self.blade, **(world_options or {})})
        self.perception = _make_perception(perception)
        if self.fixed_scene is not None:
            self.shelf, camera = self.fixed_scene.shelf, self.fixed_scene.camera
        else:
            self.shelf = Shelf()
            camera = Camera.default(self.shelf.width, self.shelf.depth, self.shelf.height)
        self.image_size = (camera.height, camera.width)
        self.observation_space = observation_space(camera, self.occupancy)
        self.action_space = self._make_action_space()
        self._scene: Scene | None = None
        self._before: Scene | None = None
        self._obs: Observation | None = None
        self._views: list[BodyView] = []
        self._candidates: dict[tuple[int, str], Action] = {}
        self._slots = np.zeros(self.max_slots, dtype=np.int32)
        self._belief: Belief | None = None
        self._previous: Belief | None = None
        self._steps = 0
        self._done = False
        self._visible = 0.0
        self._last_push: dict | None = None
        self._scene_seed: int | None = None
        self._noise: SensorNoise | None = None
        self._noise_seed: int | None = None
        self._noise_rng: np.random.Generator | None = None

    # -- what the simulator holds (ground truth: not for agents) --------------------------
    @property
    def scene(self) -> Scene | None:
        """The true scene now (None before the first reset)."""
        return self._scene

    @property
    def observation(self) -> Observation | None:
        """The last observation, as the agent got it."""
        return self._obs

    @property
    def belief(self) -> Belief | None:
        """The environment's own belief (with ``occupancy`` or a render mode, else None)."""
        return self._belief

    # -- Gymnasium API --------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None,
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode on a new scene.

        Parameters
        ----------
        seed : int, optional
            Seeds the environment's random stream (scene generation, ...).
        options : dict, optional
            For this episode only: ``occluders``, ``target_aspect``, ``camera_jitter``,
            ``occluder_set``, ``max_visible`` (largest visible fraction a generated target
            may start with), ``scene`` (a :class:`~laxray.Scene` or a scene file to play),
            ``sensor_noise`` (a :class:`~laxray.robot.sensor.SensorNoise`, True or None) and
            ``noise_seed`` (seed of the noise; by default drawn from ``seed``; the same seed
            gives the frames of ``laxray.search.search(..., noise_seed=...)``).

        Returns
        -------
        observation : dict
        info : dict
        """
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = sorted(set(opts) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {', '.join(map(repr, unknown))} "
                             f"(known: {', '.join(RESET_OPTIONS)})")
        # the same draws on every reset whatever the options, so the stream does not depend
        # on them
        draw, noise_draw = (int(v) for v in self.np_random.integers(0, 2**31 - 1, size=2))
        cfg = {**self.defaults, **opts}
        self._noise = _as_noise(cfg["sensor_noise"])
        self._noise_seed = None
        self._noise_rng = None
        if self._noise is not None:
            self._noise_seed = int(cfg.get("noise_seed", noise_draw))
            self._noise_rng = np.random.default_rng([self._noise_seed, 7])  # as search()
        scene = opts.get("scene", self.fixed_scene)
        if scene is not None:
            scene, self._scene_seed = _as_scene(scene), None
            self._check_fits(scene)
        else:
            if cfg["occluder_set"] not in OCCLUDER_SETS:
                raise ValueError(f"unknown occluder_set {cfg['occluder_set']!r}")
            n = cfg["occluders"]
            scene = generate_scene(int(n), draw, target_aspect=cfg["target_aspect"],
                                   camera_jitter=bool(cfg["camera_jitter"]),
                                   max_visible=1.0 if n == 0 else float(cfg["max_visible"]),
                                   shelf=self.shelf, occluders=OCCLUDER_SETS[cfg["occluder_set"]])
            self._scene_seed = draw
        self.world.reset(scene, seed=self._scene_seed or 0)
        self._scene, self._before = scene, None
        self._steps, self._done, self._last_push = 0, False, None
        self._belief = self._previous = None
        self._observe()
        self._done = self._visible >= self.success
        return self._observation(), self._info(invalid=None)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool,
                                         dict[str, Any]]:
        """Push (or, for an invalid action, do nothing) and observe.

        Parameters
        ----------
        action : int or dict
            An element of :attr:`action_space`. Anything else is a no-op, flagged in
            ``info["invalid"]`` with the reason in ``info["invalid_reason"]``.

        Returns
        -------
        observation, reward, terminated, truncated, info
        """
        if self._scene is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._done:
            return (self._observation(), 0.0, self._terminated, self._truncated,
                    self._info(invalid="the episode is over; call reset()"))
        plan = self._decode(action)
        self._steps += 1
        self._before = self._scene
        if isinstance(plan, str):
            self._last_push = None
            invalid: str | None = plan
        else:
            label, direction, start, distance = plan
            out = self.world.execute(blade_path(
                start, direction, distance, mid_height=self.blade.z + 0.5 * self.blade.height))
            self._last_push = {
                "body": _first_touched(self._scene, out.moved, start, self.blade),
                "label": label, "direction": direction, "start": [start[0], start[1]],
                "requested": float(distance), "distance": float(out.distance),
                "moved": [int(i) for i in out.moved], "stopped_by": out.stopped_by,
                "detail": out.detail}
            self._scene = self.world.truth().scene
            invalid = None
        self._observe()
        self._done = self._terminated or self._truncated
        return self._observation(), -1.0, self._terminated, self._truncated, \
            self._info(invalid=invalid)

    def close(self) -> None:
        """Release the world's resources (a MuJoCo renderer)."""
        self.world.close()
        super().close()

    def render(self) -> np.ndarray | None:
        """The episode frame (``render_mode="rgb_array"``), or None without a render mode."""
        if self.render_mode is None or self._scene is None or self._obs is None:
            return None
        from ..viz.episode import episode_frame

        return episode_frame(self._scene, self._obs, push=self._last_push,
                             before=self._before, belief=self._belief,
                             previous=self._previous, step=self._steps,
                             visible=self._visible)

    # -- internals ------------------------------------------------------------------------
    @property
    def _terminated(self) -> bool:
        return self._visible >= self.success

    @property
    def _truncated(self) -> bool:
        return not self._terminated and self._steps >= self.max_pushes

    def _make_action_space(self) -> spaces.Space:
        return spaces.Discrete(2 * self.max_slots)

    def _check_fits(self, scene: Scene) -> None:
        cam = scene.camera
        if (cam.height, cam.width) != self.image_size:
            raise ValueError(f"the scene's camera gives {cam.width} x {cam.height} images; this "
                             f"environment's spaces are for {self.image_size[1]} x "
                             f"{self.image_size[0]} (make one with scene=... for it)")
        if scene.shelf != self.shelf:
            raise ValueError(f"the scene's shelf {scene.shelf} is not this environment's "
                             f"{self.shelf} (make one with scene=... for it)")

    def _observe(self) -> None:
        """Render the scene, score it, and derive what the agent and the picture need."""
        assert self._scene is not None
        self._visible = float(self.world.truth().visible_fraction)
        if self._noise is None:
            obs = self.world.observe().without_truth()
        else:
            assert self._noise_rng is not None
            noisy = self._noise.apply_to_observation(self.world.observe(), self._noise_rng)
            obs = robot_view(noisy, self._noise.effective_sigma)
        self._obs = obs
        self._views = body_views(obs)
        self._slots = slot_labels(obs, self.max_slots, self._views)
        self._candidates = {(a.label, a.direction): a
                            for a in candidates(obs, views=self._views)}
        if self.occupancy or self.render_mode is not None:
            self._previous = self._belief
            self._belief = self.perception.update(obs, self._previous)

    def _observation(self) -> dict[str, np.ndarray]:
        assert self._obs is not None
        P = self._belief.P if (self.occupancy and self._belief is not None) else None  # noqa: N806
        return observation_to_dict(self._obs, P)

    def _action_mask(self) -> np.ndarray:
        mask = np.zeros(2 * self.max_slots, dtype=np.int8)
        for k, label in enumerate(self._slots):
            if label:
                for d, name in enumerate(DIRECTIONS):
                    mask[2 * k + d] = (int(label), name) in self._candidates
        return mask

    def _info(self, invalid: str | None) -> dict[str, Any]:
        info: dict[str, Any] = {
            "visible_fraction": self._visible,
            "step": self._steps,
            "push": None if self._last_push is None else _copy_push(self._last_push),
            "invalid": invalid is not None,
            "invalid_reason": invalid or "",
            "slots": self._slots.copy(),
            "scene_seed": self._scene_seed,
            "noise_seed": self._noise_seed,
        }
        if isinstance(self.action_space, spaces.Discrete):
            info["action_mask"] = self._action_mask()
        if self._belief is not None:
            info["entropy"] = float(self._belief.entropy)
        return info

    def _decode(self, action: Any) -> tuple[int | None, str, tuple[float, float], float] | str:
        """``(label, direction, start, distance)`` of a discrete action, or why it is none."""
        a = _as_int(action)
        if a is None or not 0 <= a < 2 * self.max_slots:
            return f"action {action!r} is not in Discrete({2 * self.max_slots})"
        slot, d = divmod(a, 2)
        label = int(self._slots[slot])
        if label == 0:
            return f"slot {slot} holds no visible body"
        push_ = self._candidates.get((label, DIRECTIONS[d]))
        if push_ is None:
            return (f"no feasible push of body {label} (slot {slot}) to the {DIRECTIONS[d]} "
                    "(see info['action_mask'])")
        return label, push_.direction, push_.start, push_.distance


class ShelfSearchContinuousEnv(ShelfSearchEnv):
    """:class:`ShelfSearchEnv` with the paper's parametrised push as the action.

    The action is a dict: ``direction`` (``Discrete(2)``: 0 left, 1 right), ``start``
    (``Box``, the blade tip's start ``(x, y)`` in the shelf frame, metres: x across the shelf
    in ``[-W/2, W/2]``, y into it in ``[0, D]``) and ``distance`` (``Box`` of one value, the
    blade's travel in ``[0, W]`` metres). float64, so a planned push is executed exactly.
    The blade enters from the open front to the start point and moves sideways; where it
    cannot get in the push is refused (``info["push"]["stopped_by"] == "refused"``).
    """

    def _make_action_space(self) -> spaces.Space:
        hw, depth = self.shelf.width / 2, self.shelf.depth
        return spaces.Dict({
            "direction": spaces.Discrete(2),
            "start": spaces.Box(np.array([-hw, 0.0]), np.array([hw, depth]), (2,), np.float64),
            "distance": spaces.Box(0.0, self.shelf.width, (1,), np.float64),
        })

    def _decode(self, action: Any) -> tuple[int | None, str, tuple[float, float], float] | str:
        if not isinstance(action, Mapping) or set(action) != {"direction", "start", "distance"}:
            return ("the action must be a dict with the keys direction, start and distance, "
                    f"got {action!r}")
        d = _as_int(action["direction"])
        if d not in (0, 1):
            return f"direction must be 0 (left) or 1 (right), got {action['direction']!r}"
        try:
            start = np.asarray(action["start"], dtype=float).reshape(-1)
            dist = np.asarray(action["distance"], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return f"start and distance must be numbers, got {action!r}"
        if start.shape != (2,) or dist.shape != (1,):
            return "start must hold two numbers (x, y) and distance one"
        space = self.action_space["start"]
        if not (np.all(np.isfinite(start)) and np.all(start >= space.low)
                and np.all(start <= space.high)):
            return (f"start {start.tolist()} is outside the shelf "
                    f"({space.low.tolist()} to {space.high.tolist()})")
        high = float(self.action_space["distance"].high[0])
        if not (math.isfinite(dist[0]) and 0.0 <= dist[0] <= high):
            return f"distance {dist[0]!r} is not in [0, {high}] metres"
        return None, DIRECTIONS[d], (float(start[0]), float(start[1])), float(dist[0])


# ---------------------------------------------------------------------------------------------
# helpers


def _as_scene(scene: Scene | str | Path) -> Scene:
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, str | Path):
        return load_scene(scene)
    raise ValueError(f"scene must be a Scene or a scene file, got {type(scene).__name__}")


def _make_perception(perception: str | Perception) -> Perception:
    # a noisy sensor leaves pixels without a reading: they count as unknown
    from ..perception.factory import make_perception

    return make_perception(perception, allow_missing=True)


def _as_noise(noise: SensorNoise | bool | None) -> SensorNoise | None:
    if noise is None or noise is False:
        return None
    if noise is True:
        return PRIMESENSE
    if isinstance(noise, SensorNoise):
        return noise
    raise ValueError(f"sensor_noise must be a laxray.robot.sensor.SensorNoise, True or None, got "
                     f"{noise!r}")


def _as_int(value: Any) -> int | None:
    """An integer action (Python or NumPy integer, or a 0-d integer array), else None."""
    if isinstance(value, bool | np.bool_):
        return None
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, np.ndarray) and value.shape in ((), (1,)) \
            and np.issubdtype(value.dtype, np.integer):
        return int(value.reshape(-1)[0])
    return None


def _first_touched(scene: Scene, moved, start: tuple[float, float], blade: Blade) -> int | None:
    """The moved body nearest the blade's start: the one the blade pushed."""
    if not moved:
        return None
    fp = blade.footprint(*start)
    return min(moved, key=lambda i: (fp.gap(scene.body(i).shape), i))


def _copy_push(p: dict) -> dict:
    return {**p, "start": list(p["start"]), "moved": list(p["moved"])}


__all__ = ["CONTINUOUS_ENV_ID", "DIRECTIONS", "ENV_ID", "MAX_SLOTS", "RESET_OPTIONS",
           "ShelfSearchContinuousEnv", "ShelfSearchEnv", "observation_from_dict",
           "observation_space", "observation_to_dict", "slot_labels"]
