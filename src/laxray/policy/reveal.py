"""REVEAL: the push most likely to reveal the target within a short horizon.

The paper's policies score a push by a proxy: the overlap of bodies with ``P(x)`` (DAR) or the
entropy of the predicted ``P`` (DER-n). This policy scores it by what the benchmark counts: the
probability that the target will be at least ``success`` visible.

* **Belief.** The exact pose set: the enumerated target poses consistent with every view so far
  (the target never moves, so a pose once ruled out stays out). Each surviving pose is equally
  likely.
* **Reveal probability of a push.** The depth image after the push is predicted as DER-n does
  (the body's pixels moved, nothing assumed behind it). For every surviving pose, the share of
  its pixels that would be seen in that image (target surface no deeper than the predicted
  depth); the push reveals the pose when that share reaches ``success``. ``R(a)`` is the share
  of surviving poses a push reveals.
* **Lookahead.** ``V(a) = R(a) + discount (1 - R(a)) V*(a)``, where ``V*`` is the best value
  one push later, over the poses ``a`` did not reveal, on the predicted image. With
  ``discount = 1`` that is the probability of finding the target within ``horizon`` pushes; a
  discount below 1 prefers finding it sooner, so that a good push now is not put off behind a
  push that merely keeps it available. Below the root only the ``beam`` pushes of highest
  ``R`` are expanded.
* **Pushes.** The paper's candidates and more (:func:`~laxray.policy.options.push_options`):
  a body touching another is pushed together with it, and every push is also offered at half
  its length. A push that would cover the visible part of the target more is never taken.

Ties (pushes that reveal no pose within the horizon) go to the larger expected visible share
of the surviving poses, then to the longer push.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..observation import Observation
from ..perception.belief import Belief, ExactPerception
from ..perception.occupancy import ExactOccupancy, PoseTable
from .actions import Action, BodyView, body_views, predict
from .base import Policy, register
from .dar import covers_target
from .options import push_options


@nb.njit(cache=True)
def _visible_shares(index, depth, start, poses, predicted, tol):
    """Share of each pose's pixels whose target surface is no deeper than ``predicted``."""
    out = np.zeros(poses.shape[0])
    for k in range(poses.shape[0]):
        i = poses[k]
        a = start[i]
        b = start[i + 1]
        if b <= a:
            continue
        seen = 0
        for j in range(a, b):
            if depth[j] <= predicted[index[j]] + tol:
                seen += 1
        out[k] = seen / (b - a)
    return out


