"""The paper's policies (and this toolkit's) as agents of the Gymnasium environments.

An :class:`Agent` turns what the environment returns, the observation dict (and the info's
step count), into an action: it rebuilds the :class:`~laxray.Observation`
(:func:`laxray.envs.observation_from_dict`), fuses it into its own belief with its perception,
asks the policy for a push and encodes it for the environment's action space. It never sees
the scene: its inputs are the observation and ``info["step"]`` only, as a policy's are in
:func:`laxray.search.search`.

On the continuous environment the policy's push is executed exactly, so an episode is the one
:func:`~laxray.search.search` gives. On the discrete one the push becomes (body slot,
direction), for which the environment executes the paper's push
(:func:`~laxray.policy.actions.candidates`): exact for ``uniform``, ``dar`` and ``der-n``,
whose pushes are those; ``reveal`` also pushes groups of bodies and stops short of walls, and
is only approximated there.

>>> import gymnasium as gym, laxray
>>> env = gym.make("laxray/ShelfSearch-v0", occluders=4)
>>> agent = laxray.agent("der-2", env)
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..perception.belief import Belief, Perception
from ..policy.actions import Action
from ..policy.base import Policy, make_policy
from .spaces import DIRECTIONS, MAX_SLOTS, observation_from_dict, slot_labels

KINDS = ("discrete", "continuous")


class Agent:
    """A policy with its perception, acting on :class:`laxray.envs.ShelfSearchEnv`.

    Parameters
    ----------
    policy : str or Policy
        A name for :func:`laxray.policy.base.make_policy` (``"der-2"``, ``"dar"``,
        ``"default"``, ...) or a policy object.
    kind : {"discrete", "continuous"}
        The environment's action space: ``laxray/ShelfSearch-v0`` or
        ``laxray/ShelfSearchContinuous-v0``.
    perception : str or Perception
        ``"exact"`` or ``"learned"`` (see :func:`laxray.search.make_perception`), or an object.
    max_slots : int
        The discrete environment's ``max_slots``.
    weights : str, optional
        Weights file for learned perception.

    Attributes
    ----------
    planned : Action or None
        The policy's last push, as it planned it (None when it found none).
    belief : Belief or None
        The agent's belief after the last observation.
    """

    def __init__(self, policy: str | Policy = "default", kind: str = "discrete",
                 perception: str | Perception = "exact", max_slots: int = MAX_SLOTS,
                 weights: str | None = None) -> None:
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
        self.policy = make_policy(policy)
        self.kind = kind
        self.max_slots = int(max_slots)
        from ..perception.factory import make_perception

        self.perception: Perception = make_perception(perception, "min", weights,
                                                      allow_missing=True)
        self.reset()

    @property
    def name(self) -> str:
        """The policy's name."""
        return self.policy.name

    def reset(self) -> None:
        """Forget the episode (called by :meth:`act` when ``info["step"]`` is 0)."""
        self.policy.reset(self.perception)
        self.belief: Belief | None = None
        self.planned: Action | None = None

    def act(self, observation: Mapping[str, Any], info: Mapping[str, Any] | None = None,
            ) -> Any:
        """The next action for the environment.

        Parameters
        ----------
        observation : mapping
            The environment's observation.
        info : mapping, optional
            The environment's info; only ``info["step"]`` is read (0 starts a new episode).
            Without it, call :meth:`reset` between episodes.

        Returns
        -------
        int or dict
            A discrete action, or the continuous environment's dict. When the policy finds
            no push: a discrete action the mask allows (a no-op when none is), or a push of
            length 0.
        """
        if info is not None and int(info.get("step", -1)) == 0:
            self.reset()
        obs = observation_from_dict(observation)
        self.belief = self.perception.update(obs, self.belief)
        self.planned = self.policy.decide(obs, self.belief)
        if self.kind == "continuous":
            return self._continuous(self.planned, obs)
        return self._discrete(self.planned, obs, info)

    def _discrete(self, action: Action | None, obs, info: Mapping[str, Any] | None) -> int:
        if action is not None:
            slots = slot_labels(obs, self.max_slots)
            hit = np.flatnonzero(slots == action.label)
            if hit.size:
                return int(2 * hit[0] + DIRECTIONS.index(action.direction))
        mask = None if info is None else info.get("action_mask")
        if mask is not None and np.any(mask):
            return int(np.flatnonzero(mask)[0])
        return 0

    def _continuous(self, action: Action | None, obs) -> dict[str, Any]:
        hw, depth = obs.shelf.width / 2, obs.shelf.depth
        if action is None:
            return {"direction": np.int64(0), "start": np.array([0.0, 0.0]),
                    "distance": np.array([0.0])}
        x, y = action.start
        return {"direction": np.int64(DIRECTIONS.index(action.direction)),
                "start": np.array([min(max(x, -hw), hw), min(max(y, 0.0), depth)]),
                "distance": np.array([min(max(action.distance, 0.0), obs.shelf.width)])}

    def __repr__(self) -> str:
        return f"<agent {self.name} ({self.kind})>"


