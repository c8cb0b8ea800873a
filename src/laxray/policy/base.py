"""The policy interface and the registry of policies by name."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from ..observation import Observation
from ..perception.belief import Belief, Perception
from .actions import Action

_REGISTRY: dict[str, Callable[..., Policy]] = {}
_PATTERNS: list[tuple[re.Pattern, Callable[..., Policy]]] = []


class Policy:
    """A search policy: one decision per step, from the observation and the belief.

    Subclasses set ``name`` and implement :meth:`decide`. A policy never sees the scene.
    """

    name = "policy"

    def reset(self, perception: Perception | None = None) -> None:
        """Start a new episode; ``perception`` is what the search loop perceives with (policies
        that predict future observations evaluate them with it)."""
        self.perception = perception

    def decide(self, obs: Observation, belief: Belief) -> Action | None:
        """The next push, or None when no push is possible."""
        raise NotImplementedError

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
    from . import dar, der, uniform  # noqa: F401 - registration side effect

    return sorted(_REGISTRY) + [p.pattern.strip("^$") for p, _ in _PATTERNS]


def make_policy(name: str | Policy, **kwargs: Any) -> Policy:
    """A policy by name (``uniform``, ``dar``, ``der-1``, ``der-2``, ``der-3``, ``der-<n>``)."""
    if isinstance(name, Policy):
        return name
    from . import dar, der, uniform  # noqa: F401 - registration side effect

    key = str(name).lower()
    if key in _REGISTRY:
        return _REGISTRY[key](**kwargs)
    for pattern, factory in _PATTERNS:
        m = pattern.match(key)
        if m:
            return factory(*m.groups(), **kwargs)
    raise ValueError(f"unknown policy {name!r} (known: {', '.join(available())})")
