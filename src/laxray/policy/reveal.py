"""REVEAL: the push most likely to reveal the target within a short horizon.

The paper's policies score a push by a proxy: the overlap of bodies with ``P(x)`` (DAR) or the
entropy of the predicted ``P`` (DER-n). This policy scores it by what the benchmark counts: the
probability that the target will be at least ``success`` visible.

* **Belief.** The exact pose set: the enumerated target poses consistent with every view so far
  (the target never moves, so a pose once ruled out stays out). Each surviving pose is
  equally likely.
* **Reveal probability of a push.** The depth image after the push is predicted as DER-n does
  (the bodies' pixels moved, nothing assumed behind them). For every surviving pose, the share
  of its pixels that would be seen in that image (target surface no deeper than the predicted
  depth); the push reveals the pose when that share reaches ``success``. ``R(a)`` is the share
  of surviving poses a push reveals.
* **Lookahead.** ``V(a) = R(a) + discount (1 - R(a)) V*(a)``, where ``V*`` is the best value
  one push later, over the poses ``a`` did not reveal, on the predicted image. With
  ``discount = 1`` that is the probability of finding the target within ``horizon`` pushes; a
  discount below 1 prefers finding it sooner, so that a good push now is not put off behind a
  push that merely keeps it available. Below the root only the ``beam`` pushes of highest
  ``R`` are expanded.
* **Pushes.** The paper's candidates and more (:func:`~laxray.policy.options.push_options`):
  a body touching another is pushed together with it (up to three bodies), the blade goes in
  less deep where a neighbour blocks its usual way in, and a body pushed towards a wall stops
  a blade's width (plus clearances, 0.02 m) short of it, so that it can be pushed back. A push
  that would cover the visible part of the target more is taken only when no other is left.

Ties (pushes that reveal no pose within the horizon) go to the larger expected visible share
of the surviving poses, then to the longer push. Three further ideas are options, off by
default because they did no better on the benchmark (docs/results.md): shorter pushes
(``fractions``), pushes all the way to the wall (``sweep``) and counting poses a push would
run into as not revealed (``collisions``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..observation import Observation
from ..perception.belief import Belief, ExactPerception, Perception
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


@nb.njit(cache=True)
def _collisions(poses, candidates, half_x, half_y, seg):
    """Which candidate poses' footprints meet one of the horizontal segments ``(y, x0, x1)``."""
    out = np.zeros(candidates.shape[0], dtype=np.bool_)
    reach = (half_x * half_x + half_y * half_y) ** 0.5
    for k in range(candidates.shape[0]):
        i = candidates[k]
        px = poses[i, 0]
        py = poses[i, 1]
        c = np.cos(poses[i, 2])
        s = np.sin(poses[i, 2])
        for m in range(seg.shape[0]):
            dy = seg[m, 0] - py
            if abs(dy) > reach or seg[m, 2] < px - reach or seg[m, 1] > px + reach:
                continue
            # the footprint's chord along this line: |c dx + s dy| <= a and |-s dx + c dy| <= b
            lo, hi = -np.inf, np.inf
            if abs(c) > 1e-12:
                u0, u1 = (-half_x - s * dy) / c, (half_x - s * dy) / c
                lo, hi = max(lo, min(u0, u1)), min(hi, max(u0, u1))
            elif abs(s * dy) > half_x:
                continue
            if abs(s) > 1e-12:
                w0, w1 = (c * dy - half_y) / s, (c * dy + half_y) / s
                lo, hi = max(lo, min(w0, w1)), min(hi, max(w0, w1))
            elif abs(c * dy) > half_y:
                continue
            if lo <= hi and lo <= seg[m, 2] - px and hi >= seg[m, 1] - px:
                out[k] = True
                break
    return out


def swept_segments(points: np.ndarray, shift: float, max_z: float,
                   bin_size: float = 0.005) -> np.ndarray:
    """Horizontal segments ``(y, x0, x1)`` that points sweep when moved ``shift`` along x.

    Points above ``max_z`` pass over the target and are left out; the rest are binned by depth
    ``y``, and each bin sweeps from its leftmost to its rightmost point, extended by the move.
    """
    pts = points[points[:, 2] <= max_z]
    if len(pts) == 0 or shift == 0:
        return np.zeros((0, 3))
    bins = np.floor(pts[:, 1] / bin_size).astype(np.int64)
    order = np.argsort(bins, kind="stable")
    bins, pts = bins[order], pts[order]
    starts = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    lo = np.minimum.reduceat(pts[:, 0], starts)
    hi = np.maximum.reduceat(pts[:, 0], starts)
    y = np.add.reduceat(pts[:, 1], starts) / np.diff(np.r_[starts, len(pts)])
    if shift > 0:
        hi = hi + shift
    else:
        lo = lo + shift
    return np.stack([y, lo, hi], axis=1)


