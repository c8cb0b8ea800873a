"""REVEAL: the push most likely to reveal the target within a short horizon.

The paper's policies score a push by a proxy: the overlap of bodies with ``P(x)`` (DAR) or the
entropy of the predicted ``P`` (DER-n). This policy scores it by what the benchmark counts: the
probability that the target will be at least ``success`` visible.

* **Belief.** The exact pose set: the enumerated target poses consistent with every view so far
  (the target never moves, so a pose once ruled out stays out). Each surviving pose is
  equally likely. A non-square target is enumerated at the square's rotation step
  (``turn_step``), so that every pose can be ruled out by what is seen (docs/robustness.md).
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
  a body touching another is pushed together with it (up to three bodies), the blade's tip
  goes in three quarters of the body's seen width behind its front (past its centre, so that
  a round or turned body meets the blade's face, not its tip: in the MuJoCo world a body
  touched at the tip slips past it, docs/worlds.md), less deep where a neighbour blocks
  that way in, and a body pushed towards a wall stops
  a blade's width (plus clearances, 0.02 m) short of it, so that it can be pushed back. A push
  that would cover the visible part of the target more is taken only when no other is left.
* **Risk.** The prediction cannot see a push run a body into the hidden target or jam it
  against a wall, after which nothing reveals the target; a learned model
  (:class:`~laxray.policy.risk.RiskModel`, fitted on oracle-labelled FOSS searches by
  ``laxray train-risk``) gives the chance ``P(lost)`` of that from what the observation shows
  of the push. Of the ``risk_top`` pushes of highest ``V``, the one of highest
  ``V - risk P(lost)`` is taken.
* **Loops.** A push that moves the same bodies the same way as one made earlier in the episode,
  while the surviving poses are still those it was made with and the layout is about the same,
  is not made again while another is left (``break_loops``): it ruled out nothing, and the
  search would go round the same loop until its budget is spent (docs/robustness.md, "Loops").

Ties (pushes that reveal no pose within the horizon) go to the larger expected visible share of
the surviving poses, then to the longer push. Three further ideas are options, off by default
because they did no better on the benchmark (docs/results.md): shorter pushes (``fractions``),
pushes all the way to the wall (``sweep``), counting poses a push would run into as not
revealed (``collisions``; with ``solid_sweep`` each pushed body sweeping the columns below all
its seen points, also flat with ``solid``: docs/endgame.md), pushes shortened where the blade's
plate would sweep a seen body along (``plate``) and a memory that lets the target have moved a
grid step (``memory_slack``). A background memory (``background_memory``:
:class:`~laxray.policy.memory.BackgroundMemory`, the depth earlier frames saw behind what
stands at a pixel now, used for the pixels a predicted push vacates instead of the empty shelf)
is also off: it makes the predictions right where a surface was seen, but on design seeds (7
and 13, 6 and 8 occluders, 200 episodes) ``held-out-shapes`` went from 186 to 184 found and
``paper`` from 196 to 194 (``python benchmarks/condition_failures.py --conditions
held-out-shapes --set background_memory=true``; ``python benchmarks/reveal_variants.py --world
foss --seeds 7 13 --counts 6 8 --scenes 50 --variant '{}' --variant '{"background_memory":
true}'``; docs/robustness.md, held-out paragraph). So are two answers to the search shuttling a
body back and forth: predicting a push already made from the same layout by the frame it gave
(``experience``) and valuing the lookahead's last level less the learned risk
(``lookahead_risk``): on the design seeds of ``aspect-3:1``, ``aspect-4:1`` and
``held-out-shapes`` they find within three scenes of the default (docs/robustness.md, "Tried on
the wide targets"). So is a prior over the target's poses (``pose_prior``:
:func:`~laxray.policy.pose_prior.pose_weights`, a pose less likely where a seen body probably
reaches back to it): on the four design seeds of nine conditions it found four fewer of 3,600
targets in FOSS and three more of 200 in MuJoCo (docs/robustness.md). So is a memory of the
bodies a push left short of its plan (``stops``: :class:`~laxray.policy.stops.StopMemory`),
which found 387 and 371 where the default found 387 and 373 on the design seeds of ``paper``
and ``held-out-shapes`` (docs/endgame.md, "Tried on 2026-12-19 (2)"). So are learned pose
weights (``learned_poses``: :class:`~laxray.policy.pose_model.PoseModel`, how the view hides
each pose, fitted on FOSS searches whose target is known), which the policy ``posterior`` uses:
about a fifth of a push fewer in every condition, a few targets fewer off the paper's scenes
(docs/posterior.md). So is what a seen point says about the floor below it
(:mod:`laxray.policy.solid`): no pose over a point the camera sees on a body (``solid``; about
half the poses a first view leaves open) and a push's vacated pixels predicted to show the
columns of the bodies it leaves (``solid_fill``). ``solid`` takes 0.03 to 0.16 pushes fewer on
the design scenes of all nine conditions and finds as many targets (and 197 of 200 against 194
in MuJoCo), so :class:`~laxray.policy.endgame.Endgame`, the default policy, has it on; here it
stays off, so that ``reveal`` is as measured (docs/endgame.md, "``solid`` on by default").
"""

from __future__ import annotations

import os
from dataclasses import replace
from typing import Any

import numba as nb
import numpy as np

from ..observation import Observation
from ..perception.belief import Belief, ExactPerception, Perception
from ..perception.occupancy import ExactOccupancy, PoseTable, pose_table, turn_matched
from .actions import Action, BodyView, _rays, body_views, predict
from .base import Policy, register
from .dar import covers_target
from .experience import Experience, same_layout
from .memory import BackgroundMemory, advance, in_boxes, swept_boxes
from .options import push_options
from .pose_model import PoseModel, shipped_pose_model
from .pose_prior import pose_weights
from .risk import RiskModel, push_features, shipped_risk_model, shipped_shown_model
from .solid import Columns, floor_points, inside_seen
from .stops import StopMemory, grid_step, standing, touching_poses
from .sweeps import _collisions, push_sweep


