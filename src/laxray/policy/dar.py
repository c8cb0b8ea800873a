"""Distribution Area Reduction (DAR, Section IV-B).

For every candidate push, the overlap of the pushed body's columns with ``P(x, t)`` before and
after the (predicted) push; the push that reduces it most wins. A push that would cover a partly
revealed target more is never taken.
"""

from __future__ import annotations

import numpy as np

from ..observation import Observation
from ..perception.belief import Belief
from .actions import Action, BodyView, predict
from .base import Policy, register


def covers_target(obs: Observation, predicted: Observation) -> bool:
    """Whether the predicted push hides visible target pixels."""
    return bool(predicted.target_mask.sum() < obs.target_mask.sum())


def column_overlap(P: np.ndarray, columns: np.ndarray) -> float:  # noqa: N803
    """``sum_x P(x)`` over the image columns a body's pixels occupy."""
    return float(P[np.unique(columns)].sum())


def rank_by_area(obs: Observation, P: np.ndarray,  # noqa: N803
                 actions: list[Action], views: list[BodyView]) -> list[tuple[float, Action]]:
    """``(reduction, action)`` for every push that does not cover the target, best first."""
    width = obs.depth.shape[1]
    by_label = {v.label: v for v in views}
    scored = []
    for a in actions:
        v = by_label[a.label]
        pred = predict(obs, a, v)
        if covers_target(obs, pred):
            continue
        before = column_overlap(P, v.pixels % width)
        after_cols = np.flatnonzero((pred.segmentation == a.label).any(axis=0))
        scored.append((before - column_overlap(P, after_cols), a))
    scored.sort(key=lambda s: (-s[0], -s[1].distance, s[1].label, s[1].direction))
    return scored


class DAR(Policy):
    """Push the body whose move uncovers the most of ``P(x, t)``."""

    name = "dar"

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """The push with the largest reduction of the covered ``P`` mass."""
        ranked = rank_by_area(obs, belief.P, actions, views)
        return ranked[0][1] if ranked else None


@register("dar")
def _dar() -> Policy:
    return DAR()