class Reveal(Policy):
    """Maximise the probability of revealing the target within ``horizon`` pushes.

    Parameters
    ----------
    horizon : int
        Pushes looked ahead (>= 1).
    beam : int
        Pushes expanded below the root at each level.
    success : float
        Visible share of a pose that counts as revealed (the benchmark's 0.9).
    depth_tol : float
        Metres by which the target may lie behind the predicted surface and still be seen.
    discount : float
        Weight of a reveal one push later against one now, in (0, 1].
    chains, fractions, insertions
        Passed to :func:`~laxray.policy.options.push_options` (``chains=False`` plans one body
        per push, as the paper does; ``fractions=(1.0,)`` only the longest push;
        ``insertions=(0.5,)`` one blade depth).
    memory : bool
        Keep the poses consistent with *every* view so far (False: with the current view only).
    drop_shown : bool
        Drop the poses the current image would already show at least ``success`` of: the
        search loop stops once the target is found, so a policy asked for a push knows the
        target is not there.
    """

    def __init__(self, horizon: int = 2, beam: int = 6, success: float = 0.9,
                 depth_tol: float = 0.005, discount: float = 0.8, chains: bool = True,
                 fractions: tuple[float, ...] = (1.0, 0.5),
                 insertions: tuple[float, ...] = (0.5, 0.2), memory: bool = True,
                 drop_shown: bool = True) -> None:
        if horizon < 1:
            raise ValueError(f"horizon must be at least 1, got {horizon}")
        if beam < 1:
            raise ValueError(f"beam must be at least 1, got {beam}")
        if not 0.0 < discount <= 1.0:
            raise ValueError(f"discount must be in (0, 1], got {discount}")
        self.discount = float(discount)
        self.horizon = int(horizon)
        self.beam = int(beam)
        self.success = float(success)
        self.depth_tol = float(depth_tol)
        self.chains = chains
        self.fractions = tuple(fractions)
        self.insertions = tuple(insertions)
        self.memory = memory
        self.drop_shown = drop_shown
        self.name = "reveal" if horizon == 2 else f"reveal-{self.horizon}"
        self.reset()

    def reset(self, perception=None) -> None:
        """Start a new episode."""
        super().reset(perception)
        self._alive: np.ndarray | None = None

    def options(self, obs: Observation, views: list[BodyView]) -> list[Action]:
        """The widened push set."""
        return push_options(obs, views, max_group=3 if self.chains else 1,
                            fractions=self.fractions, insertions=self.insertions)

    def _occupancy(self) -> ExactOccupancy:
        perception = getattr(self, "perception", None)
        if isinstance(perception, ExactPerception):
            return perception.occupancy
        return ExactOccupancy()

    def surviving(self, obs: Observation) -> tuple[PoseTable, np.ndarray]:
        """The pose table and the indices of the poses consistent with every view so far."""
        occ = self._occupancy()
        table = occ.table(obs)
        keep = occ.consistency(obs, table).keep
        if not self.memory or self._alive is None or len(self._alive) != len(keep):
            alive = keep
        else:
            alive = self._alive & keep
            if not alive.any():  # the views contradict each other: trust the latest
                alive = keep
        # the target is not yet found (else the search would have stopped): a pose that this
        # very image would already show enough of is not where it is
        idx = np.flatnonzero(alive).astype(np.int64)
        shares = _visible_shares(table.index, table.depth, table.start, idx,
                                 np.ascontiguousarray(obs.depth, np.float32).ravel(),
                                 self.depth_tol)
        shown = shares >= self.success
        if self.drop_shown and shown.any() and not shown.all():
            alive[idx[shown]] = False
        self._alive = alive
        return table, np.flatnonzero(alive).astype(np.int64)

    def _scored(self, obs: Observation, table: PoseTable, poses: np.ndarray,
                actions: list[Action], views: list[BodyView],
                ) -> list[tuple[float, float, Action, Observation, np.ndarray]]:
        """``(R, expected share, action, prediction, revealed)`` per push, best first."""
        by_label = {v.label: v for v in views}
        out = []
        for a in actions:
            pred = predict(obs, a, by_label[a.label])
            if covers_target(obs, pred):
                continue
            shares = _visible_shares(table.index, table.depth, table.start, poses,
                                     np.ascontiguousarray(pred.depth, np.float32).ravel(),
                                     self.depth_tol)
            revealed = shares >= self.success
            r = float(revealed.mean()) if len(poses) else 0.0
            out.append((r, float(shares.mean()) if len(poses) else 0.0, a, pred, revealed))
        out.sort(key=lambda s: (-s[0], -s[1], -s[2].distance, s[2].label, s[2].direction))
        return out

    def _value(self, obs: Observation, table: PoseTable, poses: np.ndarray, depth: int) -> float:
        if len(poses) == 0:
            return 0.0
        views = body_views(obs)
        scored = self._scored(obs, table, poses, self.options(obs, views), views)
        if not scored:
            return 0.0
        if depth == 1:
            return scored[0][0]
        best = 0.0
        for r, _, _, pred, revealed in scored[: self.beam]:
            v = r + self.discount * (1.0 - r) * self._value(pred, table, poses[~revealed],
                                                            depth - 1)
            best = max(best, v)
            if best >= 1.0 - 1e-12:
                break
        return best

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """The first push of the plan most likely to reveal the target."""
        table, poses = self.surviving(obs)
        scored = self._scored(obs, table, poses, actions, views)
        if not scored:
            return None
        if self.horizon == 1:
            return scored[0][2]
        best, best_key = None, None
        for i, (r, soft, a, pred, revealed) in enumerate(scored):
            later = 0.0
            if r < 1.0 - 1e-12 and i < max(self.beam, 1) * 2:
                later = self._value(pred, table, poses[~revealed], self.horizon - 1)
            key = (r + self.discount * (1.0 - r) * later, r, soft)
            if best_key is None or key > best_key:
                best, best_key = a, key
        return best


@register("reveal")
def _reveal(**kwargs) -> Policy:
    return Reveal(**kwargs)


@register(r"reveal-(\d+)")
def _reveal_n(n: str, **kwargs) -> Policy:
    return Reveal(int(n), **kwargs)
