"""A learned weight of each surviving target pose, from how the view hides it.

REVEAL's pose set holds every pose the views have not ruled out, each equally likely. Yet the
poses are not equally likely: a pose whose footprint lies just behind a seen surface would
put the target inside the body that surface belongs to (a body has a back the camera does not
see), and :mod:`~laxray.policy.pose_prior` already reasons about that from the bodies' seen
widths. :class:`PoseModel` learns it instead, from scenes where the truth is known: a
conditional logit over the surviving poses of one frame,
``P(pose i) = exp(w . z_i) / sum_j exp(w . z_j)``, with ``z`` the standardised
:data:`FEATURES` of each pose:

* ``prior``: the log of :func:`~laxray.policy.pose_prior.pose_weights` (the chance, from the
  seen widths, that no seen body reaches back to the pose);
* ``margin_mean``, ``margin_min``: over the pose's pixels, the mean and the least depth by
  which its target surface lies behind what the frame shows there (each pixel's margin
  clipped to [0, :data:`MARGIN_CAP`]; a pixel where the frame shows the target counts as
  :data:`MARGIN_CAP`, since the target is seen there, not hidden);
* ``margin_near``: ``margin_mean`` clipped at :data:`NEAR`, so that the weight can fall
  faster for the poses close behind a surface than it rises for the deep ones.

A model may also read :data:`PLACE_FEATURES`, where on the shelf the pose stands: ``depth``
(its centre's distance from the open front over the shelf's depth) and ``side`` (its
centre's distance from the middle over the half width), each with its square. They learn
where the scenes a model is fitted on put their targets, given that the view hides them: a
target the front bodies hide is rarer than one deep behind them, but a layout that hides a
target near the front is rarer still, so among the poses a view hides, those are likelier
than their share. ``weights/pose-place.json`` is fitted with them.

The features read the observation only (its depth, its target mask, its segmented bodies, the
target's known size). The model is fitted by :func:`fit_pose_model` on FOSS searches whose
true target pose is known (:mod:`laxray.learn.pose`, ``laxray train-pose``); the shipped
model is ``weights/pose.json`` next to this module.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from ..observation import Observation
from ..perception.occupancy import PoseTable
from .actions import BodyView
from .model_files import check_features, read_json, write_json
from .pose_prior import pose_weights

#: What :func:`pose_features` computes for each pose by default, in column order.
FEATURES = ("prior", "margin_mean", "margin_min", "margin_near")
#: Where on the shelf the pose stands (a model fitted with them reads them after FEATURES).
PLACE_FEATURES = ("depth", "depth2", "side", "side2")
#: Every feature a model may read, in column order.
ALL_FEATURES = FEATURES + PLACE_FEATURES
#: Metres at which a pixel's margin is clipped.
MARGIN_CAP = 0.1
#: Metres at which ``margin_near`` is clipped.
NEAR = 0.05


@nb.njit(cache=True)
def _margins(index, depth, start, poses, observed, seen, cap):
    """Mean and least clipped margin (target depth behind the observed depth) per pose."""
    k = poses.shape[0]
    mean = np.full(k, cap)
    least = np.full(k, cap)
    use = seen.shape[0] > 0
    for n in range(k):
        i = poses[n]
        a = start[i]
        b = start[i + 1]
        if b <= a:
            continue
        total = 0.0
        low = cap
        for j in range(a, b):
            p = index[j]
            m = cap
            if not (use and seen[p]):
                m = depth[j] - observed[p]
                if not m == m:  # a pixel without a depth reading: nothing known
                    m = cap
                m = min(max(m, 0.0), cap)
            total += m
            low = min(low, m)
        mean[n] = total / (b - a)
        least[n] = low
    return mean, least


def pose_features(obs: Observation, table: PoseTable, poses: np.ndarray,
                  views: list[BodyView], features: tuple[str, ...] = FEATURES) -> np.ndarray:
    """The ``features`` (default :data:`FEATURES`) of each surviving pose.

    Parameters
    ----------
    obs : Observation
        The current view.
    table : PoseTable
        Its pose table.
    poses : numpy.ndarray
        Indices into ``table`` of the surviving poses.
    views : list of BodyView
        The segmented bodies of ``obs``.
    features : tuple of str
        Names from :data:`ALL_FEATURES`, in the column order wanted.

    Returns
    -------
    numpy.ndarray
        ``(len(poses), len(features))``.
    """
    unknown = [f for f in features if f not in ALL_FEATURES]
    if unknown:
        raise ValueError(f"unknown pose features {unknown} (known: {list(ALL_FEATURES)})")
    poses = np.asarray(poses, dtype=np.int64)
    if len(poses) == 0:
        return np.zeros((0, len(features)))
    prior = np.log(pose_weights(table.poses[poses], obs.target_size, views))
    seen = (np.zeros(0, dtype=np.bool_) if obs.target_mask is None
            else np.ascontiguousarray(obs.target_mask, dtype=np.bool_).ravel())
    observed = np.ascontiguousarray(obs.depth, dtype=np.float64).ravel()
    mean, least = _margins(table.index, table.depth.astype(np.float64), table.start, poses,
                           observed, seen, MARGIN_CAP)
    cols = {"prior": prior, "margin_mean": mean, "margin_min": least,
            "margin_near": np.minimum(mean, NEAR)}
    if any(f in PLACE_FEATURES for f in features):
        at = table.poses[poses]
        depth = at[:, 1] / obs.shelf.depth
        side = np.abs(at[:, 0]) / (obs.shelf.width / 2)
        cols.update(depth=depth, depth2=depth * depth, side=side, side2=side * side)
    return np.stack([cols[f] for f in features], axis=1)


@dataclass(frozen=True, eq=False)
class PoseModel:
    """A conditional logit over one frame's surviving poses, on :data:`FEATURES` (and, if
    fitted so, :data:`PLACE_FEATURES`).

    Parameters
    ----------
    mean, scale : numpy.ndarray
        Standardisation of each feature.
    weights : numpy.ndarray
        Weight of each standardised feature.
    features : tuple of str
        The feature names: :data:`FEATURES`, or :data:`ALL_FEATURES`.
    meta : dict
        How the model was made.
    """

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    features: tuple[str, ...] = FEATURES
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.features)
        for name in ("mean", "scale", "weights"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (n,) or not np.isfinite(v).all():
                raise ValueError(f"pose model {name} must be {n} finite numbers, got {v}")
            object.__setattr__(self, name, v)
        if (self.scale <= 0).any():
            raise ValueError(f"pose model scale must be positive, got {self.scale}")

    def log_weights(self, x: np.ndarray) -> np.ndarray:
        """Unnormalised log-probability of each pose's feature row of ``x``."""
        return ((np.asarray(x, float) - self.mean) / self.scale) @ self.weights

    def relative_weights(self, x: np.ndarray) -> np.ndarray:
        """Weight of each pose's feature row of ``x`` relative to the heaviest (which is 1)."""
        s = self.log_weights(x)
        return np.exp(s - s.max()) if len(s) else s

    def weights_of(self, obs: Observation, table: PoseTable, poses: np.ndarray,
                   views: list[BodyView]) -> np.ndarray:
        """Relative weight (the largest 1) of each surviving pose of ``obs``."""
        if len(poses) == 0:
            return np.zeros(0)
        return self.relative_weights(pose_features(obs, table, poses, views, self.features))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form."""
        return {"features": list(self.features), "mean": self.mean.tolist(),
                "scale": self.scale.tolist(), "weights": self.weights.tolist(),
                "meta": self.meta}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PoseModel:
        """The model of :meth:`to_dict`'s form."""
        try:
            return cls(np.asarray(d["mean"], float), np.asarray(d["scale"], float),
                       np.asarray(d["weights"], float), tuple(d["features"]),
                       dict(d.get("meta", {})))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"not a pose model: missing or bad {exc}") from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON, whole or not at all."""
        return write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike) -> PoseModel:
        """Read a model written by :meth:`save`.

        Raises
        ------
        FileNotFoundError, ValueError
            No such file; not a pose model, or one of another feature list.
        """
        model = cls.from_dict(read_json(path, "pose model"))
        check_features(model.features, ALL_FEATURES if len(model.features) > len(FEATURES)
                       else FEATURES, "pose model", path)
        return model


#: The shipped model (made by ``laxray train-pose`` with its defaults).
SHIPPED_POSE = Path(__file__).with_name("weights") / "pose.json"
#: The shipped model that also reads where the pose stands (``laxray train-pose --place``).
SHIPPED_POSE_PLACE = Path(__file__).with_name("weights") / "pose-place.json"


@lru_cache(maxsize=2)
def shipped_pose_model(place: bool = False) -> PoseModel:
    """The model shipped with the package (``place``: the one that also reads
    :data:`PLACE_FEATURES`)."""
    return PoseModel.load(SHIPPED_POSE_PLACE if place else SHIPPED_POSE)


def fit_pose_model(frames: list[tuple[np.ndarray, np.ndarray]], l2: float = 1e-3,
                   meta: dict[str, Any] | None = None,
                   features: tuple[str, ...] = FEATURES) -> PoseModel:
    """Fit a :class:`PoseModel` by maximum likelihood (L-BFGS, scipy).

    Parameters
    ----------
    frames : list of (numpy.ndarray, numpy.ndarray)
        Per frame, the ``(k, len(features))`` features of its surviving poses and a ``(k,)``
        bool mask of the poses that stand at the true target (the grid poses nearest it).
        The likelihood of a frame is the model's probability of its masked poses.
    l2 : float
        Penalty ``l2 / 2 * |w|^2`` on the weights, against the mean log-likelihood per frame.
    meta : dict, optional
        Stored with the model.
    features : tuple of str
        The names of the columns (:data:`FEATURES`, or :data:`ALL_FEATURES`).
    """
    from scipy.optimize import minimize

    frames = [(np.asarray(x, float), np.asarray(m, bool)) for x, m in frames
              if len(x) and np.asarray(m, bool).any()]
    if not frames:
        raise ValueError("need frames with at least one pose at the true target")
    allx = np.concatenate([x for x, _ in frames])
    if allx.shape[1] != len(features):
        raise ValueError(f"need rows of {len(features)} features, got {allx.shape[1]}")
    mean, scale = allx.mean(0), allx.std(0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    zs = [((x - mean) / scale, m) for x, m in frames]

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        f, g = 0.5 * l2 * float(w @ w), l2 * w
        for z, m in zs:
            s = z @ w
            s = s - s.max()
            e = np.exp(s)
            p = e / e.sum()
            pm = float(p[m].sum())
            f -= np.log(max(pm, 1e-300)) / len(zs)
            q = np.where(m, p, 0.0) / max(pm, 1e-300)
            g = g - (q @ z - p @ z) / len(zs)
        return f, g

    res = minimize(loss, np.zeros(len(features)), jac=True, method="L-BFGS-B")
    return PoseModel(mean, scale, res.x, tuple(features), dict(meta or {}))


def nearest_mask(table: PoseTable, poses: np.ndarray, center: tuple[float, float],
                 radius: float = 0.0125) -> np.ndarray:
    """Which surviving poses stand at a target centred at ``center``: those within ``radius``
    of it on the floor, or the nearest ones (within 1 %) when none is that close."""
    p = table.poses[np.asarray(poses, dtype=np.int64)]
    if len(p) == 0:
        return np.zeros(0, dtype=bool)
    d = np.hypot(p[:, 0] - center[0], p[:, 1] - center[1])
    return d <= max(float(d.min()) * 1.01, radius)
