"""Training data for the learned pose weights: the surviving poses of each frame, and which of
them stand at the true target.

Each FOSS scene (of each named FOSS condition, :mod:`laxray.bench.conditions`, with its sensor
model if it has one) is searched with ``reveal`` as it is (uniform pose weights). At every
decision the frame's surviving poses give one training frame: their
:data:`laxray.policy.pose_model.FEATURES` (computed from the observation only, as the policy
computes them) and a mask of the poses nearest the true target
(:func:`laxray.policy.pose_model.nearest_mask`). Reading the scene is what makes the mask; the
policy that uses the fitted model never does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from ..bench import scene_seed
from ..bench.conditions import PAPER, get_condition
from ..policy.pose_model import (
    ALL_FEATURES,
    FEATURES,
    PoseModel,
    fit_pose_model,
    nearest_mask,
    pose_features,
)
from ..policy.reveal import Reveal
from ..robot.sensor import sensor_model
from ..search import search
from .scenes import (
    TRAINING_SEEDS,
    check_scenes,
    check_search_fields,
    each_scene,
    scene_jobs,
)

#: The default training scenes' root seeds (:data:`laxray.learn.scenes.TRAINING_SEEDS`).
DEFAULT_SEEDS = TRAINING_SEEDS
DEFAULT_COUNTS = (2, 4, 6, 8)


@dataclass(frozen=True)
class PoseSpec:
    """What ``laxray train-pose`` searches.

    Attributes
    ----------
    seeds : tuple of int
        Root seeds (scene ``i`` with ``n`` occluders is :func:`laxray.bench.scene_seed`).
    counts : tuple of int
        Occluder counts.
    scenes : int
        Scenes per condition, seed and count.
    max_steps : int
        Push budget of each search.
    success : float
        Visible fraction that counts as revealed.
    conditions : tuple of str
        Named FOSS conditions whose scenes are searched (with a condition's sensor model,
        the frames are the noisy ones a robot would see).
    place : bool
        Fit on :data:`~laxray.policy.pose_model.ALL_FEATURES`, where on the shelf each pose
        stands too (False: :data:`~laxray.policy.pose_model.FEATURES`).
    """

    seeds: tuple[int, ...] = DEFAULT_SEEDS
    counts: tuple[int, ...] = DEFAULT_COUNTS
    scenes: int = 50
    max_steps: int = 10
    success: float = 0.9
    conditions: tuple[str, ...] = (PAPER,)
    place: bool = False

    @property
    def features(self) -> tuple[str, ...]:
        """The pose features the frames hold."""
        return ALL_FEATURES if self.place else FEATURES

    def __post_init__(self) -> None:
        check_scenes(self.seeds, self.counts, self.conditions, noise=True)
        check_search_fields(self, ("scenes", "max_steps"))

    def jobs(self) -> list[tuple[str, int, int, int]]:
        """``(condition, seed, count, index)`` of every scene."""
        return scene_jobs(self.conditions, self.seeds, self.counts, self.scenes)


class _Recorder(Reveal):
    """``reveal`` as it is, keeping each decision's training frame (the target never moves in
    FOSS, so its true centre is known once)."""

    def __init__(self, center: tuple[float, float],
                 features: tuple[str, ...] = FEATURES) -> None:
        super().__init__()
        self.center = center
        self.features = features
        self.frames: list[tuple[np.ndarray, np.ndarray]] = []

    def choose(self, obs, belief, actions, views):  # noqa: D102 (Reveal.choose)
        table, poses = self.surviving(obs)
        if len(poses):
            self.frames.append((pose_features(obs, table, poses, views, self.features),
                                nearest_mask(table, poses, self.center)))
        return super().choose(obs, belief, actions, views)


def frames_of_scene(job: tuple[str, int, int, int], spec: PoseSpec,
                    ) -> list[tuple[np.ndarray, np.ndarray]]:
    """The training frames of one scene's search: per decision, the surviving poses'
    features and the mask of those at the true target.

    ``job`` is ``(condition, root seed, occluders, index)``, as :meth:`PoseSpec.jobs` lists.
    The search is the benchmark's (:func:`laxray.search.search` in FOSS, with the
    condition's sensor model, seeded as the benchmark seeds it).
    """
    condition, seed, count, index = job
    cond = get_condition(condition)
    s = scene_seed(seed, count, index)
    scene = cond.scene(count, s)
    policy = _Recorder(scene.target.center, spec.features)
    noise = sensor_model(cond.noise) if cond.noise else None
    search(scene, policy, "exact", spec.max_steps, spec.success, noise=noise, noise_seed=s,
           world_seed=s)
    return policy.frames


def _frames(args: tuple[tuple[str, int, int, int], PoseSpec]) -> list:
    return frames_of_scene(*args)


def pose_data(spec: PoseSpec, workers: int = 1, progress: Callable[[int], None] | None = None,
              ) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """Every training frame of ``spec``'s scenes, and the root seed of each.

    ``progress(n)`` is called with the number of scenes just finished.
    """
    frames: list[tuple[np.ndarray, np.ndarray]] = []
    seeds: list[int] = []
    for job, res in each_scene(_frames, spec.jobs(), spec, workers):
        frames.extend(res)
        seeds.extend([job[1]] * len(res))
        if progress is not None:
            progress(1)
    return frames, np.asarray(seeds)


def log_gain(model: PoseModel, frames: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """Mean, over ``frames``, of the log of the model's probability of the poses at the true
    target over their share of the surviving poses (0: no better than equal weights)."""
    out = []
    for x, m in frames:
        if not len(x) or not m.any():
            continue
        p = model.relative_weights(x)
        p /= p.sum()
        out.append(np.log(max(float(p[m].sum()), 1e-300)) - np.log(m.mean()))
    return float(np.mean(out)) if out else float("nan")


def held_out_gain(frames: list[tuple[np.ndarray, np.ndarray]], seeds: np.ndarray,
                  l2: float = 1e-3, features: tuple[str, ...] = FEATURES) -> float:
    """:func:`log_gain` of models fitted without each root seed, on that seed's frames
    (pooled over the frames; ``nan`` with a single seed)."""
    seeds = np.asarray(seeds)
    if len(np.unique(seeds)) < 2:
        return float("nan")
    total, n = 0.0, 0
    for s in np.unique(seeds):
        train = [f for f, k in zip(frames, seeds, strict=True) if k != s]
        test = [f for f, k in zip(frames, seeds, strict=True) if k == s]
        g = log_gain(fit_pose_model(train, l2, features=features), test)
        total += g * len(test)
        n += len(test)
    return total / n


def train_pose(spec: PoseSpec, workers: int = 1, l2: float = 1e-3,
               progress: Callable[[int], None] | None = None,
               command: str | None = None) -> PoseModel:
    """Search ``spec``'s scenes and fit the pose model on all their frames.

    The model's ``meta`` records the spec, the frames, the in-sample log gain and that of
    leave-one-seed-out fits (``nan`` with a single seed).
    """
    frames, seeds = pose_data(spec, workers, progress)
    if not frames:
        raise ValueError("the searches gave no frame with a pose at the true target")
    model = fit_pose_model(frames, l2, features=spec.features)
    meta = {"spec": asdict(spec), "frames": len(frames),
            "poses": int(sum(len(x) for x, _ in frames)), "l2": l2,
            "log_gain": log_gain(model, frames),
            "held_out_log_gain": held_out_gain(frames, seeds, l2, spec.features),
            "features": list(spec.features)}
    if command is not None:
        meta["command"] = command
    return PoseModel(model.mean, model.scale, model.weights, spec.features, meta)
