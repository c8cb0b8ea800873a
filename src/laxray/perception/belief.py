"""The belief over the target's location: fusion over time, the 1D distribution and its entropy.

The paper's equations (1)-(3)::

    p'_t(x, y) = min(p_t(x, y), p'_{t-1}(x, y))
    P(x, t)    = sum_y p'_t(x, y)
    c(t)       = -sum_x P(x, t) log P(x, t)

Each ``p_t`` sums to 1, so ``p'_t`` and ``P`` sum to at most 1: mass that a view rules out is
gone, not spread over what is left. That makes ``c(t)`` fall whenever a push reveals (or is
predicted to reveal) a place the target could have been, which is what DER-n minimises; a
renormalised ``P`` would instead make a push that empties the likeliest place look bad.
``Belief.P_normalised`` gives the distribution that sums to 1.

``fusion="min"`` is exactly that. ``fusion="poses"`` is the exact variant a network cannot give:
the target never moves, so a pose once ruled out stays ruled out; the kept pose set is
intersected over time and ``p'_t`` is the occupancy of the surviving poses, on the scale of the
first view (so that it, too, only loses mass).

Exact occupancy puts no mass on pixels that show the bare shelf at its own depth
(:func:`~laxray.perception.occupancy.bare_shelf_pixels`). The camera and the target do not
move, so a pixel once seen bare stays empty: min-fusion keeps its zero by itself, and pose-set
fusion takes the pixel-wise minimum with the previous ``p'`` for the same reason (a pixel an
earlier view showed bare is not filled again when a push hides it).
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
    """``-sum P log P`` (nats); 0 log 0 = 0. ``P`` need not sum to 1 (the paper's ``c(t)``)."""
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
        ``p'_t``, fused with the history (sums to at most 1).
    P : numpy.ndarray
        ``P(x, t)``, column sums of ``p'_t`` (sums to at most 1).
    entropy : float
        ``c(t) = -sum P log P``.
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
    scale: float = 1.0

    @classmethod
    def from_fused(cls, p: np.ndarray, fused: np.ndarray, alive: np.ndarray | None, fusion: str,
                   step: int, scale: float = 1.0) -> Belief:
        """Build a belief, deriving ``P`` and the entropy."""
        P = np.asarray(fused, dtype=float).sum(axis=0)  # noqa: N806
        return cls(p, fused, P, entropy(P), alive, fusion, step, scale)

    @property
    def P_normalised(self) -> np.ndarray:  # noqa: N802
        """``P`` rescaled to sum to 1."""
        return normalise(self.P)


class Perception(Protocol):
    """Anything that turns an observation (and the previous belief) into a belief."""

    def update(self, obs: Observation, prior: Belief | None = None) -> Belief:
        """Fuse one observation into the belief."""
        ...

    def update_many(self, observations: list[Observation], prior: Belief | None,
                    ) -> list[Belief]:
        """Fuse each of several predicted observations into the same ``prior``."""
        ...


def fuse_min(p: np.ndarray, prior: np.ndarray | None, fallback: bool = True) -> np.ndarray:
    """``min(p_t, p'_{t-1})``.

    If that leaves nothing (the history ruled out everything the current view allows) and
    ``fallback`` is set, the current ``p_t`` alone: a real view cannot be wrong about the
    target's absence everywhere. For a *predicted* view pass ``fallback=False``: a prediction
    that empties every remaining place means the target will be seen, and the empty ``p'``
    (entropy 0) says so.
    """
    if prior is None:
        return p
    fused = np.minimum(p, prior)
    return fused if (fused.any() or not fallback) else p


def check_observation(obs: Observation, target_visible: bool | None = None,
                      allow_missing: bool = False) -> None:
    """Refuse what perception cannot use, naming the problem.

    ``target_visible=True`` says the caller knows the target is in view (e.g. from a colour
    detector): an empty target mask is then an error rather than "hidden". NaN depth (no
    reading) is an error unless ``allow_missing``, when it counts as unknown.
    """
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
    finite = np.isfinite(obs.depth)
    if not finite.any():
        raise ValueError("depth image has no valid reading")
    if np.isinf(obs.depth).any() or (obs.depth[finite] <= 0).any():
        raise ValueError("depth image has infinite, zero or negative values (use NaN for "
                         "pixels without a reading)")
    if not allow_missing and not finite.all():
        raise ValueError(f"depth image has {int((~finite).sum())} NaN pixels (no reading); "
                         "allow missing readings to treat them as unknown")
    if obs.target_mask.dtype != bool:
        raise ValueError(f"target mask must be boolean, got {obs.target_mask.dtype}")
    if target_visible and not obs.target_mask.any():
        raise ValueError("the target is said to be visible but its mask is empty")


@dataclass
class ExactPerception:
    """Exact occupancy (pose enumeration) with min or pose-set fusion.

    Parameters
    ----------
    occupancy : ExactOccupancy
        The pose test and grid.
    fusion : {"min", "poses"}
        The paper's min-fusion, or the exact pose-set intersection.
    allow_missing : bool
        Accept NaN depth pixels (no reading) as unknown instead of refusing the image.
    """

    occupancy: ExactOccupancy = ExactOccupancy()
    fusion: str = "min"
    allow_missing: bool = False
    name = "exact"

    def __post_init__(self) -> None:
        if self.fusion not in FUSIONS:
            raise ValueError(f"unknown fusion {self.fusion!r} (use {' or '.join(FUSIONS)})")

    def table(self, obs: Observation) -> PoseTable:
        """The pose table for this observation."""
        return self.occupancy.table(obs)

    def update(self, obs: Observation, prior: Belief | None = None,
               depth: np.ndarray | None = None, target_mask: np.ndarray | None = None,
               target_visible: bool | None = None) -> Belief:
        """Fuse an observation (or a predicted depth image and mask) into ``prior``.

        With ``depth`` given the view is a prediction: the history is never reset by it (see
        :func:`fuse_min`).
        """
        predicted = depth is not None
        if not predicted:
            check_observation(obs, target_visible, self.allow_missing)
        table = self.table(obs)
        cons = self.occupancy.consistency(obs, table, depth, target_mask)
        return self.fuse(table, cons.keep, prior, predicted,
                         self.occupancy.bare(obs, depth, target_mask))

    def update_many(self, observations: list[Observation], prior: Belief | None,
                    ) -> list[Belief]:
        """Fuse each of several *predicted* observations into the same ``prior``."""
        return [self.update(o, prior, depth=o.depth, target_mask=o.target_mask)
                for o in observations]

    def fuse(self, table: PoseTable, keep: np.ndarray, prior: Belief | None,
             predicted: bool = False, bare: np.ndarray | None = None) -> Belief:
        """The belief after an observation that keeps the poses ``keep`` and shows the bare
        shelf on the pixels ``bare`` (None: none)."""
        step = 1 if prior is None else prior.step + 1
        raw = table.occupancy(keep, bare)
        total = float(raw.sum())
        p = raw / total if total > 0 else raw
        if self.fusion == "poses":
            fresh = prior is None or prior.alive is None
            alive = keep if fresh else keep & prior.alive
            scale = total if fresh else prior.scale
            if (not alive.any() and not predicted) or scale <= 0:
                alive, scale, fresh = keep, total, True  # the history contradicts the view
            fused = raw if alive is keep else table.occupancy(alive, bare)
            fused = fused / scale if scale > 0 else fused
            if not fresh and bare is not None:
                fused = np.minimum(fused, prior.fused)  # pixels seen bare before stay empty
            return Belief.from_fused(p, fused, alive, "poses", step, scale)
        fused = fuse_min(p, None if prior is None else prior.fused, fallback=not predicted)
        return Belief.from_fused(p, fused, keep, "min", step)
