"""FORESIGHT: REVEAL's plan, vetted on whole scenes imagined from the observation.

REVEAL predicts a push through what the camera saw: the pushed bodies' pixels move, nothing is
assumed behind them. What that prediction cannot see is what loses most searches: a body run
into the hidden target, or packed against a wall, after which no push gets the target out
(docs/results.md, "What limits it"). FORESIGHT imagines what the camera cannot see and tries
the push there:

1. REVEAL ranks every push by ``V - risk P(lost)`` (its value over the horizon, less the
   learned risk).
2. ``samples`` whole scenes are drawn from the observation (:class:`~laxray.policy.hypotheses.
   Imagination`: bodies completed behind their seen points by a drawn depth, the target at a
   surviving pose).
3. Each of the ``top`` best-ranked pushes is simulated in FOSS on every scene. A scene is
   *lost* to the push when the push is stopped by the target or a wall and, afterwards, FOSS's
   breadth-first planner (:func:`~laxray.sim.planner.plan`, ``depth`` pushes, ``budget``
   simulated pushes) finds no way to reveal the target there, although it found one before.
4. The push of highest ``V - risk P(lost) - weight L`` is taken, ``L`` the share of the scenes
   it loses; the remaining pushes follow in REVEAL's order.

The scenes are drawn from a generator seeded per decision (``seed`` and the step), so seeded
decisions repeat exactly.
"""

from __future__ import annotations

import numpy as np

from ..observation import Observation
from ..perception.belief import Belief, Perception
from ..render import visible_fraction
from ..scene import Scene
from ..sim.physics import push
from ..sim.planner import plan
from .actions import Action, BladeSpec, BodyView
from .base import Policy, register
from .hypotheses import StepSeeded, decision_scenes, model_blade
from .reveal import Reveal


class Foresight(StepSeeded, Reveal):
    """REVEAL vetted on imagined scenes.

    Parameters
    ----------
    samples : int
        Scenes imagined per decision.
    top : int
        Best-ranked pushes vetted.
    weight : float
        Weight of the share of imagined scenes a push loses.
    depth, budget : int
        Pushes and simulated pushes of the planner that judges an imagined scene lost.
    depth_factor : tuple of float
        Range of a body's depth as a multiple of its seen width
        (:class:`~laxray.policy.hypotheses.Imagination`).
    seed : int
        Seed of the scenes drawn (with the decision's step).
    stops : tuple of str
        What must stop a push in an imagined scene for it to be judged (FOSS's ``stopped_by``).
    hit_weight : float
        Weight of the share of imagined scenes in which the target stops the push (lost or
        not): a body run into the target stands against it, and a physical target is pushed.
    max_checks : int
        Planner runs per decision after which no further scene is judged (what bounds its
        time): every push is judged on the same scenes.
    blade : BladeSpec, optional
        The blade the pushes are simulated with.
    **kwargs
        :class:`~laxray.policy.reveal.Reveal`'s parameters.
    """

    def __init__(self, samples: int = 16, top: int = 6, weight: float = 2.0, depth: int = 2,
                 budget: int = 400, depth_factor: tuple[float, float] = (0.7, 1.3),
                 seed: int = 0, stops: tuple[str, ...] = ("target", "wall"),
                 max_checks: int = 24, hit_weight: float = 0.0,
                 blade: BladeSpec | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        if samples < 1:
            raise ValueError(f"samples must be at least 1, got {samples}")
        if top < 1:
            raise ValueError(f"top must be at least 1, got {top}")
        if not weight >= 0.0:
            raise ValueError(f"weight must be >= 0, got {weight}")
        if depth < 1 or budget < 1:
            raise ValueError(f"depth and budget must be at least 1, got {depth}, {budget}")
        self.samples = int(samples)
        self.top = int(top)
        self.weight = float(weight)
        self.depth = int(depth)
        self.budget = int(budget)
        self.depth_factor = (float(depth_factor[0]), float(depth_factor[1]))
        self.seed = int(seed)
        self.stops = tuple(stops)
        self.max_checks = int(max_checks)
        self.hit_weight = float(hit_weight)
        self._blade = model_blade(blade)
        self.name = "foresight"

    def reset(self, perception: Perception | None = None) -> None:
        """Start a new episode."""
        super().reset(perception)
        self._step = 0
        self.last_losses: list[float] = []

    def _solvable(self, scene: Scene) -> bool:
        return plan(scene, self.success, self.depth, self.budget, blade=self._blade) is not None

    def losses(self, obs: Observation, views: list[BodyView], poses: np.ndarray,
               actions: list[Action], weights: np.ndarray | None = None,
               ) -> tuple[np.ndarray, np.ndarray]:
        """Share of the imagined scenes each push loses (see the module's description), and
        share in which the target stops it without being revealed; the imagined targets drawn
        from ``poses`` in proportion to ``weights`` (default: uniformly)."""
        scenes = decision_scenes(obs, views, poses, self.samples, self.seed, self._step,
                                 self.depth_factor, weights)
        lost = np.zeros(len(actions))
        hit = np.zeros(len(actions))
        if not scenes:
            return lost, hit
        alive_before: dict[int, bool] = {}
        checks, judged = 0, 0
        for j, s in enumerate(scenes):  # every push on the same scenes, until the checks run out
            if checks >= self.max_checks:
                break
            judged += 1
            for k, a in enumerate(actions):
                after, r = push(s, None, a.direction, a.distance, blade=self._blade,
                                start=a.start)
                if r.stopped_by not in self.stops or visible_fraction(after) >= self.success:
                    continue
                hit[k] += r.stopped_by == "target"
                checks += 1
                if self._solvable(after):
                    continue
                if j not in alive_before:
                    checks += 1
                    alive_before[j] = self._solvable(s)
                lost[k] += alive_before[j]
        return lost / judged, hit / judged

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """REVEAL's best push among its ``top``, less the share of imagined scenes it loses."""
        table, poses = self.surviving(obs, views)
        ranked, order, value = self.risk_order(obs, table, poses, self.unlooped(obs, actions),
                                               views)
        self._step += 1
        if not ranked:
            return None
        head = order[: self.top]
        weights = None if self._weights is None else self._weights[poses]
        lost, hit = self.losses(obs, views, table.poses[poses], [ranked[i][3] for i in head],
                                weights)
        self.last_losses = lost.tolist()
        score = value[head] - self.weight * lost - self.hit_weight * hit
        best = head[int(np.argmax(score))]  # first of equals: REVEAL's order
        return ranked[best][3]


@register("foresight")
def _foresight(**kwargs) -> Policy:
    return Foresight(**kwargs)
