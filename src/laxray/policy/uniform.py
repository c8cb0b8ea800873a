"""Uniform: DAR with the predicted distribution replaced by a uniform one (Section IV-B).

``P`` is uniform over the pixels of occluding bodies (column sums of their mask), min-fused over
the episode like the learned one; it does not use the perception pipeline at all.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..observation import Observation
from ..perception.belief import Belief, Perception, column_distribution, fuse_min
from ..perception.occupancy import normalise
from .actions import Action, BodyView
from .base import Policy, register
from .dar import rank_by_area


class Uniform(Policy):
    """DAR over a uniform distribution on the occluders' pixels."""

    name = "uniform"

    def reset(self, perception: Perception | None = None) -> None:
        """Forget the episode's history."""
        super().reset(perception)
        self._fused: np.ndarray | None = None

    def episode_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """:meth:`Policy.episode_state`, and the fused uniform distribution (``fused``)."""
        meta, arrays = super().episode_state()
        if self._fused is not None:
            arrays["fused"] = np.asarray(self._fused)
        return meta, arrays

    def restore_episode(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """:meth:`Policy.restore_episode`, and the fused distribution."""
        super().restore_episode(meta, arrays)
        if "fused" in arrays:
            self._fused = np.asarray(arrays["fused"], float)

    def uniform_P(self, obs: Observation) -> np.ndarray:  # noqa: N802
        """This step's fused uniform ``P``."""
        seg = obs.segmentation
        occluders = (seg > 0) & ~obs.target_mask
        p = normalise(occluders.astype(float))
        fused = fuse_min(p, getattr(self, "_fused", None))
        self._fused = fused
        return column_distribution(fused)

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """The push that uncovers the most of the uniform ``P``."""
        ranked = rank_by_area(obs, self.uniform_P(obs), actions, views)
        return ranked[0][1] if ranked else None


@register("uniform")
def _uniform() -> Policy:
    return Uniform()
