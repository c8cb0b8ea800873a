"""Whole scenes imagined from one observation: what a policy may plan on in FOSS.

A camera shows the front of each body and none of its back, and none of the target. A
hypothesis completes the view: every segmented body becomes a convex prism spanning its seen
points and reaching back behind them by a drawn depth, and the target stands at a pose drawn
from the poses still consistent with every view. Nothing here reads the true scene; the
hypotheses are only as good as the observation and the depth prior.

* **Bodies.** The footprint is the convex hull of the seen points' floor projections and the
  same points moved back into the shelf by ``s``, so that the body is ``D`` deep from its
  nearest seen point, ``D = f w`` for its seen width ``w`` and a factor ``f`` drawn uniformly
  from ``depth_factor`` (the default ``(0.7, 1.3)`` holds a square cuboid or a cylinder, which
  are as deep as they are wide, and bodies up to a third deeper or shallower than that). A
  body's back never runs into a body behind it or the target: ``s`` is halved until it clears.
  Its height is that of its highest seen point.
* **Target.** A pose drawn uniformly from the surviving poses (a box of the target's size),
  redrawn when it overlaps a seen body.
* **Not imagined.** Bodies the camera does not see at all.
* **A partly seen target** (:func:`fitted_poses`). A grid pose stands for every target within
  half a grid step of it (``PoseTable.cells``), so the grid places a target part of which the
  camera sees only that well: at its grid pose the imagined target may show pixels the camera
  sees as something else, or show fully where the camera sees 89 % of it, and then every push
  "reveals" it there. :func:`fitted_poses` searches the surviving poses' cells for poses whose
  mask agrees with the view exactly, to draw the imagined targets from instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..geometry import box_vertices, convex_hull, gap
from ..observation import Observation
from ..perception.occupancy import pose_disagreement
from ..scene import Body, Scene
from ..sim.physics import Blade
from .actions import BladeSpec, BodyView


class StepSeeded:
    """Mixin of the policies whose imagined scenes are seeded by the decision count
    (``self._step``, set by their ``reset``): it keeps the count in the episode state
    (:meth:`laxray.policy.base.Policy.episode_state`). Put it before the policy class."""

    _step: int

    def episode_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The policy's episode state, and the decision count (``step``)."""
        meta, arrays = super().episode_state()  # type: ignore[misc]
        meta["step"] = int(self._step)
        return meta, arrays

    def restore_episode(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """The policy's own restore, and the decision count."""
        super().restore_episode(meta, arrays)  # type: ignore[misc]
        self._step = int(meta.get("step", 0))


#: Grid (metres) the seen points are snapped to before their hull is taken.
SNAP = 0.002


def seen_outline(view: BodyView) -> tuple[np.ndarray, float, float]:
    """The floor projection of a body's seen points, reduced: ``(points, y_front, height)``.

    ``points`` are the distinct seen points snapped to :data:`SNAP`, as ``(n, 2)``.
    """
    xy = np.unique(np.round(view.points[:, :2] / SNAP).astype(np.int64), axis=0) * SNAP
    return xy.astype(np.float64), float(xy[:, 1].min()), float(view.points[:, 2].max())


def simplified(hull: np.ndarray, max_vertices: int) -> np.ndarray:
    """A convex polygon with at most ``max_vertices`` vertices: the vertex whose triangle with
    its neighbours has the least area is dropped, until few enough are left."""
    h = [tuple(p) for p in hull]
    while len(h) > max(max_vertices, 3):
        n = len(h)
        areas = [abs((h[i][0] - h[i - 1][0]) * (h[(i + 1) % n][1] - h[i - 1][1])
                     - (h[(i + 1) % n][0] - h[i - 1][0]) * (h[i][1] - h[i - 1][1]))
                 for i in range(n)]
        del h[int(np.argmin(areas))]
    return np.array(h, dtype=np.float64)


#: Depth (metres) given to a body whose seen points span no area (seen as a line or a point).
SLIVER = 0.004


def _hull(xy: np.ndarray, s: float, max_vertices: int = 8) -> np.ndarray:
    """The convex footprint of ``xy`` and of ``xy`` moved ``s`` into the shelf; where that
    spans no area (a body seen as a line or a point), ``xy`` with a :data:`SLIVER` of depth
    (and a sliver of width where it is a line into the shelf)."""
    pts = xy if s <= 0 else np.concatenate([xy, xy + np.array([0.0, s])])
    hull = simplified(convex_hull(np.ascontiguousarray(pts)), max_vertices)
    for shifts in ([(0.0, SLIVER)], [(0.0, SLIVER), (SLIVER, 0.0)]):
        if len(hull) >= 3:
            break
        grown = np.concatenate([pts] + [pts + np.array(d) for d in shifts])
        hull = simplified(convex_hull(np.ascontiguousarray(grown)), max_vertices)
    return hull


def _clear(hull: np.ndarray, others: list[np.ndarray], tol: float) -> bool:
    return all(gap(hull, 0.0, o, 0.0) > -tol for o in others)


class Imagination:
    """Draws whole scenes consistent with one observation.

    Parameters
    ----------
    obs : Observation
        The current view (its camera, shelf and target size are the scenes').
    views : list of BodyView
        Its segmented bodies.
    depth_factor : tuple of float
        Range of a body's depth as a multiple of its seen width.
    tol : float
        Overlap (metres) tolerated between imagined footprints.
    clearance : float or None
        Least gap (metres) kept between the target and every imagined body, the seen fronts
        included. None tolerates ``tol`` of overlap there as well.
    """

    def __init__(self, obs: Observation, views: list[BodyView],
                 depth_factor: tuple[float, float] = (0.7, 1.3), tol: float = 0.002,
                 clearance: float | None = None) -> None:
        lo, hi = depth_factor
        if not 0.0 < lo <= hi:
            raise ValueError(f"depth_factor must be a range 0 < low <= high, got {depth_factor}")
        self.obs = obs
        self.depth_factor = (float(lo), float(hi))
        self.tol = float(tol)
        self.clearance = None if clearance is None else float(clearance)
        seen = [v for v in views if len(v.points) >= 3]
        self.outlines = [seen_outline(v) for v in seen]
        self.labels = [v.label for v in seen]
        self.widths = [max(v.width, 0.01) for v in seen]
        self.fronts = [_hull(xy, 0.0) for xy, _, _ in self.outlines]
        self.target_id = max(self.labels, default=0) + 1

    def target_footprint(self, pose: np.ndarray) -> np.ndarray:
        """The target's footprint at pose ``(x, y, yaw)``."""
        sx, sy, _ = self.obs.target_size
        return box_vertices((float(pose[0]), float(pose[1])), (sx, sy), float(pose[2]))

    def scene(self, pose: np.ndarray, rng: np.random.Generator,
              hidden: np.ndarray | None = None) -> Scene | None:
        """One scene with the target at ``pose`` and body depths drawn from ``rng``; None when
        the pose overlaps a seen body. ``hidden``: a pose ``(x, y, yaw)`` at which a body the
        camera does not see stands (a box of the target's size), left out where it overlaps
        the target or a seen body."""
        target = self.target_footprint(pose)
        ttol = self.tol if self.clearance is None else -self.clearance  # at the target
        if not _clear(target, self.fronts, ttol):
            return None
        lo, hi = self.depth_factor
        factors = rng.uniform(lo, hi, len(self.outlines))
        # deepest first: a body's back is kept clear of the bodies behind it and the target
        order = sorted(range(len(self.outlines)), key=lambda i: -self.outlines[i][1])

        def fits(hull: np.ndarray, others: list[np.ndarray]) -> bool:
            return _clear(hull, [target], ttol) and _clear(hull, others, self.tol)

        placed: list[np.ndarray] = []  # the imagined footprints besides the target's
        extra = None
        if hidden is not None:
            extra = self.target_footprint(hidden)
            if fits(extra, self.fronts):
                placed.append(extra)
            else:
                extra = None
        hulls: dict[int, np.ndarray] = {}
        for i in order:
            xy, y_front, _ = self.outlines[i]
            seen_depth = float(xy[:, 1].max()) - y_front
            s = max(factors[i] * self.widths[i] - seen_depth, 0.0)
            hull = _hull(xy, s)
            while s > 0.002 and not fits(hull, placed):
                s *= 0.5
                hull = _hull(xy, s)
            if s <= 0.002:
                hull = self.fronts[i]
            hulls[i] = hull
            placed.append(hull)
        bodies = []
        for i, (_, _, height) in enumerate(self.outlines):
            hull = hulls[i]
            bodies.append(Body(self.labels[i], "prism", max(height, 0.01),
                               footprint=tuple((float(x), float(y)) for x, y in hull)))
        sx, sy, th = self.obs.target_size
        if extra is not None:
            bodies.append(Body(self.target_id + 1, "box", float(th),
                               center=(float(hidden[0]), float(hidden[1])),
                               size=(float(sx), float(sy)), yaw=float(hidden[2])))
        bodies.append(Body(self.target_id, "box", float(th), center=(float(pose[0]),
                                                                     float(pose[1])),
                           size=(float(sx), float(sy)), yaw=float(pose[2])))
        return Scene(self.obs.shelf, self.obs.camera, tuple(bodies), self.target_id)

    def scenes(self, poses: np.ndarray, n: int, rng: np.random.Generator,
               tries: int = 3, weights: np.ndarray | None = None,
               hidden: np.ndarray | None = None, hidden_share: float = 0.0) -> list[Scene]:
        """Up to ``n`` scenes, targets drawn from ``poses`` (``(k, 3)``) with replacement
        (each draw tried ``tries`` times), uniformly or in proportion to ``weights``; in a
        ``hidden_share`` of them, a body the camera does not see stands at a pose drawn from
        ``hidden`` (the poses at which a box of the target's size would not be seen now)."""
        out: list[Scene] = []
        if len(poses) == 0:
            return out
        p = None
        total = 0.0 if weights is None else float(np.sum(weights))
        if total > 0:
            p = np.asarray(weights, dtype=float) / total
        for _ in range(n):
            for _ in range(tries):
                k = rng.integers(len(poses)) if p is None else rng.choice(len(poses), p=p)
                h = None
                if hidden is not None and len(hidden) and hidden_share > 0 \
                        and rng.random() < hidden_share:
                    h = hidden[rng.integers(len(hidden))]
                s = self.scene(poses[k], rng, h)
                if s is not None:
                    out.append(s)
                    break
        return out


def fitted_poses(obs: Observation, poses: np.ndarray, cells: np.ndarray,
                 rng: np.random.Generator, draws: int = 16, keep: int = 32, rounds: int = 3,
                 tol: float = 0.02) -> np.ndarray:
    """Target poses near ``poses`` (within twice their cells) that agree with a view in which
    part of the target is seen.

    ``draws`` poses are drawn uniformly in each pose's cell (``cells``: half extents in x, y and
    yaw, :attr:`~laxray.perception.occupancy.PoseTable.cells`), beside the grid pose itself;
    the ``keep`` that disagree least with the view
    (:func:`~laxray.perception.occupancy.pose_disagreement`: the share of the pose's pixels
    where the camera would see the target and sees something else, plus the share of the seen
    target pixels it does not cover) are each drawn again ``draws // 2`` times within half the
    last spread of it, ``rounds`` times. Returns the kept poses that disagree by at most
    ``tol`` more than the best, as ``(m, 3)``, best first; ``poses`` unchanged when the view
    shows none of the target.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not len(poses) or not np.any(obs.target_mask):
        return poses
    cells = np.asarray(cells, dtype=float).reshape(-1, 3)
    jitter = rng.uniform(-1.0, 1.0, (len(poses), draws, 3)) * cells[:, None, :]
    cand = np.concatenate([poses, (poses[:, None, :] + jitter).reshape(-1, 3)])
    spread = np.concatenate([cells, np.repeat(cells, draws, axis=0)])
    violations, missing = pose_disagreement(obs, cand)
    bad = violations + missing
    per = max(draws // 2, 1)  # draws around each kept pose in a round
    for _ in range(rounds):
        best = np.argsort(bad, kind="stable")[:keep]
        cand, spread, bad = cand[best], 0.5 * spread[best], bad[best]
        more = cand[:, None, :] + rng.uniform(-1.0, 1.0, (len(cand), per, 3)) \
            * spread[:, None, :]
        more = more.reshape(-1, 3)
        v, m = pose_disagreement(obs, more)
        cand = np.concatenate([cand, more])
        spread = np.concatenate([spread, np.repeat(spread, per, axis=0)])
        bad = np.concatenate([bad, v + m])
    best = np.argsort(bad, kind="stable")[:keep]
    cand, bad = cand[best], bad[best]
    return cand[bad <= bad[0] + tol]


def model_blade(spec: BladeSpec | None = None) -> Blade:
    """FOSS's blade for pushes simulated on imagined scenes: the one the policy plans with."""
    spec = spec or BladeSpec()
    return Blade(thickness=spec.thickness, height=spec.height, z=spec.z)


def decision_scenes(obs: Observation, views: list[BodyView], poses: np.ndarray, n: int,
                    seed: int, step: int, depth_factor: tuple[float, float] = (0.7, 1.3),
                    weights: np.ndarray | None = None, hidden: np.ndarray | None = None,
                    hidden_share: float = 0.0,
                    clearance: float | None = None) -> list[Scene]:
    """Up to ``n`` scenes imagined for one decision (:meth:`Imagination.scenes`), from a
    generator seeded by ``seed`` and the decision's ``step``, so that a seeded search repeats
    exactly; ``clearance`` is :class:`Imagination`'s."""
    rng = np.random.default_rng([seed, step])
    im = Imagination(obs, views, depth_factor, clearance=clearance)
    return im.scenes(poses, n, rng, weights=weights, hidden=hidden, hidden_share=hidden_share)
