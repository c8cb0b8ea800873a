"""The belief over the target's location: fusion over time, the 1D distribution and its entropy.

The paper's equations (1)-(3)::

    p'_t(x, y) = min(p_t(x, y), p'_{t-1}(x, y))
    P(x, t)    = sum_y p'_t(x, y)            (normalised here so that it sums to 1)
    c(t)       = -sum_x P(x, t) log P(x, t)

``fusion="min"`` is exactly that. ``fusion="poses"`` is the exact variant a network cannot give:
the target never moves, so a pose once ruled out stays ruled out; the kept pose set is
intersected over time and ``p'_t`` is the occupancy of the surviving poses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..observation import Observation
from .occupancy import ExactOccupancy, PoseTable, normalise

FUSIONS = ("min", "poses")


def column_distribution(p: np.ndarray) -> np.ndarray:
    """``P(x)``: column sums of a 2D distribution, normalised (zeros stay zeros)."""
    return normalise(np.asarray(p, dtype=float).sum(axis=0))


def entropy(P: np.ndarray) -> float:  # noqa: N803 - the paper's name
    """Shannon entropy (nats) of a 1D distribution; 0 log 0 = 0."""
    q = np.asarray(P, dtype=float)
    q = q[q > 0]
    return float(-(q * np.log(q)).sum())


@dataclass(frozen=True, eq=False)
class Belief:
    """Where the target may be, after some observations.

    Attributes
    ----------
    p : numpy.ndarray
        ``p_t``, the current observation's 2D occupancy (sums to 1, or all zero).
    fused : numpy.ndarray
        ``p'_t``, fused with the history.
    P : numpy.ndarray
        ``P(x, t)``, the 1D distribution over image columns (sums to 1).
    entropy : float
        ``c(t)``.
    alive : numpy.ndarray or None
        Pose-set fusion: which enumerated poses are still possible.
    fusion : str
        ``"min"`` or ``"poses"``.
    step : int
        Observations fused so far.
    """

    p: np.ndarray
    fused: np.ndarray
    P: np.ndarray  # noqa: N815 - the paper's name
    entropy: float
    alive: np.ndarray | None
    fusion: str
    step: int

    @classmethod
    def from_fused(cls, p: np.ndarray, fused: np.ndarray, alive: np.ndarray | None, fusion: str,
                   step: int) -> Belief:
        """Build a belief, deriving ``P`` and the entropy."""
        P = column_distribution(fused)  # noqa: N806
        return cls(p, fused, P, entropy(P), alive, fusion, step)


class Perception(Protocol):
    """Anything that turns an observation (and the previous belief) into a belief."""

    def update(self, obs: Observation, prior: Belief | None = None) -> Belief:
        """Fuse one observation into the belief."""
        ...


def fuse_min(p: np.ndarray, prior: np.ndarray | None) -> np.ndarray:
    """``min(p_t, p'_{t-1})``; if that leaves nothing (the history ruled out everything the
    current view allows), the current ``p_t`` alone."""
    if prior is None:
        return p
    fused = np.minimum(p, prior)
    return fused if fused.any() else p


def check_observation(obs: Observation) -> None:
    """Refuse what perception cannot use, naming the problem."""
    if obs.amodal_mask is not None:
        raise ValueError("perception got an observation that still carries the ground-truth "
                         "amodal mask; pass obs.without_truth()")
    h, w = obs.camera.height, obs.camera.width
    if obs.depth.shape != (h, w):
        raise ValueError(f"depth image is {obs.depth.shape[1]} x {obs.depth.shape[0]} but the "
                         f"camera is {w} x {h}")
    if obs.target_mask.shape != (h, w):
        raise ValueError(f"target mask is {obs.target_mask.shape[1]} x "
                         f"{obs.target_mask.shape[0]} but the camera is {w} x {h}")
    if obs.segmentation is not None and obs.segmentation.shape != (h, w):
        raise ValueError("segmentation does not match the camera's image size")
    if not np.isfinite(obs.depth).any():
        raise ValueError("depth image has no valid reading")


@dataclass
class ExactPerception:
    """Exact occupancy (pose enumeration) with min or pose-set fusion.

    Parameters
    ----------
    occupancy : ExactOccupancy
        The pose test and grid.
    fusion : {"min", "poses"}
        The paper's min-fusion, or the exact pose-set intersection.
    """

    occupancy: ExactOccupancy = ExactOccupancy()
    fusion: str = "min"

    def __post_init__(self) -> None:
        if self.fusion not in FUSIONS:
            raise ValueError(f"unknown fusion {self.fusion!r} (use {' or '.join(FUSIONS)})")

    def table(self, obs: Observation) -> PoseTable:
        """The pose table for this observation."""
        return self.occupancy.table(obs)

    def update(self, obs: Observation, prior: Belief | None = None,
               depth: np.ndarray | None = None,
               target_mask: np.ndarray | None = None) -> Belief:
        """Fuse an observation (or a predicted depth image and mask) into ``prior``."""
        if depth is None:
            check_observation(obs)
        table = self.table(obs)
        cons = self.occupancy.consistency(obs, table, depth, target_mask)
        return self.fuse(table, cons.keep, prior)

    def fuse(self, table: PoseTable, keep: np.ndarray, prior: Belief | None) -> Belief:
        """The belief after an observation that keeps the poses ``keep``."""
        step = 1 if prior is None else prior.step + 1
        p = normalise(table.occupancy(keep))
        if self.fusion == "poses":
            alive = keep if prior is None or prior.alive is None else keep & prior.alive
            if not alive.any():
                alive = keep  # the history contradicts the view: trust the view
            fused = p if alive is keep else normalise(table.occupancy(alive))
            return Belief.from_fused(p, fused, alive, "poses", step)
        fused = fuse_min(p, None if prior is None else prior.fused)
        return Belief.from_fused(p, fused, keep, "min", step)
