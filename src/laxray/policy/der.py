"""Distribution Entropy Reduction over n steps (DER-n, Section IV-B).

The push whose best n-step continuation gives the lowest predicted entropy ``c(t + n)``: each
step's depth image is predicted (the body's pixels moved, nothing assumed behind it), perception
runs on it, and its occupancy is fused into the predicted history. Pushes that would cover a
partly revealed target are never considered. Beyond the first level only the ``beam`` most
promising pushes (by their own one-step entropy) are expanded, which keeps DER-3 usable.
"""

from __future__ import annotations

import math

from ..observation import Observation
from ..perception.belief import Belief, ExactPerception
from .actions import Action, BodyView, body_views, candidates, predict
from .base import Policy, register
from .dar import covers_target


class DER(Policy):
    """Lookahead over predicted observations, minimising the entropy after ``n`` pushes.

    Parameters
    ----------
    n : int
        Lookahead depth (>= 1).
    beam : int or None
        Pushes expanded per node below the root (None: all).
    """

    def __init__(self, n: int = 1, beam: int | None = 6) -> None:
        if n < 1:
            raise ValueError(f"DER needs a lookahead of at least 1, got {n}")
        self.n = int(n)
        self.beam = beam
        self.name = f"der-{self.n}"
        self.reset()

    def _children(self, obs: Observation, belief: Belief,
                  actions: list[Action] | None = None, views: list[BodyView] | None = None,
                  ) -> list[tuple[float, Action, Observation, Belief]]:
        perception = self.perception or ExactPerception()
        views = body_views(obs) if views is None else views
        by_label = {v.label: v for v in views}
        pushes, preds = [], []
        for a in candidates(obs, views=views) if actions is None else actions:
            pred = predict(obs, a, by_label[a.label])
            if not covers_target(obs, pred):
                pushes.append(a)
                preds.append(pred)
        # one call for all predictions: a network evaluates them as one batch
        beliefs = perception.update_many(preds, belief)
        out = [(b.entropy, a, pred, b) for a, pred, b in zip(pushes, preds, beliefs, strict=True)]
        out.sort(key=lambda c: (c[0], -c[1].distance, c[1].label, c[1].direction))
        return out

    def _value(self, obs: Observation, belief: Belief, depth: int) -> float:
        children = self._children(obs, belief)
        if not children:
            return belief.entropy
        if depth == 1:
            return children[0][0]
        if self.beam is not None:
            children = children[: self.beam]
        return min(self._value(pred, b, depth - 1) for _, _, pred, b in children)

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """The first push of the best ``n``-step plan."""
        children = self._children(obs, belief, actions, views)
        if not children:
            return None
        if self.n == 1:
            return children[0][1]
        best, best_v = None, math.inf
        for _, a, pred, b in children:
            v = self._value(pred, b, self.n - 1)
            if v < best_v - 1e-12:
                best, best_v = a, v
        return best


@register(r"der-(\d+)")
def _der(n: str, **kwargs) -> Policy:
    return DER(int(n), **kwargs)
