"""The policy interface and the registry of policies by name.

Each policy registers itself where it is defined (:func:`register`); the package
(:mod:`laxray.policy`) imports every policy module once, so any import of the package, or of a
module in it, fills the registry.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np

from ..observation import Observation
from ..perception.belief import Belief, Perception
from .actions import Action, BodyView, body_views, candidates
from .stops import StopMemory

_REGISTRY: dict[str, Callable[..., Policy]] = {}
_PATTERNS: list[tuple[re.Pattern, Callable[..., Policy]]] = []


class Policy:
    """A search policy: one decision per step, from the observation and the belief.

    Subclasses set ``name`` and implement :meth:`choose` (pick one of the feasible pushes). A
    policy never sees the scene. The base class remembers what its last push did: when the
    pushed body barely moved (something unseen held it, or it was already against a wall),
    pushes from the same place in the same direction are not offered again this episode. With
    ``stop_memory`` (off here; REVEAL's ``stops``) it also keeps every body that a push left
    short of its plan, and offers no push that would move one of them further the same way
    while it stands where it stopped (:class:`~laxray.policy.stops.StopMemory`).
    """

    name = "policy"
    #: A push that moved its body less than this share of the planned distance failed.
    stuck_share = 0.3
    #: Keep the bodies pushes left short of their plan (:mod:`laxray.policy.stops`).
    stop_memory = False
    #: That memory, in an episode with ``stop_memory`` (None without).
    _stops: StopMemory | None = None

    def reset(self, perception: Perception | None = None) -> None:
        """Start a new episode; ``perception`` is what the search loop perceives with (policies
        that predict future observations evaluate them with it)."""
        self.perception = perception
        self._last: tuple[Action, float, float] | None = None
        self._blocked: list[tuple[str, float, float]] = []
        self._stops = StopMemory() if self.stop_memory else None

    def decide(self, obs: Observation, belief: Belief) -> Action | None:
        """The next push, or None when no push is possible."""
        if not hasattr(self, "_blocked"):
            self.reset(getattr(self, "perception", None))
        views, actions = self.feasible(obs)
        if not actions:
            return None
        action = self.choose(obs, belief, actions, views)
        if action is not None:
            self.remember(action, views)
        return action

    def feasible(self, obs: Observation) -> tuple[list[BodyView], list[Action]]:
        """The visible bodies and the pushes :meth:`choose` may pick from now, after learning
        what the last push did (call once per step, before choosing)."""
        views = body_views(obs)
        self._learn(views)
        return views, [a for a in self.options(obs, views) if not self._is_blocked(a, views)]

    def remember(self, action: Action, views: list[BodyView]) -> None:
        """Note the push taken, so that the next step can tell whether its body moved."""
        v = next(v for v in views if v.label == action.label)
        self._last = (action, v.x_min, v.x_max)
        if self._stops is not None:
            self._stops.before(action, views)

    def options(self, obs: Observation, views: list[BodyView]) -> list[Action]:
        """The pushes this policy considers: the paper's candidates (override to widen)."""
        return candidates(obs, views=views)

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """Pick one of ``actions`` (all feasible and not known to fail)."""
        raise NotImplementedError

    def episode_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """What this policy carries from one decision to the next in an episode, to keep
        between processes (``laxray plan`` writes it into its state file).

        Returns
        -------
        meta : dict
            JSON-friendly values: here ``last`` (the last push and its body's extent, or None),
            ``blocked`` (the pushes known to fail, ``[direction, x, y]``) and, with
            ``stop_memory``, ``stops`` (:meth:`StopMemory.state
            <laxray.policy.stops.StopMemory.state>`).
        arrays : dict of str to numpy.ndarray
            Arrays (none here; subclasses add theirs).

        Raises
        ------
        ValueError
            When the policy keeps something that cannot be written this way (the message
            names it).
        """
        last = getattr(self, "_last", None)
        meta = {"last": None if last is None else
                {"action": last[0].to_dict(), "x_min": float(last[1]), "x_max": float(last[2])},
                "blocked": [[d, float(x), float(y)] for d, x, y in getattr(self, "_blocked", [])]}
        if self._stops is not None:
            meta["stops"] = self._stops.state()
        return meta, {}

    def restore_episode(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Take up an episode where :meth:`episode_state` left it (after :meth:`reset`);
        missing keys leave the fresh episode's values."""
        last = meta.get("last")
        if last is not None:
            self._last = (Action.from_dict(last["action"]), float(last["x_min"]),
                          float(last["x_max"]))
        self._blocked = [(str(d), float(x), float(y)) for d, x, y in meta.get("blocked", [])]
        if self._stops is not None:
            self._stops.restore(meta.get("stops", {}))

    def _learn(self, views: list[BodyView]) -> None:
        if self._stops is not None:
            self._stops.after(views)
        if self._last is None:
            return
        action, x0, x1 = self._last
        self._last = None
        # the body now nearest to where the pushed one was (labels may change between frames)
        centre = 0.5 * (x0 + x1)
        same = [v for v in views if v.label == action.label]
        pool = same or views
        if not pool:
            return
        v = min(pool, key=lambda v: abs(0.5 * (v.x_min + v.x_max) - centre))
        moved = action.sign * (0.5 * (v.x_min + v.x_max) - centre)
        if moved < self.stuck_share * abs(action.body_shift):
            self._blocked.append((action.direction, *action.start))

    def _is_blocked(self, a: Action, views: list[BodyView], radius: float = 0.02) -> bool:
        """Whether ``a`` is known to fail: made before from about the same place the same
        way and its body barely moved, or (with ``stop_memory``) it would move a body of
        ``views`` further the way a push left it stopped."""
        if any(d == a.direction and np.hypot(x - a.start[0], y - a.start[1]) < radius
               for d, x, y in self._blocked):
            return True
        return self._stops is not None and self._stops.blocks(a, views)

    def __repr__(self) -> str:
        return f"<policy {self.name}>"


def register(name: str) -> Callable[[Callable[..., Policy]], Callable[..., Policy]]:
    """Register a policy factory under ``name`` (a regular expression when it contains ``(``,
    whose groups are passed to the factory as strings)."""

    def deco(factory: Callable[..., Policy]) -> Callable[..., Policy]:
        if "(" in name:
            _PATTERNS.append((re.compile(f"^{name}$"), factory))
        else:
            _REGISTRY[name] = factory
        return factory

    return deco


def available() -> list[str]:
    """Names of the registered policies (patterns shown as their examples)."""
    return ["default"] + sorted(_REGISTRY) + [p.pattern.strip("^$") for p, _ in _PATTERNS]


#: The policy ``"default"`` names: the best this toolkit has (see docs/results.md).
DEFAULT_POLICY = "endgame-poses"


def make_policy(name: str | Policy, **kwargs: Any) -> Policy:
    """A policy by name: ``uniform``, ``dar``, ``der-<n>`` (the paper's ``der-1``, ``der-2``,
    ``der-3``), ``reveal``, ``reveal-<n>``, ``foresight``, ``endgame``, ``endgame-sweep``,
    ``endgame-stops``, ``endgame-poses``, ``posterior``, or ``default``
    (:data:`DEFAULT_POLICY`)."""
    if isinstance(name, Policy):
        return name
    key = str(name).lower()
    if key == "default":
        key = DEFAULT_POLICY
    if key in _REGISTRY:
        return _REGISTRY[key](**kwargs)
    for pattern, factory in _PATTERNS:
        m = pattern.match(key)
        if m:
            return factory(*m.groups(), **kwargs)
    raise ValueError(f"unknown policy {name!r} (known: {', '.join(available())})")