@nb.njit(cache=True)
def _visible_shares(index, depth, start, poses, predicted, tol, seen):
    """Share of each pose's pixels whose target surface is no deeper than ``predicted``, or
    where ``seen`` (flat bool: the frame shows the target there; empty: nowhere) is set."""
    out = np.zeros(poses.shape[0])
    use = seen.shape[0] > 0
    for k in range(poses.shape[0]):
        i = poses[k]
        a = start[i]
        b = start[i + 1]
        if b <= a:
            continue
        count = 0
        for j in range(a, b):
            if depth[j] <= predicted[index[j]] + tol or (use and seen[index[j]]):
                count += 1
        out[k] = count / (b - a)
    return out


#: ``seen`` of :func:`_visible_shares` that marks no pixel.
_NOWHERE = np.zeros(0, dtype=np.bool_)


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
    chains, fractions, insertions, sweep, wall_margin, sweep_margin
        Passed to :func:`~laxray.policy.options.push_options` (``chains=False`` plans one body
        per push, as the paper does; ``fractions=(1.0, 0.5)`` also offers every push at half
        its length; ``insertions=(0.5,)`` one blade depth, the paper's centre depth).
    memory : bool
        Keep the poses consistent with *every* view so far (False: with the current view only).
    plate : bool
        Shorten pushes so the blade's plate stops short of the seen bodies it would sweep
        along (:func:`~laxray.policy.options.push_options`).
    carry : bool
        Predict what the blade's plate sweeps along: the seen bodies in front of the blade's
        tip on the side a push goes move with it from where the plate meets them, and a push
        that would take one of them into the wall's margin or another body is shortened
        (``push_options``' ``carry``; off: an option under trial).
    stop_poses : bool
        Read a push left clearly short of its plan as met by the hidden target: while the
        bodies it stopped stand where they stopped, and while none of the target is seen, the
        poses are narrowed to those touching one of them (or the blade's plate) on the side it
        went (:func:`~laxray.policy.stops.touching_poses`), unless
        none of them is left open (a hidden body, or the blade meeting the body later than
        planned, stops a push too; the views then rule those poses out, and all are used
        again). Off: an option under trial.
    stop_for : int, optional
        With ``stop_poses``: for how many decisions after the last stop the poses are narrowed
        so (None: as long as the stopped bodies stand there). A stop by something else (a
        body turning or dragging in a physical world) narrows them wrongly, and the poses
        beside a stopped body may stay hidden behind it.
    chain_hold : float, optional
        Plan a chain only where it holds together: the ``hold`` of
        :func:`~laxray.policy.options.push_options` (0.5: the next body's seen centre within
        half the two half-depths of the pushing body's; None: wherever bodies touch).
    chain_apart : str
        What becomes of a chain that would come apart: the ``apart`` of
        :func:`~laxray.policy.options.push_options` (``"drop"``: not planned; ``"leave"``:
        the same push, planned to carry only the members before the cut).
    memory_slack : int
        Grid steps (across and into the shelf, any rotation) by which the remembered poses are
        grown before each new view is applied: a target nudged by a push, which FOSS never does
        but a physical world may, stays in the belief. 0: the strict memory.
    collisions : bool
        Count a pose as not revealed by a push that would run into it (the blade or a pushed
        body sweeping through the pose's footprint): the prediction's "nothing behind" is wrong
        exactly there.
    solid_sweep : bool
        With ``collisions``: a pushed body sweeps the columns below all its seen points (the
        bodies are upright extrusions on the floor), not only the points below the target's
        height.
    last_resort : bool
        When every push would cover more of the visible target, take the best of them instead
        of ending the search.
    risk : float
        Weight of the learned chance that a push loses the search
        (:class:`~laxray.policy.risk.RiskModel`): of the ``risk_top`` pushes of highest value,
        the one of highest ``value - risk * P(lost)`` is taken. 0 ranks by value alone.
    turn_step : bool
        Enumerate the target's poses at the rotation step a square target gets
        (:func:`~laxray.perception.occupancy.turn_matched`: twice the grid's rotations for a
        non-square footprint, whose period is a half turn), so that every pose keeps a core
        and can be ruled out by what is seen; a cube's grid is unchanged. False: the
        perception's grid as it is.
    background_memory : bool
        Predict a push's vacated pixels with what earlier frames of the episode saw there
        (:class:`~laxray.policy.memory.BackgroundMemory`: per pixel, the depth last seen
        behind what stands there now, dropped where a push since swept; carried through the
        lookahead's predicted pushes), the empty shelf only where nothing was seen. False: the
        empty shelf everywhere (the paper's assumption).
    memory_sweep : bool
        With ``background_memory``, a push's prediction does not use what is remembered inside
        the floor rectangles it sweeps (:func:`~laxray.policy.memory.swept_boxes`): a hidden
        body standing in the push's way is carried along, not left behind.
    memory_obstacles : bool
        With ``background_memory``, the remembered body surfaces stop pushes and blades as
        seen points do (``extra`` of :func:`~laxray.policy.options.push_options`), in the
        current frame's pushes (not in the lookahead's).
    experience : bool
        Predict a push already made from the layout the current frame shows by the frame that
        followed it (:class:`~laxray.policy.experience.Experience`), not by the empty-shelf
        guess, wherever the lookahead meets that layout: a push whose prediction proved wrong
        is not expected to reveal again what it did not reveal.
    lookahead_risk : bool
        At the lookahead's last level, value a predicted frame by its best push less that
        push's learned risk (as the root chooses), not by the best push's reveal alone: a push
        is not worth making for a continuation the policy would then decline as too risky.
    seen_target : bool
        Count a pose's pixel as seen wherever the frame (or a push's predicted frame) shows the
        target there, whatever the pose's depth at it: the grid pose nearest the true one may
        stand a centimetre behind the seen target surface, and its seen pixels then fail the
        depth test. False: the depth test alone. (The risk model's ``visible_now`` feature
        keeps the depth test, as it was fitted.)
    blade_pad : float
        Passed to :func:`~laxray.policy.options.push_options`: metres the blade keeps from the
        pushed body's seen side beyond the clearance.
    edge_margin : float
        Passed to :func:`~laxray.policy.options.push_options`: further room left before the
        wall where the side of a body pushed towards it is not seen as its silhouette.
    edge_pad : float
        Passed to :func:`~laxray.policy.options.push_options`: added to ``blade_pad`` where the
        blade goes in beside a side of the body that is not seen as its silhouette.
    max_group : int
        Most bodies one chain push moves (with ``chains``): a row of more touching bodies is
        not pushed from its end.
    break_loops : bool
        A push made earlier in the episode is not made again (the same bodies moved the same
        way) while the surviving poses are still those it was made with, from about the same
        layout (:func:`~laxray.policy.experience.same_layout` with ``share`` = ``loop_share``),
        and while another push is left. Such a push ruled out no pose, and neither did any
        push since: the search decides from the frame and the poses, so back in that state it
        would make the same push and go round the same loop until its budget is spent
        (docs/robustness.md, "Loops").
    fruitless : {None, "label", "bodies"}
        After a push that ruled out no pose, offer no push of its body (``"label"``) or of
        any body it was planned to move (``"bodies"``) until a push rules out a pose again,
        while another push is left. A push whose predicted reveal did not come true was
        stopped short of it by something the frame does not show (a body behind, often), and
        pushing the same body back or on is predicted by the same illusion (docs/endgame.md,
        "Tried on 2026-12-20 (6)"). None: off (an option under trial).
    fruitless_after : int
        With ``fruitless``: bar the bodies only once this many pushes in a row have ruled out
        no pose.
    solid : bool
        Rule out every pose that would put the target over a point the camera sees on a body
        (:func:`~laxray.policy.solid.inside_seen`): bodies stand on the floor, so the floor
        below a seen point is taken, and the tops the camera sees mark whole footprints.
    solid_margin : float
        With ``solid``: metres the target's footprint is shrunk by on every side for that
        test (mixed pixels at the target's edge, depth noise).
    solid_support : int
        With ``solid``: a seen point counts only where at least this many of the nine 2 mm
        floor cells around it hold one (:func:`~laxray.policy.solid.floor_points`); 1: every
        point.
    solid_fill : bool
        Predict the pixels a push vacates as showing the columns below the seen points of
        the bodies it does not move (:class:`~laxray.policy.solid.Columns`), where there are
        any, instead of the empty shelf: a tall body seen over the one pushed away is seen
        below that, too.
    pose_prior : bool
        Weigh the surviving poses by the chance that no seen body reaches back to them
        (:func:`~laxray.policy.pose_prior.pose_weights`: a body is about as deep as it is
        wide, and the target cannot stand inside it), instead of taking them as equally
        likely, in every reveal share.
    prior_depth, prior_floor : tuple of float, float
        With ``pose_prior``: the range of a body's depth as a multiple of its seen width, and
        the weight of a pose a seen body surely reaches.
    stops : bool
        Keep every body a push left clearly short of its plan (something unseen stopped it:
        the hidden target, a hidden body, a wall met sooner than its seen extent said), and
        offer no push that would move it further the same way while it stands where it
        stopped (:class:`~laxray.policy.stops.StopMemory`): such a push is stopped again and
        spends the budget on nothing. False: only a push from about the same place, whose
        body barely moved, is not offered again (the base policy's rule).
    learned_poses : bool
        Weigh the surviving poses by the learned pose model
        (:class:`~laxray.policy.pose_model.PoseModel`: how the view hides each pose, fitted on
        FOSS searches whose target is known) instead of taking them as equally likely, in
        every reveal share of the value (it takes the place of ``pose_prior``).
    weighted_risk : bool, optional
        Weigh the risk model's pose shares (``hit_seen``, ``hit_guess``, ``visible_now``) by
        the pose weights as well (default: with ``learned_poses``). With both and no
        ``risk_model`` given, the risk model is the one fitted so
        (:func:`~laxray.policy.risk.shipped_risk_model`).
    pose_temper : float
        With ``learned_poses``: the power, in (0, 1], the learned weights are raised to (1: as
        fitted; less flattens them).
    pose_model : PoseModel or path, optional
        The pose model (default: the shipped one, loaded when first needed).
    risk_top : int
        Pushes re-ranked by risk.
    risk_model : RiskModel or path, optional
        The model (default: the shipped one, loaded when first needed).
    shown : float
        Re-rank the ``risk_top`` pushes by ``(1 - shown) * value + shown * P(shown) - risk *
        P(lost)``, where ``P(shown)`` is a learned chance that the push itself reveals the
        target (``shown_model``, fitted by ``laxray train-risk --label shown`` on the same
        features). 0 (the default): the value alone; 1: ``P(shown)`` in its place.
    shown_model : RiskModel or path, optional
        That model (default: the shipped ``weights/shown.json``, loaded when first needed).
    """

    #: With ``break_loops``: the share of pixels (read in both frames) that may differ by more
    #: than 1 cm for two frames to show about the same layout (a body pushed away and back
    #: stands a few millimetres from where it stood).
    loop_share = 0.05

    def __init__(self, horizon: int = 2, beam: int = 6, success: float = 0.9,
                 depth_tol: float = 0.005, discount: float = 0.8, chains: bool = True,
                 fractions: tuple[float, ...] = (1.0,),
                 insertions: tuple[float, ...] = (0.75, 0.5, 0.2), memory: bool = True,
                 collisions: bool = False, solid_sweep: bool = False,
                 sweep: bool = False, wall_margin: float = 0.02, sweep_margin: float = 0.0,
                 last_resort: bool = True, risk: float = 2.0, risk_top: int = 6,
                 memory_slack: int = 0, plate: bool = False, chain_hold: float | None = None,
                 chain_apart: str = "drop", turn_step: bool = True,
                 background_memory: bool = False, memory_sweep: bool = True,
                 memory_obstacles: bool = False, experience: bool = False,
                 lookahead_risk: bool = False, seen_target: bool = False,
                 blade_pad: float = 0.0, break_loops: bool = True,
                 edge_margin: float = 0.0, edge_pad: float = 0.0, max_group: int = 3,
                 fruitless: str | None = None, fruitless_after: int = 1,
                 solid: bool = False, solid_margin: float = 0.005, solid_support: int = 1,
                 solid_fill: bool = False,
                 pose_prior: bool = False, prior_depth: tuple[float, float] = (0.7, 1.3),
                 prior_floor: float = 0.1, stops: bool = False, learned_poses: bool = False,
                 weighted_risk: bool | None = None, pose_temper: float = 1.0,
                 pose_model: PoseModel | str | os.PathLike | None = None,
                 risk_model: RiskModel | str | os.PathLike | None = None,
                 shown: float = 0.0,
                 shown_model: RiskModel | str | os.PathLike | None = None,
                 carry: bool = False, stop_poses: bool = False,
                 stop_for: int | None = None) -> None:
        if horizon < 1:
            raise ValueError(f"horizon must be at least 1, got {horizon}")
        if beam < 1:
            raise ValueError(f"beam must be at least 1, got {beam}")
        if not 0.0 < discount <= 1.0:
            raise ValueError(f"discount must be in (0, 1], got {discount}")
        if not risk >= 0.0:
            raise ValueError(f"risk must be >= 0, got {risk}")
        if risk_top < 1:
            raise ValueError(f"risk_top must be at least 1, got {risk_top}")
        if max_group < 1:
            raise ValueError(f"max_group must be at least 1, got {max_group}")
        self.risk = float(risk)
        self.risk_top = int(risk_top)
        self._risk_model = (RiskModel.load(risk_model) if isinstance(risk_model, str | os.PathLike)
                            else risk_model)
        if not 0.0 <= shown <= 1.0:
            raise ValueError(f"shown must be in [0, 1], got {shown}")
        self.shown = float(shown)
        self._shown_model = (RiskModel.load(shown_model)
                             if isinstance(shown_model, str | os.PathLike) else shown_model)
        self.discount = float(discount)
        self.horizon = int(horizon)
        self.beam = int(beam)
        self.success = float(success)
        self.depth_tol = float(depth_tol)
        self.chains = chains
        self.fractions = tuple(fractions)
        self.insertions = tuple(insertions)
        self.memory = memory
        self.memory_slack = int(memory_slack)
        self.plate = bool(plate)
        self.carry = bool(carry)
        self.stop_poses = bool(stop_poses)
        if stop_for is not None and stop_for < 1:
            raise ValueError(f"stop_for must be at least 1 or None, got {stop_for}")
        self.stop_for = None if stop_for is None else int(stop_for)
        self.chain_hold = None if chain_hold is None else float(chain_hold)
        if chain_apart not in ("drop", "leave"):
            raise ValueError(f"chain_apart must be 'drop' or 'leave', got {chain_apart!r}")
        self.chain_apart = chain_apart
        self.turn_step = bool(turn_step)
        self.background_memory = bool(background_memory)
        self.memory_sweep = bool(memory_sweep)
        self.memory_obstacles = bool(memory_obstacles)
        self._memory = BackgroundMemory(tol=0.01)
        self.experience = bool(experience)
        self.lookahead_risk = bool(lookahead_risk)
        self.seen_target = bool(seen_target)
        self.blade_pad = float(blade_pad)
        self.break_loops = bool(break_loops)
        self.edge_margin = float(edge_margin)
        self.edge_pad = float(edge_pad)
        self.max_group = int(max_group)
        if fruitless not in (None, "label", "bodies"):
            raise ValueError(f"fruitless must be None, 'label' or 'bodies', got {fruitless!r}")
        self.fruitless = fruitless
        if fruitless_after < 1:
            raise ValueError(f"fruitless_after must be at least 1, got {fruitless_after}")
        self.fruitless_after = int(fruitless_after)
        if not 0.0 < prior_depth[0] <= prior_depth[1]:
            raise ValueError(f"prior_depth must be a range 0 < low <= high, got {prior_depth}")
        if not 0.0 <= prior_floor <= 1.0:
            raise ValueError(f"prior_floor must be in [0, 1], got {prior_floor}")
        if solid_margin < 0:
            raise ValueError(f"solid_margin must be >= 0, got {solid_margin}")
        self.solid = bool(solid)
        self.solid_margin = float(solid_margin)
        if solid_support < 1:
            raise ValueError(f"solid_support must be at least 1, got {solid_support}")
        self.solid_support = int(solid_support)
        self.solid_fill = bool(solid_fill)
        self.pose_prior = bool(pose_prior)
        self.prior_depth = (float(prior_depth[0]), float(prior_depth[1]))
        self.prior_floor = float(prior_floor)
        self.stop_memory = bool(stops)
        self.learned_poses = bool(learned_poses)
        self.weighted_risk = bool(learned_poses if weighted_risk is None else weighted_risk)
        if not 0.0 < pose_temper <= 1.0:
            raise ValueError(f"pose_temper must be in (0, 1], got {pose_temper}")
        self.pose_temper = float(pose_temper)
        self._pose_model = (PoseModel.load(pose_model) if isinstance(pose_model, str | os.PathLike)
                            else pose_model)
        self._weights: np.ndarray | None = None
        self._experience = Experience()
        self.collisions = collisions
        self.solid_sweep = bool(solid_sweep)
        self.sweep = sweep
        self.sweep_margin = float(sweep_margin)
        self.wall_margin = float(wall_margin)
        self.last_resort = last_resort
        self.name = "reveal" if horizon == 2 else f"reveal-{self.horizon}"
        self.reset()

    @property
    def risk_model(self) -> RiskModel:
        """The learned risk model (the shipped one for this policy's pose weights unless
        another was given)."""
        if self._risk_model is None:
            self._risk_model = shipped_risk_model(self.learned_poses and self.weighted_risk)
        return self._risk_model

    @property
    def shown_model(self) -> RiskModel:
        """The learned chance that a push reveals the target (the shipped one unless another
        was given)."""
        if self._shown_model is None:
            self._shown_model = shipped_shown_model()
        return self._shown_model

    @property
    def pose_model(self) -> PoseModel:
        """The learned pose model (the shipped one unless another was given)."""
        if self._pose_model is None:
            self._pose_model = shipped_pose_model()
        return self._pose_model

    def reset(self, perception: Perception | None = None) -> None:
        """Start a new episode."""
        super().reset(perception)
        self._alive: np.ndarray | None = None
        self._stop_leads = StopMemory() if self.stop_poses else None
        self._memory.reset()
        self._columns: dict[int, tuple[Observation, Columns]] = {}  # frame id: its columns
        self._experience.reset()
        self._swept: tuple[np.ndarray, tuple[int, ...]] | None = None  # the last push's
        self._behind: tuple[Observation, np.ndarray] | None = None  # the frame, its memory
        self._states: list[tuple[np.ndarray, np.ndarray, Action]] = []  # frame, poses, push
        self._state: tuple[np.ndarray, np.ndarray] | None = None  # the current decision's
        # with ``fruitless``: the poses alive when the last push was chosen, that push, and
        # the bodies left out since the last push that ruled out a pose
        self._fruit: tuple[np.ndarray, Action] | None = None
        self._barred: set[int] = set()
        self._fruitless_run = 0  # pushes in a row that ruled out no pose
        # what :meth:`ranked` worked out per push, kept while a subclass ranks several sets
        # of pushes from one frame (None: nothing kept)
        self._memo: dict | None = None

    def episode_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """:meth:`Policy.episode_state`, and the poses that survived every view so far
        (``alive``) and, with ``break_loops``, the states pushes were made from
        (``loop_depth``, ``loop_alive`` and ``meta["loops"]``, the pushes), and with
        ``fruitless`` the poses alive when the last push was chosen (``fruit_alive``), that
        push (``meta["fruit_push"]``), the bodies barred (``meta["barred"]``) and how many pushes
        in a row ruled out no pose (``meta["fruitless_run"]``).

        Raises
        ------
        ValueError
            With ``background_memory`` or ``experience``, which keep whole frames and the
            bodies seen in them.
        """
        if self.background_memory or self.experience:
            raise ValueError(f"{self.name} with background_memory or experience keeps frames "
                             "that cannot be saved between calls")
        meta, arrays = super().episode_state()
        if self._alive is not None:
            arrays["alive"] = np.asarray(self._alive, bool)
        if self._states:
            arrays["loop_depth"] = np.stack([d for d, _, _ in self._states])
            arrays["loop_alive"] = np.stack([live for _, live, _ in self._states])
            meta["loops"] = [a.to_dict() for _, _, a in self._states]
        if self._fruit is not None:
            arrays["fruit_alive"] = np.asarray(self._fruit[0], bool)
            meta["fruit_push"] = self._fruit[1].to_dict()
        if self._barred:
            meta["barred"] = sorted(int(b) for b in self._barred)
        if self._fruitless_run:
            meta["fruitless_run"] = int(self._fruitless_run)
        if self._stop_leads is not None:
            meta["stop_leads"] = self._stop_leads.state()
        return meta, arrays

    def restore_episode(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """:meth:`Policy.restore_episode`, and the surviving poses, the loop states and (with
        ``fruitless``) the last push and the bodies barred."""
        super().restore_episode(meta, arrays)
        if "alive" in arrays:
            self._alive = np.asarray(arrays["alive"], bool)
        loops = meta.get("loops", [])
        if loops:
            depth, alive = arrays["loop_depth"], arrays["loop_alive"]
            self._states = [(np.asarray(depth[i], np.float32), np.asarray(alive[i], bool),
                             Action.from_dict(a)) for i, a in enumerate(loops)]
        if "fruit_push" in meta and "fruit_alive" in arrays:
            self._fruit = (np.asarray(arrays["fruit_alive"], bool),
                           Action.from_dict(meta["fruit_push"]))
        self._barred = {int(b) for b in meta.get("barred", [])}
        self._fruitless_run = int(meta.get("fruitless_run", 0))
        if self._stop_leads is not None:
            self._stop_leads.restore(meta.get("stop_leads", {}))

    def feasible(self, obs: Observation) -> tuple[list[BodyView], list[Action]]:
        """:meth:`Policy.feasible`, after taking the frame into the background memory (with
        ``background_memory``) and the outcome of the last push into the experience (with
        ``experience``)."""
        if self.experience:
            self._experience.observe(obs)
        if self.background_memory:
            swept, pushed = self._swept or (None, ())
            behind = self._memory.observe(obs, swept, pushed)
            self._swept = None
            self._behind = (obs, behind)
        return super().feasible(obs)

    def _learn(self, views: list[BodyView]) -> None:
        """:meth:`Policy._learn`, and (with ``stop_poses``) where the last push was stopped."""
        super()._learn(views)
        if self._stop_leads is not None:
            self._stop_leads.after(views)

    def remember(self, action: Action, views: list[BodyView]) -> None:
        """:meth:`Policy.remember`, and what the push will sweep (for the background memory)
        and the frame it is made from (for the experience)."""
        super().remember(action, views)
        if self._stop_leads is not None:
            self._stop_leads.before(action, views)
        if self.break_loops and self._state is not None:
            self._states.append((*self._state, action))
            self._state = None
        if self._tracks_fruit() and self._alive is not None:
            self._fruit = (self._alive.copy(), action)  # the poses it was chosen with
        if self.experience:
            self._experience.made(action)
        if self.background_memory:
            self._swept = (swept_boxes(action, {v.label: v for v in views}),
                           (action.label, *action.group))

    def unlooped(self, obs: Observation, actions: list[Action],
                 made: list[Action] | None = None) -> list[Action]:
        """``actions`` less the pushes that repeat one made before from this state (with
        ``break_loops``): about the layout ``obs`` shows, and the surviving poses
        :meth:`surviving` found last. All of them when every one does (or without the
        option). ``made``: those pushes, when :meth:`made_here` has already found them."""
        actions = self.fruitful(actions)
        if not self.break_loops or self._alive is None:
            return actions
        keys = self.looped(obs, made)
        left = [a for a in actions if _moved(a) not in keys]
        return left or actions

    def _tracks_fruit(self) -> bool:
        """Whether the pushes that ruled out no pose are counted (``fruitless``)."""
        return self.fruitless is not None

    def fruitful(self, actions: list[Action]) -> list[Action]:
        """``actions`` less those that push a body barred by ``fruitless``: after a push that
        ruled out no pose, its body (``"label"``) or every body it was planned to move
        (``"bodies"``) is barred until a push rules out a pose again, once
        ``fruitless_after`` pushes in a row have ruled out none. All of them when every one
        is barred (or without the option)."""
        if not self._tracks_fruit() or self._alive is None:
            return actions
        if self._fruit is not None:
            before, made = self._fruit
            if len(before) == len(self._alive) and np.array_equal(before, self._alive):
                self._barred |= ({made.label} if self.fruitless != "bodies"
                                 else {made.label, *made.group})
                self._fruitless_run += 1
            else:
                self._barred = set()
                self._fruitless_run = 0
            self._fruit = None
        if (self.fruitless is None or not self._barred
                or self._fruitless_run < self.fruitless_after):
            return actions
        if self.fruitless == "label":
            left = [a for a in actions if a.label not in self._barred]
        else:
            left = [a for a in actions if not ({a.label, *a.group} & self._barred)]
        return left or actions

    def looped(self, obs: Observation, made: list[Action] | None = None,
               ) -> set[tuple[str, frozenset[int]]]:
        """What the pushes made before from this state did (their direction and the bodies
        they moved, :func:`_moved`): from about the layout ``obs`` shows, with the surviving
        poses :meth:`surviving` found last (with ``break_loops``; else nothing). The state is
        kept for the push about to be made. ``made``: those pushes, when :meth:`made_here`
        has already found them."""
        return {_moved(a) for a in (self.made_here(obs) if made is None else made)}

    def made_here(self, obs: Observation) -> list[Action]:
        """The pushes made before from this state (with ``break_loops``; else none): from
        about the layout ``obs`` shows, with the surviving poses :meth:`surviving` found last.
        The state is kept for the push about to be made."""
        if not self.break_loops or self._alive is None:
            return []
        depth = np.asarray(obs.depth, np.float32)
        alive = self._alive.copy()
        self._state = (depth, alive)
        return [a for d, live, a in self._states
                if np.array_equal(live, alive) and same_layout(depth, d, share=self.loop_share)]

    def behind(self, obs: Observation) -> np.ndarray | None:
        """The background memory behind ``obs`` when it is the current frame (None: none)."""
        if self._behind is not None and self._behind[0] is obs:
            return self._behind[1]
        return None

    def options(self, obs: Observation, views: list[BodyView],
                insertions: tuple[float, ...] | None = None,
                wall_margin: float | None = None,
                min_distance: float | None = None,
                wall_clearance: float | None = None,
                sweep: bool | None = None, back: str = "width") -> list[Action]:
        """The widened push set; ``insertions``, ``wall_margin``, ``min_distance``,
        ``wall_clearance`` and ``sweep`` (:func:`~laxray.policy.options.push_options`'), when
        given, in place of the policy's own; ``back``: push_options'."""
        extra = {} if min_distance is None else {"min_distance": float(min_distance)}
        return push_options(obs, views, max_group=self.max_group if self.chains else 1,
                            fractions=self.fractions,
                            insertions=self.insertions if insertions is None else insertions,
                            sweep=self.sweep if sweep is None else sweep,
                            wall_margin=self.wall_margin if wall_margin is None else wall_margin,
                            plate=self.plate, carry=self.carry,
                            hold=self.chain_hold, apart=self.chain_apart,
                            extra=self._remembered_points(obs, views), blade_pad=self.blade_pad,
                            edge_margin=self.edge_margin, edge_pad=self.edge_pad,
                            wall_clearance=wall_clearance, back=back,
                            sweep_margin=self.sweep_margin, **extra)

    def _remembered_points(self, obs: Observation, views: list[BodyView],
                           ) -> tuple[np.ndarray, np.ndarray] | None:
        """With ``memory_obstacles``: the remembered body surfaces behind the current frame as
        obstacle points, owned by their body's label where it is seen now, else -2."""
        behind = self.behind(obs) if self.memory_obstacles else None
        labels = self._memory.labels
        if behind is None or labels is None:
            return None
        keep = (np.isfinite(behind) & (labels > 0)).ravel()
        if not keep.any():
            return None
        rays = _rays(obs)
        pts = obs.camera.position + behind.ravel()[keep, None].astype(float) * rays[keep]
        lab = labels.ravel()[keep]
        seen = np.array([v.label for v in views])
        return pts, np.where(np.isin(lab, seen), lab, -2)

    def _occupancy(self) -> ExactOccupancy:
        if isinstance(self.perception, ExactPerception):
            return self.perception.occupancy
        return ExactOccupancy()

    def surviving(self, obs: Observation, views: list[BodyView] | None = None,
                  ) -> tuple[PoseTable, np.ndarray]:
        """The pose table and the indices of the poses consistent with every view so far.

        ``views``: ``body_views(obs)`` where the caller has them already (``solid`` reads
        them; None: computed here).
        """
        occ = self._occupancy()
        if self.turn_step:  # a non-square target enumerated at the square's rotation step
            table = pose_table(obs.camera, obs.shelf, obs.target_size,
                               turn_matched(occ.grid, obs.target_size))
        else:
            table = occ.table(obs)
        keep = occ.consistency(obs, table).keep
        if self.solid:  # no target where a seen body stands
            which = np.flatnonzero(keep)
            bad = inside_seen(table.poses, which, obs.target_size,
                              floor_points(body_views(obs) if views is None else views,
                                           support=self.solid_support),
                              self.solid_margin)
            if len(which) and not bad.all():
                keep = keep.copy()
                keep[which[bad]] = False
        self._view_keep = keep  # the poses the current view alone leaves open
        if not self.memory or self._alive is None or len(self._alive) != len(keep):
            alive = keep
        else:
            prior = self._alive
            if self.memory_slack > 0:
                prior = _dilate(prior, table, self.memory_slack)
            alive = prior & keep
            if not alive.any():  # the views contradict each other: trust the latest
                alive = keep
        self._alive = alive
        if (self._stop_leads is not None and self._stop_leads.leads and alive.any()
                and not np.any(obs.target_mask)  # once seen, the view places the target
                and (self.stop_for is None or self._stop_leads.since < self.stop_for)):
            leads = standing(self._stop_leads.leads,
                             body_views(obs) if views is None else views)
            if leads:
                which = np.flatnonzero(alive)
                near = touching_poses(table.poses[which], obs.target_size, leads,
                                      grid_step(table.poses))
                if near.any():
                    return table, which[near].astype(np.int64)
        return table, np.flatnonzero(alive).astype(np.int64)

    def _scored(self, obs: Observation, table: PoseTable, poses: np.ndarray,
                actions: list[Action], views: list[BodyView], fallback: bool = False,
                background: np.ndarray | None = None, outcomes: bool = False,
                memo: dict | None = None,
                ) -> list[tuple[float, float, Action, Observation, np.ndarray]]:
        """``(R, expected share, action, prediction, revealed)`` per push, best first.

        Pushes that would cover the visible target more are left out; with ``fallback`` they
        are what is returned when every push would. ``background``: the remembered depth
        behind ``obs`` the predictions fill vacated pixels with. ``outcomes``: a push already
        made from this layout is predicted by the frame that followed it. ``memo``: each push's
        prediction and score, reused and filled in (the same frame, poses and background).
        """
        by_label = {v.label: v for v in views}
        out, covering = [], []
        for a in actions:
            if memo is not None and a in memo:
                pred, scored = memo[a][:2]
            else:
                pred, scored = self.predicted(obs, a, by_label, background, outcomes), None
                if memo is not None:
                    memo[a] = (pred, None)
            if covers_target(obs, pred):
                if fallback:
                    covering.append((a, pred))
                continue
            if scored is None:
                scored = self._score(obs, table, poses, a, pred, by_label)
                if memo is not None:
                    memo[a] = (pred, scored)
            out.append(scored)
        if not out:
            out = [self._score(obs, table, poses, a, pred, by_label) for a, pred in covering]
        out.sort(key=lambda s: (-s[0], -s[1], -s[2].distance, s[2].label, s[2].direction))
        return out

    def predicted(self, obs: Observation, a: Action, by_label: dict[int, BodyView],
                  background: np.ndarray | None = None, outcomes: bool = False) -> Observation:
        """The frame expected after push ``a`` from ``obs``: the one that followed the same
        push from the same layout (``outcomes``, with ``experience``), else
        :func:`~laxray.policy.actions.predict` with the remembered ``background`` (less what
        the push sweeps, with ``memory_sweep``) or the empty shelf behind the moved bodies."""
        pred = self._experience.outcome(obs, a) if outcomes else None
        if pred is None:
            bg = background
            if bg is not None and self.memory_sweep:  # what the push runs into goes along
                bg = np.where(in_boxes(obs, bg, swept_boxes(a, by_label)), np.nan, bg)
            col = None
            if self.solid_fill:  # the columns of the bodies it leaves, where it vacates
                moved = (a.label, *a.group)
                pixels = np.concatenate([by_label[m].pixels for m in moved if m in by_label])
                col, owner = self.columns(obs, by_label).nearest(set(moved), pixels)
                bg = col if bg is None else np.fmin(bg, col)
            pred = predict(obs, a, by_label[a.label], background=bg)
            if col is not None:  # a vacated pixel that shows a column shows its body
                shows = (pred.segmentation == 0) & (owner > 0) & (pred.depth == col)
                if shows.any():
                    pred = replace(pred, segmentation=np.where(shows, owner,
                                                               pred.segmentation))
        return pred

    def columns(self, obs: Observation, by_label: dict[int, BodyView]) -> Columns:
        """The seen bodies' columns of a frame (:class:`~laxray.policy.solid.Columns`), kept
        while the frame is among the last ones asked about."""
        hit = self._columns.get(id(obs))
        if hit is not None and hit[0] is obs:
            return hit[1]
        if len(self._columns) >= 64:
            self._columns.clear()
        col = Columns(obs, list(by_label.values()))
        self._columns[id(obs)] = (obs, col)
        return col

    def _score(self, obs: Observation, table: PoseTable, poses: np.ndarray, a: Action,
               pred: Observation, by_label: dict[int, BodyView],
               ) -> tuple[float, float, Action, Observation, np.ndarray]:
        """``(R, expected share, action, prediction, revealed)`` of one predicted push."""
        shares = _visible_shares(table.index, table.depth, table.start, poses,
                                 np.ascontiguousarray(pred.depth, np.float32).ravel(),
                                 self.depth_tol, self._seen(pred))
        revealed = shares >= self.success
        if self.collisions and len(poses):
            # a target standing in the push's way would stop it: not revealed so
            hit = _collisions(table.poses, poses, obs.target_size[0] / 2,
                              obs.target_size[1] / 2,
                              push_sweep(obs, a, by_label, floor=self.solid_sweep))
            revealed &= ~hit
        if not len(poses):
            return 0.0, 0.0, a, pred, revealed
        w = None if self._weights is None else self._weights[poses]
        total = 0.0 if w is None else float(w.sum())
        if total <= 0.0:  # equally likely poses
            return float(revealed.mean()), float(shares.mean()), a, pred, revealed
        return float(w @ revealed) / total, float(w @ shares) / total, a, pred, revealed

    def _seen(self, obs: Observation) -> np.ndarray:
        """Pixels where ``obs`` shows the target, flat (with ``seen_target``; else none)."""
        if not self.seen_target or obs.target_mask is None:
            return _NOWHERE
        return np.ascontiguousarray(obs.target_mask, dtype=np.bool_).ravel()

    def _value(self, obs: Observation, table: PoseTable, poses: np.ndarray, depth: int,
               background: np.ndarray | None = None) -> float:
        if len(poses) == 0:
            return 0.0
        views = body_views(obs)
        scored = self._scored(obs, table, poses, self.options(obs, views), views,
                              background=background, outcomes=self.experience)
        if not scored:
            return 0.0
        if depth == 1:
            if self.lookahead_risk and self.risk > 0 and len(scored) > 1:
                # the push the policy would take there: its reveal less its learned risk
                ranked = [(r, r, soft, a) for r, soft, a, _, _ in scored]
                x = self.risk_features(obs, table, poses, views, ranked)
                return max(0.0, float((x[:, 0] - self.risk * self.risk_model.predict(x)).max()))
            return scored[0][0]
        best = 0.0
        for r, _, _, pred, revealed in scored[: self.beam]:
            v = r + self.discount * (1.0 - r) * self._value(
                pred, table, poses[~revealed], depth - 1, self._carried(background, obs, pred))
            best = max(best, v)
            if best >= 1.0 - 1e-12:
                break
        return best

    def ranked(self, obs: Observation, table: PoseTable, poses: np.ndarray,
               actions: list[Action], views: list[BodyView],
               ) -> list[tuple[float, float, float, Action]]:
        """``(value, R, soft, action)`` of every push, best first (REVEAL's own order).

        ``value`` is ``R + discount (1 - R) V*`` over the horizon, ``soft`` the expected visible
        share of the surviving poses after the push. With ``last_resort``, the pushes that
        would cover the visible target more are ranked when no other is left.
        """
        self._weights = None
        if self.learned_poses and len(poses):
            self._weights = np.zeros(len(table))
            self._weights[poses] = self.pose_model.weights_of(obs, table, poses,
                                                              views) ** self.pose_temper
        elif self.pose_prior and len(poses):
            self._weights = np.zeros(len(table))
            self._weights[poses] = pose_weights(table.poses[poses], obs.target_size, views,
                                                self.prior_depth, self.prior_floor)
        bg = self.behind(obs)
        memo = self._memo
        scored = self._scored(obs, table, poses, actions, views, fallback=self.last_resort,
                              background=bg, outcomes=self.experience, memo=memo)
        out = []
        for i, (r, soft, a, pred, revealed) in enumerate(scored):
            later = 0.0
            if self.horizon > 1 and r < 1.0 - 1e-12 and i < 2 * self.beam:
                if memo is not None and ("later", a) in memo:
                    later = memo["later", a]
                else:
                    later = self._value(pred, table, poses[~revealed], self.horizon - 1,
                                        self._carried(bg, obs, pred))
                    if memo is not None:
                        memo["later", a] = later
            out.append((r + self.discount * (1.0 - r) * later, r, soft, a))
        # stable: among equal keys the order of _scored (longer push first) stands
        out.sort(key=lambda t: t[:3], reverse=True)
        return out

    def _carried(self, background: np.ndarray | None, obs: Observation,
                 pred: Observation) -> np.ndarray | None:
        """The memory behind a predicted frame: what the push covered is remembered."""
        if background is None:
            return None
        return advance(background, obs.depth, pred.depth, self._memory.tol)

    def risk_features(self, obs: Observation, table: PoseTable, poses: np.ndarray,
                      views: list[BodyView], ranked: list[tuple[float, float, float, Action]],
                      top: int | None = None, lanes: bool | None = None) -> np.ndarray:
        """:func:`~laxray.policy.risk.push_features` of the first ``top`` pushes of ``ranked``
        (default ``risk_top``), with the surviving poses' visible share in ``obs``. ``lanes``:
        compute the lane features (default: when a model in use reads them)."""
        if lanes is None:
            lanes = ((self.risk > 0 and self.risk_model.reads_lanes)
                     or (self.shown > 0 and self.shown_model.reads_lanes))
        visible_now = 0.0
        w = (self._weights[poses] if self.weighted_risk and self._weights is not None
             else None)
        if len(poses):
            shares = _visible_shares(
                table.index, table.depth, table.start, poses,
                np.ascontiguousarray(obs.depth, np.float32).ravel(), self.depth_tol,
                _NOWHERE)
            visible_now = (float(shares.mean()) if w is None or w.sum() <= 0
                           else float(w @ shares) / float(w.sum()))
        return push_features(obs, table, poses, views, ranked, visible_now,
                             top=self.risk_top if top is None else top, weights=w, lanes=lanes)

    def risk_order(self, obs: Observation, table: PoseTable, poses: np.ndarray,
                   actions: list[Action], views: list[BodyView],
                   ) -> tuple[list[tuple[float, float, float, Action]], list[int], np.ndarray]:
        """:meth:`ranked`, the indices of its pushes in REVEAL's order and each push's score:
        ``value - risk * P(lost)`` (with ``shown``, the value mixed with the learned
        ``P(shown)``) for the ``risk_top`` of highest value, which are ordered by it, then the
        rest by value (their score is their value)."""
        ranked = self.ranked(obs, table, poses, actions, views)
        score = np.array([r[0] for r in ranked], dtype=float)
        order = list(range(len(ranked)))
        if (self.risk <= 0 and self.shown <= 0) or len(ranked) < 2:
            return ranked, order, score
        x = self.risk_features(obs, table, poses, views, ranked)
        base = x[:, 0]
        if self.shown > 0:
            base = (1.0 - self.shown) * base + self.shown * self.shown_model.predict(x)
        score[: len(x)] = base - (self.risk * self.risk_model.predict(x) if self.risk > 0
                                  else 0.0)
        # stable: ties keep value order
        return ranked, sorted(range(len(x)), key=lambda i: -score[i]) + order[len(x):], score

    def order(self, obs: Observation, table: PoseTable, poses: np.ndarray,
              actions: list[Action], views: list[BodyView]) -> list[Action]:
        """Every push, best first: the ``risk_top`` of highest value by
        ``value - risk * P(lost)``, then the rest by value."""
        ranked, order, _ = self.risk_order(obs, table, poses, actions, views)
        return [ranked[i][3] for i in order]

    def choose(self, obs: Observation, belief: Belief, actions: list[Action],
               views: list[BodyView]) -> Action | None:
        """The first push of the plan most likely to reveal the target, less the learned risk
        that it loses the search."""
        table, poses = self.surviving(obs, views)
        order = self.order(obs, table, poses, self.unlooped(obs, actions), views)
        return order[0] if order else None


def _moved(a: Action) -> tuple[str, frozenset[int]]:
    """What a push does, for :meth:`Reveal.unlooped`: its direction and the bodies it moves."""
    return a.direction, frozenset((a.label, *a.group))


def _dilate(alive: np.ndarray, table: PoseTable, steps: int) -> np.ndarray:
    """Poses within ``steps`` grid steps (across and into the shelf, any rotation) of an alive
    pose: where a target nudged by a push (a physical world's, not FOSS's) can be now."""
    poses = table.poses
    nrot = len(np.unique(np.round(poses[:, 2], 9)))
    n = len(poses) // max(nrot, 1)
    nx = len(np.unique(np.round(poses[:n, 0], 9)))
    ny = n // max(nx, 1)
    if nrot * nx * ny != len(poses):
        return alive  # not a regular grid: no slack
    grid = alive.reshape(nrot, nx, ny).any(axis=0)
    from scipy.ndimage import binary_dilation

    grown = binary_dilation(grid, np.ones((2 * steps + 1, 2 * steps + 1), bool))
    return np.broadcast_to(grown, (nrot, nx, ny)).reshape(-1)


@register("reveal")
def _reveal(**kwargs) -> Policy:
    return Reveal(**kwargs)


@register(r"reveal-(\d+)")
def _reveal_n(n: str, **kwargs) -> Policy:
    return Reveal(int(n), **kwargs)
