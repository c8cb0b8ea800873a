"""Training data for REVEAL's risk model: pushes labelled lost or not by the oracle.

Each FOSS scene (of each named condition: the paper's, or a target aspect, held-out occluders,
a jittered camera; :mod:`laxray.bench.conditions`) is searched with ``reveal`` ranking by value
alone (``risk=0``). At every step
where the oracle (which sees the true scene, :func:`laxray.oracle.plan`) still finds a way to
reveal the target, the ``top`` pushes of highest value are each tried in FOSS; a push is
*lost* when after it the target is neither revealed nor revealable by the oracle within
``depth`` pushes. Each tried push gives one row of :data:`laxray.policy.risk.FEATURES`
(computed from the observation only, as the policy computes them) and its label; the search
then goes on with the push of highest value. Reading the scene is what makes these labels; the
policy that uses the fitted model never does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..bench import scene_seed
from ..bench.conditions import PAPER, get_condition
from ..oracle import plan
from ..perception.belief import ExactPerception
from ..policy.reveal import Reveal
from ..policy.risk import DEFAULT_FEATURES, FEATURES, RiskModel, auc, fit_risk
from ..render import render, visible_fraction
from ..sim.physics import push
from .scenes import (
    TRAINING_SEEDS,
    check_scenes,
    check_search_fields,
    each_scene,
    scene_jobs,
)

#: The default training scenes' root seeds (:data:`laxray.learn.scenes.TRAINING_SEEDS`).
DEFAULT_SEEDS = TRAINING_SEEDS
DEFAULT_COUNTS = (4, 6, 8)
#: What :class:`RiskSpec` can label a tried push with.
LABELS = ("lost", "shown")


@dataclass(frozen=True)
class RiskSpec:
    """What ``laxray train-risk`` labels.

    Attributes
    ----------
    seeds : tuple of int
        Root seeds (scene ``i`` with ``n`` occluders is :func:`laxray.bench.scene_seed`).
    counts : tuple of int
        Occluder counts.
    scenes : int
        Scenes per seed and count.
    top : int
        Pushes tried per step.
    depth, budget : int
        The oracle's longest sequence and its simulated pushes.
    max_steps : int
        Push budget of each search.
    success : float
        Visible fraction that counts as revealed.
    conditions : tuple of str
        Named conditions whose scenes are searched (:mod:`laxray.bench.conditions`), each with
        ``scenes`` scenes per seed and count: noiseless FOSS conditions only (a sensor model
        or another world does not change what the labels are made of).
    learned_poses : bool
        Search with ``reveal``'s learned pose weights and its risk features weighted by them
        (``Reveal(learned_poses=True, weighted_risk=True)``), for a model that policy uses.
    solid : bool
        Search with the poses over seen body points ruled out (``Reveal(solid=True)``), so
        that the risk features' pose shares are those such a policy computes.
    sweep : bool
        Search with the pushes all the way offered too (``Reveal(sweep=True)``: a row pushed
        until it is packed against its wall), so that such pushes are labelled as well, for
        a model a policy offering them uses.
    label : str
        What a tried push is labelled: ``"lost"`` (the oracle then finds no way: the risk
        model) or ``"shown"`` (the push itself leaves the target at least ``success``
        visible: a model of the chance a push reveals the target, for ``Reveal``'s
        ``shown_model``). ``"shown"`` needs no oracle, and labels every step's pushes.
    """

    seeds: tuple[int, ...] = DEFAULT_SEEDS
    counts: tuple[int, ...] = DEFAULT_COUNTS
    scenes: int = 150
    top: int = 6
    depth: int = 3
    budget: int = 3000
    max_steps: int = 10
    success: float = 0.9
    conditions: tuple[str, ...] = (PAPER,)
    learned_poses: bool = False
    solid: bool = False
    sweep: bool = False
    label: str = "lost"

    def __post_init__(self) -> None:
        check_scenes(self.seeds, self.counts, self.conditions, noise=False)
        if self.label not in LABELS:
            raise ValueError(f"unknown label {self.label!r}: known are {', '.join(LABELS)}")
        check_search_fields(self, ("scenes", "top", "depth", "budget", "max_steps"))

    def jobs(self) -> list[tuple[str, int, int, int]]:
        """``(condition, seed, count, index)`` of every scene."""
        return scene_jobs(self.conditions, self.seeds, self.counts, self.scenes)


def _alive(scene, spec: RiskSpec) -> bool:
    # plan() answers [] for a target already revealed: None only when no way is found
    return plan(scene, spec.success, max_depth=spec.depth, budget=spec.budget) is not None


def label_scene(job: tuple[str, int, int, int], spec: RiskSpec,
                ) -> tuple[np.ndarray, np.ndarray]:
    """Feature rows and labels (lost, or with ``spec.label == "shown"`` revealed by the push)
    of one scene's search (see the module's docstring).

    ``job`` is ``(condition, root seed, occluders, index)``, as :meth:`RiskSpec.jobs` lists.
    """
    condition, seed, count, index = job
    scene = get_condition(condition).scene(count, scene_seed(seed, count, index))
    # weighted risk with learned poses
    policy = Reveal(risk=0.0, learned_poses=spec.learned_poses, solid=spec.solid,
                    sweep=spec.sweep)
    policy.reset(ExactPerception())
    rows, labels = [], []
    shown = spec.label == "shown"
    for _ in range(spec.max_steps):
        obs = render(scene).without_truth()
        views, actions = policy.feasible(obs)
        if not actions:
            break
        table, poses = policy.surviving(obs)
        ranked = policy.ranked(obs, table, poses, actions, views)
        if not ranked:
            break
        if shown or _alive(scene, spec):
            x = policy.risk_features(obs, table, poses, views, ranked, top=spec.top,
                                     lanes=True)
            for row, (_, _, _, a) in zip(x, ranked, strict=False):
                after, _ = push(scene, None, a.direction, a.distance, start=a.start)
                rows.append(row)
                labels.append(visible_fraction(after) >= spec.success if shown
                              else not _alive(after, spec))
        choice = ranked[0][3]
        policy.remember(choice, views)
        scene, _ = push(scene, None, choice.direction, choice.distance, start=choice.start)
        if visible_fraction(scene) >= spec.success:
            break
    x = np.asarray(rows, float).reshape(len(rows), len(FEATURES))
    return x, np.asarray(labels, bool)


def _label(args: tuple[tuple[str, int, int, int], RiskSpec]) -> tuple[np.ndarray, np.ndarray]:
    return label_scene(*args)


def risk_data(spec: RiskSpec, workers: int = 1,
              progress: Callable[[int], None] | None = None,
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows, lost labels, and the root seed and condition of each row, over every scene of
    ``spec``.

    ``progress(n)`` is called with the number of scenes just finished.
    """
    xs, ys, seeds, conds = [], [], [], []
    for job, (x, y) in each_scene(_label, spec.jobs(), spec, workers):
        xs.append(x)
        ys.append(y)
        seeds.append(np.full(len(y), job[1]))
        conds.append(np.full(len(y), job[0], dtype=object))
        if progress is not None:
            progress(1)
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(seeds), np.concatenate(conds)


