"""ENDGAME: REVEAL, with its last pushes tried on imagined scenes once the target is nearly
located.

REVEAL's value predicts a push through the pixels it moves, with nothing assumed behind them.
Early in a search that optimism is what points it at the bodies whose removal opens the most
(docs/foresight.md, "Exact predictions make REVEAL worse"). Late in a search it is what loses
it. Once a push has shown part of the target, the surviving poses are a few dozen grid poses
around the seen part, and many failed design searches reach that state with a way still open
(``benchmarks/condition_failures.py --list``), then lose it or spend the budget on pushes
that do not get the last bodies out of the way (docs/endgame.md). Two things stand in the way
there, and this policy changes both, only while at most ``poses`` poses survive:

* **The pushes offered.** REVEAL's blade goes in as deep as its lane is clear (three quarters
  of the body's seen width behind its front), which, with the target just behind the body,
  runs the blade into it; and a body pushed towards a wall stops a blade's width short of it,
  so that it can be pushed back, which can leave the last centimetres of the target hidden.
  In the endgame every push is also offered at each blade depth of ``end_insertions`` on its
  own, and going up to the wall (``end_margin``). REVEAL's loop rule holds for them too
  (``end_loops``): a push of the same bodies the same way as one already made from the same
  frame comes again only with its blade ``end_retry`` nearer the front, since a push that
  moved nothing says only that the way in at that depth is blocked.
* **The choice.** A whole scene imagined from the observation (the seen bodies completed
  behind their seen points, the target at a surviving pose:
  :class:`~laxray.policy.hypotheses.Imagination`) is nearly the true one when the target is
  nearly located, and FOSS can say what a push does there. The ``top`` best pushes of
  REVEAL's order (over the widened set, and REVEAL's own choice among the ordinary pushes) are
  each simulated on ``samples`` imagined scenes and scored by what follows on each: 1 when it
  reveals the target there, ``later`` when FOSS's planner (:func:`~laxray.sim.planner.plan`,
  ``depth`` pushes, ``budget`` simulated pushes) then finds a way that does, 0 otherwise.
  The push of highest mean score is taken when it beats REVEAL's own choice by ``margin`` or
  more; otherwise REVEAL's choice stands.

In the endgame two further kinds of push are offered and all of them scored (``end_sweep``,
``end_reach``): each row pushed all the way to its wall, and each push planned with the bodies
only as deep as they are seen, whose unseen backs the imagined scenes then judge.

With more poses alive the choice is REVEAL's. Unlike REVEAL's default, no target pose is kept
over a point the camera sees on a body (``solid``, :mod:`laxray.policy.solid`). The scenes
are drawn from a generator seeded per decision (``seed`` and the step), so seeded decisions
repeat exactly. The policy reads the observation only: FOSS serves as a model
(``sim.physics``, ``sim.planner``), never as the world.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..observation import Observation
from ..perception.belief import Belief, Perception
from ..render import target_pixels, visible_fraction
from ..scene import Scene
from ..sim.physics import push
from ..sim.planner import plan
from .actions import Action, BladeSpec, BodyView
from .base import Policy, register
from .hypotheses import StepSeeded, decision_scenes, fitted_poses, model_blade
from .pose_model import shipped_pose_model
from .reveal import Reveal, _moved
from .risk import RiskModel, shipped_risk_model


class Endgame(StepSeeded, Reveal):
    """REVEAL, with its last pushes widened and chosen on imagined scenes.

    Parameters
    ----------
    poses : int
        Most surviving poses at which the endgame is played (0: never; plain REVEAL).
    samples : int
        Scenes imagined per endgame decision.
    top : int
        Pushes of REVEAL's order scored there.
    later : float
        Score of an imagined scene that the push does not reveal but after which the planner
        finds a way that does (0: the reveal alone counts, and no planner runs).
    depth, budget : int
        Pushes and simulated pushes of that planner.
    margin : float
        How much higher than REVEAL's own choice a push must score to be taken instead.
    end_insertions : tuple of float
        Blade depths (multiples of the body's seen width behind its front) each offered on its
        own in the endgame; empty: REVEAL's ``insertions`` as REVEAL uses them.
    end_margin : float, optional
        Room left before the wall by the further pushes offered in the endgame (None: none
        offered beyond REVEAL's ``wall_margin``).
    score : bool
        Choose on imagined scenes. False: the widened pushes, chosen as REVEAL chooses (an
        ablation).
    end_loops : bool
        Keep the loop rule (``break_loops``) for the widened pushes too: none is offered that
        moves the same bodies the same way as a push made before from this state, unless its
        blade goes in shallower than every such push by ``end_retry`` (the default since
        2026-12-20). False (an ablation, the behaviour before): the rule keeps only REVEAL's
        own pushes out, and the widened set can offer the same push again at any blade depth
        or wall margin.
    end_retry : float, optional
        With ``end_loops``: how much nearer the shelf's front (metres) a widened push's blade
        must go in than every push of the same bodies the same way made before from this state
        for it to be offered again. A push that moved nothing says the way in at that depth is
        blocked (the blade could not get in, or the body met something at once); a shallower
        blade is another way in. None: no such push is offered again at any depth.
    early_retry : bool
        Offer those retries (a push that moved nothing, again with a shallower blade) before
        the endgame too, among REVEAL's own pushes (off: an option under trial).
    depth_factor : tuple of float
        Range of a body's depth as a multiple of its seen width
        (:class:`~laxray.policy.hypotheses.Imagination`).
    hidden : float
        Share of the imagined scenes in which a body the camera does not see (a box of the
        target's size) stands somewhere the current view leaves hidden.
    clearance : float or None
        Least gap (metres) between the imagined target and every imagined body
        (:class:`~laxray.policy.hypotheses.Imagination`); None lets them overlap by 2 mm.
    end_shortest : float or None
        The shortest widened push, metres (None: REVEAL's, 0.01). A body a few millimetres
        from the wall can still uncover the last tenth of a target partly seen behind it.
    end_wall_gap : float or None
        What the widened pushes up to the wall (``end_margin``) keep between the body's seen
        side and the wall (None: REVEAL's clearance from a seen point, 5 mm).
    fit : bool
        Once part of the target is seen, draw the imagined targets from poses fitted to the
        view within the surviving grid poses' cells
        (:func:`~laxray.policy.hypotheses.fitted_poses`), not from the grid poses (whose
        weights then no longer apply).
    gain : bool
        An imagined scene counts a push as revealing the target when its target gains there
        what the real one lacks (``success`` less the share the camera sees of it now), not
        when it ends at ``success`` visible: each scene's threshold is ``success`` plus how
        much more of its target it shows than the camera does (:meth:`thresholds`). The grid
        places a partly seen target only to within half a grid step, and at its grid pose an
        imagined target may show fully where the camera sees 89 % of it: every push then
        "reveals" it there. (``end_shortest``, ``end_wall_gap``, ``fit`` and ``gain`` are on
        by default since 2026-12-21 (5): docs/endgame.md, "A target partly seen".)
    stall : int
        Also play the endgame, whatever the number of poses alive, once this many pushes in a
        row have ruled out no pose (0: never). Such a search is going round pushes whose
        predicted reveal does not come true (REVEAL's prediction shows the empty shelf where
        something stands), and the imagined scenes, which simulate what the seen bodies do,
        are a second opinion.
    seed : int
        Seed of the scenes drawn (with the decision's step).
    blade : BladeSpec, optional
        The blade the pushes are simulated with.
    spare : bool
        When no push of REVEAL's own set is left (every body within the wall margin, or its
        pushes known to fail), offer the widened pushes of the endgame (every blade depth of
        ``end_insertions``, up to the wall: :meth:`end_options`) instead of ending the search
        (on by default since 2026-12-21 (3); a search that would have ended so is the only one
        it changes: docs/endgame.md, "Spare pushes").
    solid : bool
        No target pose over a point the camera sees on a body (REVEAL's ``solid``; on here by
        default since 2026-12-21, off in :class:`~laxray.policy.reveal.Reveal`): 0.03 to 0.16
        pushes fewer on the design scenes of nine conditions, with as many found (3,414 of
        3,600 against 3,416; docs/endgame.md).
    sweep : bool
        Also offer each row pushed all the way, until it is packed against its wall with a
        blade's width left (REVEAL's ``sweep``), and, unless another ``risk_model`` is given,
        rank with the risk model fitted on the searches that offer them
        (:data:`~laxray.policy.risk.SHIPPED_RISK_SWEEP`). The oracle's one push is often such
        a row bulldozed aside; tried on 2026-12-22 (3), it took 0.15 to 0.42 pushes fewer but
        found fewer targets on Table I's scenes, so it is off by default (docs/endgame.md,
        "Tried on 2026-12-22 (3): pushes all the way").
    end_sweep : bool
        In the endgame, also offer each row pushed all the way (REVEAL's ``sweep``: packed
        against its wall with a blade's width left), and score every such push on the imagined
        scenes, whatever its rank in REVEAL's order (none that would cover the visible target).
        A push is planned only as far as the seen points allow, with each body guessed as deep
        as it is wide; a body turned on the floor reaches back less than that at its sides,
        and the push that slides it past the target may be one that goes on past what it
        seemed to meet.
    end_reach : bool
        In the endgame, also offer every push planned with each body only as deep as the
        camera sees it (:func:`~laxray.policy.options.push_options`' ``back="seen"``: a seen
        point behind it does not stop it), and score every such push on the imagined scenes,
        whose bodies reach back by the depth prior (none that would cover the visible target).
        A body pushed into the hidden target stands against it, and the target's seen face
        then lies within the body's guessed depth, so that no push takes the body back the
        other way. (``end_sweep`` and ``end_reach`` are on by default since 2026-12-22 (4):
        docs/endgame.md, "Further pushes in the endgame".)
    **kwargs
        :class:`~laxray.policy.reveal.Reveal`'s other parameters.

    Attributes
    ----------
    last_offered : list of Action
        The pushes the last decision chose among, in REVEAL's order: its own pushes, and the
        widened ones too when it was played as the endgame (outside the endgame the first is
        the choice).
    last_scores : list of float
        The imagined scenes' mean score of each push scored in the last decision (empty
        outside the endgame; NaN for a push whose scoring stopped once it could no longer
        beat REVEAL's choice by ``margin``).
    """

    def __init__(self, poses: int = 64, samples: int = 16, top: int = 12, later: float = 0.5,
                 depth: int = 1, budget: int = 200, margin: float = 0.1,
                 end_insertions: tuple[float, ...] = (0.75, 0.5, 0.2),
                 end_margin: float | None = 0.0, score: bool = True, end_loops: bool = True,
                 end_retry: float | None = 0.005,
                 early_retry: bool = False,
                 depth_factor: tuple[float, float] = (0.7, 1.3), hidden: float = 0.0,
                 clearance: float | None = None, gain: bool = True, fit: bool = True,
                 end_shortest: float | None = 0.003, end_wall_gap: float | None = 0.0,
                 stall: int = 0,
                 seed: int = 0,
                 blade: BladeSpec | None = None, solid: bool = True, spare: bool = True,
                 sweep: bool = False,
                 end_sweep: bool = True, end_reach: bool = True, **kwargs) -> None:
        super().__init__(solid=solid, sweep=sweep, **kwargs)
        if poses < 0:
            raise ValueError(f"poses must be >= 0, got {poses}")
        if samples < 1 or top < 1:
            raise ValueError(f"samples and top must be at least 1, got {samples}, {top}")
        if not 0.0 <= later <= 1.0:
            raise ValueError(f"later must be in [0, 1], got {later}")
        if depth < 1 or budget < 1:
            raise ValueError(f"depth and budget must be at least 1, got {depth}, {budget}")
        if not margin >= 0.0:
            raise ValueError(f"margin must be >= 0, got {margin}")
        if any(not 0.0 < x <= 1.0 for x in end_insertions):
            raise ValueError(f"end_insertions must lie in (0, 1], got {end_insertions}")
        if end_margin is not None and not end_margin >= 0.0:
            raise ValueError(f"end_margin must be >= 0 or None, got {end_margin}")
        if end_retry is not None and not end_retry >= 0.0:
            raise ValueError(f"end_retry must be >= 0 or None, got {end_retry}")
        self.poses = int(poses)
        self.samples = int(samples)
        self.top = int(top)
        self.later = float(later)
        self.depth = int(depth)
        self.budget = int(budget)
        self.margin = float(margin)
        self.end_insertions = tuple(float(x) for x in end_insertions)
        self.end_margin = None if end_margin is None else float(end_margin)
        self.score = bool(score)
        self.end_loops = bool(end_loops)
        self.end_retry = None if end_retry is None else float(end_retry)
        self.early_retry = bool(early_retry)
        self.depth_factor = (float(depth_factor[0]), float(depth_factor[1]))
        if not 0.0 <= hidden <= 1.0:
            raise ValueError(f"hidden must be in [0, 1], got {hidden}")
        self.hidden = float(hidden)
        if clearance is not None and not clearance >= 0.0:
            raise ValueError(f"clearance must be >= 0 or None, got {clearance}")
        self.clearance = None if clearance is None else float(clearance)
        self.gain = bool(gain)
        self.fit = bool(fit)
        if end_shortest is not None and not end_shortest > 0.0:
            raise ValueError(f"end_shortest must be > 0 or None, got {end_shortest}")
        self.end_shortest = None if end_shortest is None else float(end_shortest)
        if end_wall_gap is not None and not end_wall_gap >= 0.0:
            raise ValueError(f"end_wall_gap must be >= 0 or None, got {end_wall_gap}")
        self.end_wall_gap = None if end_wall_gap is None else float(end_wall_gap)
        if stall < 0:
            raise ValueError(f"stall must be >= 0, got {stall}")
        self.stall = int(stall)
        self.seed = int(seed)
        self.end_sweep = bool(end_sweep)
        self.end_reach = bool(end_reach)
        self.spare = bool(spare)
        self._blade = model_blade(blade)
        self.name = "endgame"

    @property
    def risk_model(self) -> RiskModel:
        """The learned risk model: with ``sweep`` and equal pose weights, the one fitted on
        the searches that offer the pushes all the way, unless another was given."""
        if self._risk_model is None and self.sweep and not (self.learned_poses
                                                            and self.weighted_risk):
            self._risk_model = shipped_risk_model(sweep=True)
        return super().risk_model

    def _tracks_fruit(self) -> bool:
        return self.stall > 0 or super()._tracks_fruit()

    def _in_endgame(self, poses: np.ndarray) -> bool:
        """Whether this decision is played as the endgame: at most ``poses`` poses alive, or
        (with ``stall``) that many pushes in a row have ruled out none."""
        if not len(poses):
            return False
        return len(poses) <= self.poses or (self.stall > 0
                                            and self._fruitless_run >= self.stall)

    def reset(self, perception: Perception | None = None) -> None:
        """Start a new episode."""
        super().reset(perception)
        self._step = 0
        self.last_scores: list[float] = []
        self.last_offered: list[Action] = []

    def feasible(self, obs: Observation) -> tuple[list[BodyView], list[Action]]:
        """REVEAL's feasible pushes; with ``spare``, when none is left, the widened ones
        (:meth:`end_options`) in their place, whatever the number of poses alive."""
        views, actions = super().feasible(obs)
        if not actions and self.spare:
            actions = self.end_options(obs, views, [])
        return views, actions

    def end_options(self, obs: Observation, views: list[BodyView],
                    actions: list[Action], back: str = "width") -> list[Action]:
        """The pushes offered in the endgame beyond ``actions``: each blade depth of
        ``end_insertions`` on its own, each with REVEAL's ``wall_margin`` and ``end_margin``;
        none that repeats one of ``actions`` or is known to fail. ``back``:
        :func:`~laxray.policy.options.push_options`'."""
        # (wall margin, what is kept from the wall beyond it): REVEAL's, and up to the wall
        margins = [(self.wall_margin, None)] + (
            [] if self.end_margin is None else [(self.end_margin, self.end_wall_gap)])
        return self._new_pushes(views, actions, (
            a for ins in self._end_depths() for m, wc in margins
            for a in self.options(obs, views, insertions=ins, wall_margin=m,
                                  min_distance=self.end_shortest, wall_clearance=wc,
                                  back=back)))

    def _end_depths(self) -> list[tuple[float, ...]]:
        """The blade depths the endgame offers, each on its own (REVEAL's, all together, when
        ``end_insertions`` is empty)."""
        return [(x,) for x in self.end_insertions] or [self.insertions]

    def _new_pushes(self, views: list[BodyView], actions: list[Action],
                    pushes: Iterable[Action]) -> list[Action]:
        """``pushes`` less those that repeat one of ``actions`` (or one before them) or are
        known to fail, in order."""
        have = {_key(a) for a in actions}
        out = []
        for a in pushes:
            k = _key(a)
            if k not in have and not self._is_blocked(a, views):
                have.add(k)
                out.append(a)
        return out

    def sweeps(self, obs: Observation, views: list[BodyView],
               actions: list[Action]) -> list[Action]:
        """The rows pushed all the way (REVEAL's ``sweep`` pushes) at each blade depth of
        ``end_insertions``, less those among ``actions`` or known to fail."""
        def rows(ins: tuple[float, ...]) -> list[Action]:
            plain = {_key(a) for a in self.options(obs, views, insertions=ins, sweep=False)}
            return [a for a in self.options(obs, views, insertions=ins, sweep=True)
                    if _key(a) not in plain]

        return self._new_pushes(views, actions,
                                (a for ins in self._end_depths() for a in rows(ins)))

    def reaching(self, obs: Observation, views: list[BodyView],
                 actions: list[Action]) -> list[Action]:
        """The pushes planned with each body only as deep as it is seen (``back="seen"``), at
        each blade depth and wall margin of :meth:`end_options`, less those among ``actions``
        or known to fail."""
        return self.end_options(obs, views, actions, back="seen")

    def retries(self, obs: Observation, views: list[BodyView], actions: list[Action],
                made: list[Action] | None = None) -> list[Action]:
        """The widened pushes (:meth:`end_options`) that move the same bodies the same way as
        a push made before from this state, with the blade ``end_retry`` shallower than every
        such push (none without ``end_loops`` or ``end_retry``). ``made``: the pushes made
        from this state, when :meth:`made_here` has already found them."""
        if not self.end_loops or self.end_retry is None:
            return []
        if made is None:
            made = self.made_here(obs)
        if not made:
            return []
        keys = self.looped(obs, made)
        return [a for a in self.end_options(obs, views, actions)
                if _moved(a) in keys and not self._repeats(a, made)]

    def _repeats(self, a: Action, made: list[Action]) -> bool:
        """Whether ``a`` moves the same bodies the same way as a push of ``made`` and its
        blade goes in no shallower than all of them by ``end_retry``."""
        same = [m.start[1] for m in made if _moved(m) == _moved(a)]
        if not same:
            return False
        return self.end_retry is None or a.start[1] > min(same) - self.end_retry

    def imagine(self, obs: Observation, views: list[BodyView], poses: np.ndarray,
                weights: np.ndarray | None = None,
                hidden_poses: np.ndarray | None = None) -> list[Scene]:
        """The scenes a decision's pushes are scored on (:func:`~laxray.policy.hypotheses.
        decision_scenes`, ``samples`` of them, seeded by ``seed`` and the step): targets drawn
        from ``poses`` in proportion to ``weights``, a hidden body at one of ``hidden_poses``
        in a ``hidden`` share of them."""
        return decision_scenes(obs, views, poses, self.samples, self.seed, self._step,
                               self.depth_factor, weights, hidden_poses, self.hidden,
                               self.clearance)

    def scores(self, obs: Observation, views: list[BodyView], poses: np.ndarray,
               actions: list[Action], weights: np.ndarray | None = None,
               keep: int | None = None,
               hidden_poses: np.ndarray | None = None) -> np.ndarray:
        """Mean score of each push over the imagined scenes (the module's description), the
        targets drawn from ``poses`` in proportion to ``weights`` (default: uniformly); zeros
        when no scene could be imagined.

        ``keep``: the index of REVEAL's own choice. It is scored in full first, and every
        other push only as far as it can still score ``margin`` above it (the planner is not
        run on the remaining scenes of a push once that is out of reach): such a push gets
        NaN. Which push :meth:`choose` takes is the same as with every score in full.
        """
        scenes = self.imagine(obs, views, poses, weights, hidden_poses)
        out = np.zeros(len(actions))
        if not scenes:
            return out
        n = len(scenes)
        goal = self.thresholds(obs, scenes)
        # what each push leaves in each scene; True where it reveals the target
        after = [[push(s, None, a.direction, a.distance, blade=self._blade, start=a.start)[0]
                  for s in scenes] for a in actions]
        shown = np.array([[visible_fraction(x) >= goal[j] for j, x in enumerate(row)]
                          for row in after])
        plans: list[dict[tuple, bool]] = [{} for _ in scenes]  # per scene: layout -> a way

        def way(k: int, j: int) -> bool:
            key = tuple(b.position for b in after[k][j].bodies)  # pushes only translate
            if key not in plans[j]:
                plans[j][key] = goal[j] <= 1.0 and plan(
                    after[k][j], goal[j], self.depth, self.budget, blade=self._blade) is not None
            return plans[j][key]

        # the most each push can still add from scene j on: 1 per reveal, later per other
        rest = np.where(shown, 1.0, self.later)[:, ::-1].cumsum(axis=1)[:, ::-1]
        need = -np.inf
        for k in ([] if keep is None else [keep]) + [i for i in range(len(actions)) if i != keep]:
            total = 0.0
            for j in range(n):
                if shown[k, j]:
                    total += 1.0
                elif self.later > 0:
                    if way(k, j):
                        total += self.later
                    elif j + 1 < n and (total + rest[k, j + 1]) / n < need - 1e-9:
                        total = np.nan  # it cannot score margin above REVEAL's choice now
                        break
            out[k] = total / n
            if k == keep:
                need = out[k] + self.margin
        return out

    def thresholds(self, obs: Observation, scenes: list[Scene]) -> np.ndarray:
        """The visible share at which each imagined scene counts its target as revealed:
        ``success``, or with ``gain``, ``success`` plus the share of its target that scene
        shows beyond what the camera sees now (above 1 where it can never be reached)."""
        goal = np.full(len(scenes), self.success)
        if not self.gain:
            return goal
        seen = int(np.count_nonzero(obs.target_mask))
        for j, s in enumerate(scenes):
            visible, total = target_pixels(s)
            if total:
                goal[j] += (visible - seen) / total
        return goal

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """REVEAL's choice; with at most ``poses`` poses alive, the push of the widened set
        that scores best on the imagined scenes when it beats REVEAL's by ``margin``."""
        table, poses = self.surviving(obs, views)
        made = self.made_here(obs)  # once: the loop rule, the retries and the widened set
        actions = self.unlooped(obs, actions, made)
        endgame = self._in_endgame(poses)  # after unlooped: the run of fruitless pushes
        if self.early_retry and not endgame:
            actions = actions + self.retries(obs, views, actions, made)
        self._memo = {}  # the ordinary pushes' predictions and values serve both rankings
        try:
            ranked, order, _ = self.risk_order(obs, table, poses, actions, views)
            self._step += 1
            self.last_scores = []
            self.last_offered = [ranked[i][3] for i in order]
            if not ranked:
                return None
            choice = ranked[order[0]][3]  # REVEAL's
            if not endgame:
                return choice
            extra = self.end_options(obs, views, actions)
            far = self.sweeps(obs, views, actions + extra) if self.end_sweep else []
            if self.end_reach:
                far = far + self.reaching(obs, views, actions + extra + far)
            if self.end_loops:
                extra = [a for a in extra if not self._repeats(a, made)]
                far = [a for a in far if not self._repeats(a, made)]
            extra = extra + far
            if extra:
                ranked, order, _ = self.risk_order(obs, table, poses, actions + extra, views)
                self.last_offered = [ranked[i][3] for i in order]
        finally:
            self._memo = None
        head = [ranked[i][3] for i in order[: self.top]]
        if not self.score:
            return head[0]
        if choice not in head:
            head = [choice, *head[: self.top - 1]]
        # every one of the further pushes is scored, but none that would cover the visible
        # target (REVEAL's ranking has left those out of ``ranked``)
        kept = {r[3] for r in ranked}
        head = head + [a for a in far if a in kept and a not in head]
        weights = None if self._weights is None else self._weights[poses]
        targets = table.poses[poses]
        if self.fit and np.any(obs.target_mask):
            rng = np.random.default_rng([self.seed, self._step, 1])
            targets = fitted_poses(obs, targets, table.cells[poses], rng)
            weights = None
        mine = head.index(choice)
        # where a body could stand unseen: the poses the current view alone leaves open
        hidden = table.poses[np.flatnonzero(self._view_keep)] if self.hidden > 0 else None
        score = self.scores(obs, views, targets, head, weights, keep=mine,
                            hidden_poses=hidden)
        self.last_scores = score.tolist()
        best = int(np.argmax(np.nan_to_num(score, nan=-np.inf)))  # the first of equals
        if score[best] < score[mine] + self.margin:
            return choice
        return head[best]


def _key(a: Action) -> tuple:
    """What tells two pushes apart, to millimetres."""
    return (a.label, a.direction, round(a.distance, 3), round(a.start[0], 3),
            round(a.start[1], 3), a.group)


@register("endgame")
def _endgame(**kwargs) -> Policy:
    return Endgame(**kwargs)


#: The settings of ``endgame-sweep``: the rows pushed all the way too, with their risk model
#: (docs/endgame.md, "Tried on 2026-12-22 (3)").
SWEEP_SETTINGS = {"sweep": True, "end_sweep": False, "end_reach": False}
#: ``endgame-stops``: those, with the bodies the blade's plate sweeps along planned (carry)
#: and a push stopped short read as met by the hidden target (stop_poses): docs/endgame.md,
#: "Pushes stopped by the target, and what the blade's plate carries".
STOPS_SETTINGS = {**SWEEP_SETTINGS, "carry": True, "stop_poses": True}


def _named(name: str, settings: dict, kwargs: dict) -> Policy:
    """An Endgame with ``settings`` (``kwargs`` over them), registered as ``name``."""
    pol = Endgame(**{**settings, **kwargs})
    pol.name = name
    return pol


@register("endgame-sweep")
def _endgame_sweep(**kwargs) -> Policy:
    # fewer pushes, fewer targets on Table I's scenes; not the default
    return _named("endgame-sweep", SWEEP_SETTINGS, kwargs)


@register("endgame-stops")
def _endgame_stops(**kwargs) -> Policy:
    return _named("endgame-stops", STOPS_SETTINGS, kwargs)


@register("endgame-poses")
def _endgame_poses(**kwargs) -> Policy:
    # endgame-stops with learned pose weights (learned_poses; the model that also reads where
    # each pose stands, weights/pose-place.json, loaded once per process) in its values and
    # imagined scenes, ranked with the sweep's risk model on unweighted features
    # (weighted_risk off): docs/endgame.md, "Learned pose weights on endgame-stops"
    return _named("endgame-poses", {**STOPS_SETTINGS, "learned_poses": True,
                                    "weighted_risk": False,
                                    "pose_model": shipped_pose_model(place=True)}, kwargs)


@register("posterior")
def _posterior(**kwargs) -> Policy:
    # measured (docs/posterior.md) as endgame was before its default took ``solid``,
    # ``spare`` and the partly seen target's options
    return _named("posterior", {"learned_poses": True, "solid": False, "spare": False,
                                "end_shortest": None, "end_wall_gap": None, "fit": False,
                                "gain": False, "end_sweep": False, "end_reach": False}, kwargs)