def push_sweep(obs: Observation, action: Action, views: dict[int, BodyView],
               blade_thickness: float = 0.01) -> np.ndarray:
    """What a planned push sweeps through: the blade plate from the open front to its tip,
    and the seen points of every body it moves, as segments ``(y, x0, x1)``."""
    members = [action.label, *action.group]
    each = ([action.sign * abs(v) for v in action.shifts] if action.shifts
            else [action.body_shift] * len(members))
    segs = [swept_segments(views[m].points, d, obs.target_size[2])
            for m, d in zip(members, each, strict=True) if m in views]
    t2 = blade_thickness / 2
    x, travel = action.start[0], action.sign * action.distance
    ys = np.arange(0.0, action.start[1], 0.005)
    lo, hi = min(x, x + travel) - t2, max(x, x + travel) + t2
    segs.append(np.stack([ys, np.full_like(ys, lo), np.full_like(ys, hi)], axis=1))
    return np.concatenate(segs)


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
    chains, fractions, insertions, sweep, wall_margin
        Passed to :func:`~laxray.policy.options.push_options` (``chains=False`` plans one body
        per push, as the paper does; ``fractions=(1.0, 0.5)`` also offers every push at half
        its length; ``insertions=(0.5,)`` one blade depth).
    memory : bool
        Keep the poses consistent with *every* view so far (False: with the current view only).
    collisions : bool
        Count a pose as not revealed by a push that would run into it (the blade or a pushed
        body sweeping through the pose's footprint): the prediction's "nothing behind" is wrong
        exactly there.
    last_resort : bool
        When every push would cover more of the visible target, take the best of them instead
        of ending the search.
    """

    def __init__(self, horizon: int = 2, beam: int = 6, success: float = 0.9,
                 depth_tol: float = 0.005, discount: float = 0.8, chains: bool = True,
                 fractions: tuple[float, ...] = (1.0,),
                 insertions: tuple[float, ...] = (0.5, 0.2), memory: bool = True,
                 collisions: bool = False, sweep: bool = False, wall_margin: float = 0.02,
                 last_resort: bool = True) -> None:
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
        self.collisions = collisions
        self.sweep = sweep
        self.wall_margin = float(wall_margin)
        self.last_resort = last_resort
        self.name = "reveal" if horizon == 2 else f"reveal-{self.horizon}"
        self.reset()

    def reset(self, perception: Perception | None = None) -> None:
        """Start a new episode."""
        super().reset(perception)
        self._alive: np.ndarray | None = None

    def options(self, obs: Observation, views: list[BodyView]) -> list[Action]:
        """The widened push set."""
        return push_options(obs, views, max_group=3 if self.chains else 1,
                            fractions=self.fractions, insertions=self.insertions,
                            sweep=self.sweep, wall_margin=self.wall_margin)

    def _occupancy(self) -> ExactOccupancy:
        if isinstance(self.perception, ExactPerception):
            return self.perception.occupancy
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
        self._alive = alive
        return table, np.flatnonzero(alive).astype(np.int64)

    def _scored(self, obs: Observation, table: PoseTable, poses: np.ndarray,
                actions: list[Action], views: list[BodyView], fallback: bool = False,
                ) -> list[tuple[float, float, Action, Observation, np.ndarray]]:
        """``(R, expected share, action, prediction, revealed)`` per push, best first.

        Pushes that would cover the visible target more are left out; with ``fallback`` they
        are what is returned when every push would.
        """
        by_label = {v.label: v for v in views}
        out, covering = [], []
        for a in actions:
            pred = predict(obs, a, by_label[a.label])
            if covers_target(obs, pred):
                if fallback:
                    covering.append((a, pred))
                continue
            out.append(self._score(obs, table, poses, a, pred, by_label))
        if not out:
            out = [self._score(obs, table, poses, a, pred, by_label) for a, pred in covering]
        out.sort(key=lambda s: (-s[0], -s[1], -s[2].distance, s[2].label, s[2].direction))
        return out

    def _score(self, obs: Observation, table: PoseTable, poses: np.ndarray, a: Action,
               pred: Observation, by_label: dict[int, BodyView],
               ) -> tuple[float, float, Action, Observation, np.ndarray]:
        """``(R, expected share, action, prediction, revealed)`` of one predicted push."""
        shares = _visible_shares(table.index, table.depth, table.start, poses,
                                 np.ascontiguousarray(pred.depth, np.float32).ravel(),
                                 self.depth_tol)
        revealed = shares >= self.success
        if self.collisions and len(poses):
            # a target standing in the push's way would stop it: not revealed so
            hit = _collisions(table.poses, poses, obs.target_size[0] / 2,
                              obs.target_size[1] / 2, push_sweep(obs, a, by_label))
            revealed &= ~hit
        r = float(revealed.mean()) if len(poses) else 0.0
        return r, float(shares.mean()) if len(poses) else 0.0, a, pred, revealed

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
        # with last_resort, when every push would hide more of the target, take the best of
        # them rather than give up (it may open the way for the next)
        scored = self._scored(obs, table, poses, actions, views, fallback=self.last_resort)
        if not scored:
            return None
        if self.horizon == 1:
            return scored[0][2]
        best, best_key = None, None
        for i, (r, soft, a, pred, revealed) in enumerate(scored):
            later = 0.0
            if r < 1.0 - 1e-12 and i < 2 * self.beam:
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