def held_out_auc(x: np.ndarray, lost: np.ndarray, groups: np.ndarray, l2: float = 1.0,
                 hidden: int = 0, features: tuple[str, ...] = FEATURES) -> float:
    """AUC of models fitted without each group, scored on that group (pooled); ``hidden``
    units and ``features`` as :func:`~laxray.policy.risk.fit_risk` takes them."""
    score = np.zeros(len(lost))
    for g in np.unique(groups):
        out = groups == g
        if not (~out).any() or lost[~out].min() == lost[~out].max():
            return float("nan")
        score[out] = fit_risk(x[~out], lost[~out], l2, hidden=hidden,
                              features=features).predict(x[out])
    return auc(lost, score)


def train_risk(spec: RiskSpec, workers: int = 1, l2: float = 1.0,
               progress: Callable[[int], None] | None = None,
               command: str | None = None, hidden: int = 0,
               features: tuple[str, ...] = DEFAULT_FEATURES) -> RiskModel:
    """Label ``spec``'s scenes and fit the risk model on all of them (a logistic regression,
    or with ``hidden`` > 0 a network of that many hidden units: :func:`fit_risk`).

    The model's ``meta`` records the spec, the row counts (in all and per condition) and the
    AUC of leave-one-seed-out fits (``nan`` with a single seed). ``features``: the columns of
    :data:`~laxray.policy.risk.FEATURES` fitted on (default those of the shipped models).
    """
    x, lost, seeds, conds = risk_data(spec, workers, progress)
    if len(lost) == 0 or lost.min() == lost.max():
        raise ValueError(f"the {len(lost)} pushes labelled are all "
                         f"{'' if lost.all() else 'not '}{spec.label}: use more scenes")
    held = (held_out_auc(x, lost, seeds, l2, hidden, features) if len(np.unique(seeds)) > 1
            else float("nan"))
    meta = {"spec": {k: (list(v) if isinstance(v, tuple) else v)
                     for k, v in spec.__dict__.items()},
            "rows": int(len(lost)), spec.label: int(lost.sum()), "l2": l2,
            **({"hidden": hidden} if hidden else {}),
            "held_out_auc": None if np.isnan(held) else round(held, 4),
            "by_condition": {k: {"rows": int((conds == k).sum()),
                                 spec.label: int(lost[conds == k].sum())}
                             for k in spec.conditions}}
    if command is not None:
        meta["command"] = command
    return fit_risk(x, lost, l2, meta=meta, hidden=hidden, features=features)