def agent(policy: str | Policy = "default", env: Any = None, *,
          perception: str | Perception = "exact", weights: str | None = None,
          kind: str | None = None) -> Agent:
    """An agent for a laxray environment.

    Parameters
    ----------
    policy : str or Policy
        ``"der-2"``, ``"der-1"``, ``"dar"``, ``"uniform"``, ``"reveal"``, ``"default"``, ...
    env : gymnasium.Env, optional
        The environment (wrapped or not); its action space picks ``kind`` and its
        ``max_slots`` is used. Only the space is read, never the scene.
    perception : str or Perception
        The agent's occupancy model.
    weights : str, optional
        Weights file for learned perception.
    kind : {"discrete", "continuous"}, optional
        Without ``env``: the action space to act in (default discrete).

    Returns
    -------
    Agent
    """
    from gymnasium import spaces

    max_slots = MAX_SLOTS
    if env is not None:
        space = env.action_space
        found = "continuous" if isinstance(space, spaces.Dict) else "discrete"
        if kind is not None and kind != found:
            raise ValueError(f"kind {kind!r} does not match the environment's {found} actions")
        kind = found
        if isinstance(space, spaces.Discrete):
            max_slots = int(space.n) // 2
    return Agent(policy, kind or "discrete", perception, max_slots, weights)


@dataclass
class EpisodeRun:
    """What :func:`run_episode` recorded.

    Attributes
    ----------
    infos : list of dict
        ``info`` after the reset and after each step.
    rewards : list of float
    terminated, truncated : bool
    frames : list of numpy.ndarray
        ``env.render()`` after the reset and after each step (when asked for).
    end : str
        ``"revealed"``, ``"budget"`` (truncated) or ``"no-action"`` (the policy found no
        push; with ``stop_without_push``), as :class:`laxray.search.Episode` says.
    """

    infos: list[dict] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    terminated: bool = False
    truncated: bool = False
    frames: list[np.ndarray] = field(default_factory=list)
    end: str = "budget"

    @property
    def steps(self) -> int:
        """Steps taken."""
        return len(self.rewards)

    @property
    def success(self) -> bool:
        """Whether the target was revealed."""
        return self.terminated


def run_episode(env: Any, actor: Agent, *, seed: int | None = None,
                options: dict | None = None, frames: bool = False,
                stop_without_push: bool = True) -> EpisodeRun:
    """Play one episode of ``actor`` on ``env``.

    Parameters
    ----------
    env : gymnasium.Env
        A laxray environment (with ``render_mode="rgb_array"`` for ``frames``).
    actor : Agent
    seed : int, optional
        Reset seed.
    options : dict, optional
        Reset options.
    frames : bool
        Record ``env.render()`` after the reset and after every step.
    stop_without_push : bool
        End the episode when the policy finds no push (as :func:`laxray.search.search`
        does) instead of playing the agent's fallback action.

    Returns
    -------
    EpisodeRun
    """
    run = EpisodeRun()
    obs, info = env.reset(seed=seed, options=options)
    actor.reset()
    run.infos.append(info)
    if frames:
        run.frames.append(env.render())
    done = info["visible_fraction"] >= getattr(env.unwrapped, "success", 0.9)
    run.terminated = done
    while not done:
        action = actor.act(obs, info)
        if actor.planned is None and stop_without_push:
            run.end = "no-action"
            return run
        obs, reward, terminated, truncated, info = env.step(action)
        run.rewards.append(float(reward))
        run.infos.append(info)
        if frames:
            run.frames.append(env.render())
        run.terminated, run.truncated = bool(terminated), bool(truncated)
        done = terminated or truncated
    run.end = "revealed" if run.terminated else "budget"
    return run


__all__ = ["KINDS", "Agent", "EpisodeRun", "agent", "run_episode"]
