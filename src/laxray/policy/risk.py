"""A learned chance that a push loses the search, from what the robot sees.

Most of REVEAL's failures are decided by one push (``benchmarks/reveal_failures.py``): the
push runs a body into the hidden target or jams it against a wall, and from then on no push
reveals the target. The predicted image cannot show that (it assumes nothing stands behind a
pushed body), but the observation carries hints: how much of the surviving pose set the push
sweeps through, how close to a wall it leaves the bodies, how much of the target is already in
view. :class:`RiskModel` is a logistic regression (or a network of one hidden layer) from
those hints (:data:`FEATURES`) to the probability that the search is *lost* after the push,
i.e. that no sequence of a few pushes reveals the target any more. It is trained on FOSS
episodes labelled by the oracle, which sees the true scene (:mod:`laxray.learn.risk`,
``laxray train-risk``); using it reads only the observation. The shipped model is
``weights/risk.json`` next to this module.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..observation import Observation
from ..perception.occupancy import PoseTable
from .actions import Action, BladeSpec, BodyView, seen_points
from .model_files import read_json, write_json
from .sweeps import _collisions, guessed_sweep, push_sweep

#: What :func:`push_features` computes for each push, in column order.
FEATURES = (
    "value",       # the lookahead value of the push (REVEAL's score)
    "reveal",      # R: share of surviving poses it reveals
    "soft",        # expected visible share of the surviving poses after it
    "value_gap",   # best value among the pushes minus this one's
    "reveal_gap",  # best R among the pushes minus this one's
    "hit_seen",    # share of surviving poses the blade or the seen points of the bodies sweep
    "hit_guess",   # share the bodies sweep when each is as deep as it is wide (and not already)
    "wall_gap",    # room left between the pushed bodies and the wall they move towards, m
    "distance",    # blade travel, m
    "group",       # bodies carried along
    "shallow",     # 1 when the blade goes in less deep than half the body's width
    "log_poses",   # log(1 + surviving poses)
    "visible_now",  # expected visible share of the surviving poses before the push
    "y_front",     # depth of the pushed body's nearest seen point, m
    "width",       # its seen width, m
    "bodies",      # visible bodies
    "lanes",       # ways in of unmoved bodies' blades, open now, that the moved bodies block
    "lanes_wall",  # the same when the moved row ends within WALL_ROW of its wall (else 0)
)
#: The features only a model fitted with ``laxray train-risk --lanes`` reads (options under
#: trial: docs/risk.md); :func:`push_features` computes them only when asked.
LANE_FEATURES = ("lanes", "lanes_wall")
#: The columns ``laxray train-risk`` fits on unless told otherwise, and the shipped models':
#: every feature but :data:`LANE_FEATURES`.
DEFAULT_FEATURES = tuple(f for f in FEATURES if f not in LANE_FEATURES)
#: A moved row this close to the wall it went towards (metres) cannot be pushed on to clear
#: the ways in it blocks (``lanes_wall``): a blade's width and its clearances.
WALL_ROW = 0.03


def push_features(obs: Observation, table: PoseTable, poses: np.ndarray,
                  views: list[BodyView], ranked: list[tuple[float, float, float, Action]],
                  visible_now: float, top: int | None = None,
                  weights: np.ndarray | None = None, lanes: bool = True) -> np.ndarray:
    """The :data:`FEATURES` of each push of ``ranked``.

    Parameters
    ----------
    obs : Observation
        The current view.
    table : PoseTable
        The pose table of ``obs``.
    poses : numpy.ndarray
        Indices of the surviving poses.
    views : list of BodyView
        The visible bodies of ``obs``.
    ranked : list of tuple
        ``(value, R, soft, action)`` per push, best first: every push considered, so that the
        gaps to the best are right.
    visible_now : float
        Expected visible share of the surviving poses in ``obs``.
    top : int, optional
        Compute the features of the first ``top`` pushes only (default: all).
    weights : numpy.ndarray, optional
        Weight of each surviving pose (aligned with ``poses``) in the ``hit_`` shares
        (default: the poses equally likely).
    lanes : bool
        Compute :data:`LANE_FEATURES` (False: those columns are NaN, for models that do not
        read them).

    Returns
    -------
    numpy.ndarray
        ``(n, len(FEATURES))`` for the first ``n`` pushes of ``ranked``.
    """
    by = {v.label: v for v in views}
    hw = obs.shelf.width / 2
    open_lanes = _open_lanes(obs, views) if lanes else []
    hx, hy = obs.target_size[0] / 2, obs.target_size[1] / 2
    best_v = max(r[0] for r in ranked)
    best_r = max(r[1] for r in ranked)
    w = None
    if weights is not None and len(poses) and float(np.sum(weights)) > 0:
        w = np.asarray(weights, float) / float(np.sum(weights))

    def share(hit: np.ndarray) -> float:
        return float(hit.mean()) if w is None else float(w @ hit)

    rows = []
    for v, r, soft, a in ranked[:top]:
        hit_seen = hit_guess = 0.0
        if len(poses):
            hit_seen = share(_collisions(table.poses, poses, hx, hy, push_sweep(obs, a, by)))
            moving = _collisions(table.poses, poses, hx, hy, guessed_sweep(obs, a, by))
            standing = _collisions(table.poses, poses, hx, hy,
                                   guessed_sweep(obs, a, by, moved=False))
            hit_guess = share(moving & ~standing)
        gaps = [hw - (by[m].x_max + d) if a.direction == "right" else by[m].x_min + d + hw
                for m, d in a.planned_moves if m in by]
        body = by[a.label]
        shallow = float(a.start[1] - body.y_front < 0.35 * max(body.width, 0.02))
        gap = min(gaps) if gaps else hw
        closed = walled = math.nan
        if lanes:
            closed = _lanes_blocked(open_lanes, a, by)
            walled = closed if gap < WALL_ROW else 0.0
        rows.append([v, r, soft, best_v - v, best_r - r, hit_seen, hit_guess, gap, a.distance,
                     len(a.group) - a.carried, shallow, math.log1p(len(poses)), visible_now,
                     body.y_front, body.width, len(views), closed, walled])
    return np.asarray(rows, dtype=float).reshape(len(rows), len(FEATURES))


#: Blade half-thickness plus clearance, and blade depth (of the body's seen width), of the
#: ways in that ``lanes`` counts: a generic push, :func:`~laxray.policy.actions.candidates`'.
_LANE_HALF = BladeSpec().thickness / 2 + 0.005
_LANE_INSERTION = 0.5


def feature_columns(names: tuple[str, ...] | list[str]) -> np.ndarray:
    """The column of each of ``names`` in :data:`FEATURES`.

    Raises
    ------
    ValueError
        For a name this version does not know, or names not distinct and in
        :data:`FEATURES`' order.
    """
    unknown = [n for n in names if n not in FEATURES]
    if unknown:
        raise ValueError(f"unknown risk features {unknown} (this version knows "
                         f"{list(FEATURES)})")
    cols = [FEATURES.index(n) for n in names]
    if not names or cols != sorted(set(cols)):
        raise ValueError(f"risk features must be distinct, in this order: {list(FEATURES)}; "
                         f"got {list(names)}")
    return np.asarray(cols, dtype=int)


def _open_lanes(obs: Observation, views: list[BodyView]) -> list[tuple[int, float, float]]:
    """``(label, x, tip depth)`` of each visible body's blade way in, on either side, that no
    seen point of another body (or of the target) blocks now."""
    if not views:
        return []
    pts, owner = seen_points(obs, views)
    hw = obs.shelf.width / 2
    out = []
    for v in views:
        tip = v.y_front + _LANE_INSERTION * max(v.width, 0.02)
        others = owner != v.label
        for xs in (v.x_min - _LANE_HALF, v.x_max + _LANE_HALF):
            if not -hw + _LANE_HALF <= xs <= hw - _LANE_HALF:
                continue
            if not np.any(others & (np.abs(pts[:, 0] - xs) < _LANE_HALF) & (pts[:, 1] < tip)):
                out.append((v.label, float(xs), float(tip)))
    return out


def _lanes_blocked(lanes: list[tuple[int, float, float]], a: Action,
                   by: dict[int, BodyView]) -> float:
    """How many of ``lanes`` (of bodies the push does not move) the bodies it moves block
    where it plans to leave them: a push that parks a row in front of deeper bodies closes
    the ways in to them."""
    moved = [(by[m].points, d) for m, d in a.planned_moves if m in by]
    if not moved or not lanes:
        return 0.0
    labels = {m for m, _ in a.planned_moves}
    x = np.concatenate([p[:, 0] + d for p, d in moved])
    y = np.concatenate([p[:, 1] for p, _ in moved])
    return float(sum(1 for lab, xs, tip in lanes if lab not in labels
                     and np.any((np.abs(x - xs) < _LANE_HALF) & (y < tip))))


@dataclass(frozen=True, eq=False)
class RiskModel:
    """A model from :data:`FEATURES` to the chance that a push loses the search: a logistic
    regression, or with ``hidden`` weights a network of one hidden ``tanh`` layer.

    Attributes
    ----------
    mean, scale : numpy.ndarray
        Standardisation of each feature.
    coef : numpy.ndarray
        Weight of each standardised feature (of each hidden unit, with ``hidden``).
    intercept : float
    features : tuple of str
        The columns of :data:`FEATURES` it reads, in that order (a subset: a model fitted
        before a feature was added reads the columns it knows).
    meta : dict
        How it was made (the training command, data sizes, held-out AUC).
    hidden : numpy.ndarray, optional
        ``(units, len(features) + 1)``: each hidden unit's weights of the standardised
        features, then its bias. None: a logistic regression.
    """

    mean: np.ndarray
    scale: np.ndarray
    coef: np.ndarray
    intercept: float
    features: tuple[str, ...] = FEATURES
    meta: dict[str, Any] = field(default_factory=dict)
    hidden: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", tuple(self.features))
        object.__setattr__(self, "_columns", feature_columns(self.features))
        n = len(self.features)
        if self.hidden is not None:
            h = np.asarray(self.hidden, dtype=float)
            if h.ndim != 2 or h.shape[0] < 1 or h.shape[1] != n + 1 or not np.isfinite(h).all():
                raise ValueError(f"risk model hidden weights must be (units, {n + 1}) finite "
                                 f"numbers, got shape {h.shape}")
            object.__setattr__(self, "hidden", h)
        units = n if self.hidden is None else self.hidden.shape[0]
        for name, size in (("mean", n), ("scale", n), ("coef", units)):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (size,) or not np.isfinite(arr).all():
                raise ValueError(f"risk model {name} must hold {size} finite numbers, "
                                 f"got shape {arr.shape}")
            object.__setattr__(self, name, arr)
        if (self.scale <= 0).any():
            raise ValueError("risk model scales must be positive")
        if not math.isfinite(self.intercept):
            raise ValueError("risk model intercept must be finite")

    @property
    def reads_lanes(self) -> bool:
        """Whether it reads one of :data:`LANE_FEATURES` (so they must be computed)."""
        return any(f in LANE_FEATURES for f in self.features)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """The modelled chance for each row's push: that it loses the search (the risk model), or
        that it shows the target (a ``--label shown`` model). ``x``: rows of every one of
        :data:`FEATURES`, as :func:`push_features` computes them."""
        x = np.asarray(x, float)
        if x.shape[-1] != len(FEATURES):
            raise ValueError(f"need rows of the {len(FEATURES)} features, got shape {x.shape}")
        z = (x[..., self._columns] - self.mean) / self.scale
        if self.hidden is not None:
            z = np.tanh(z @ self.hidden[:, :-1].T + self.hidden[:, -1])
        z = self.intercept + z @ self.coef
        return 1.0 / (1.0 + np.exp(-np.clip(z, -50, 50)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        d = {"features": list(self.features), "mean": self.mean.tolist(),
             "scale": self.scale.tolist(), "coef": self.coef.tolist(),
             "intercept": float(self.intercept), "meta": self.meta}
        if self.hidden is not None:
            d["hidden"] = self.hidden.tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RiskModel:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(np.asarray(d["mean"], float), np.asarray(d["scale"], float),
                       np.asarray(d["coef"], float), float(d["intercept"]),
                       tuple(d["features"]), dict(d.get("meta", {})),
                       None if d.get("hidden") is None else np.asarray(d["hidden"], float))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"not a risk model: {exc}") from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON (atomically: a partial file is never left)."""
        return write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike | None = None) -> RiskModel:
        """Read a model written by :meth:`save` (default: the shipped one)."""
        if path is None:
            return shipped_risk_model()
        try:
            return cls.from_dict(read_json(path, "risk model"))
        except ValueError as exc:
            raise ValueError(f"risk model {path}: {exc}") from None


#: The shipped model (made by ``laxray train-risk`` with its defaults).
SHIPPED_RISK = Path(__file__).with_name("weights") / "risk.json"
#: The shipped model for ``Reveal(learned_poses=True)`` (``laxray train-risk --learned-poses``).
SHIPPED_RISK_POSES = Path(__file__).with_name("weights") / "risk-poses.json"
#: The shipped chance that a push reveals the target, for ``Reveal(shown=...)``
#: (``laxray train-risk --label shown --solid``).
SHIPPED_SHOWN = Path(__file__).with_name("weights") / "shown.json"
#: The shipped model for a policy that also offers the pushes all the way (``sweep``, as
#: ``endgame-sweep`` does; ``laxray train-risk --sweep``).
SHIPPED_RISK_SWEEP = Path(__file__).with_name("weights") / "risk-sweep.json"


def shipped_risk_model(learned_poses: bool = False, sweep: bool = False) -> RiskModel:
    """The model shipped with the package: fitted on ``reveal``'s searches with equal pose
    weights, or (``learned_poses``) with the learned ones and the features weighted by them,
    or (``sweep``, equal weights only) on the searches of ``Reveal(sweep=True)``, whose pushes
    all the way are labelled too."""
    if learned_poses and sweep:
        raise ValueError("no shipped risk model for learned poses with sweep: train one with "
                         "laxray train-risk --learned-poses --sweep")
    return _shipped(bool(learned_poses), bool(sweep))


@lru_cache(maxsize=1)
def shipped_shown_model() -> RiskModel:
    """The shipped model of the chance that a push reveals the target (same features and form
    as the risk model, labelled by whether the push showed the target)."""
    return RiskModel.load(SHIPPED_SHOWN)


@lru_cache(maxsize=3)
def _shipped(learned_poses: bool, sweep: bool = False) -> RiskModel:
    if sweep:
        return RiskModel.load(SHIPPED_RISK_SWEEP)
    return RiskModel.load(SHIPPED_RISK_POSES if learned_poses else SHIPPED_RISK)


def fit_risk(x: np.ndarray, lost: np.ndarray, l2: float = 1.0, iterations: int | None = None,
             meta: dict[str, Any] | None = None, hidden: int = 0, seed: int = 0,
             features: tuple[str, ...] = FEATURES) -> RiskModel:
    """Fit a :class:`RiskModel` on the L2-penalised log-likelihood.

    Parameters
    ----------
    x : numpy.ndarray
        ``(n, len(FEATURES))`` feature rows.
    lost : numpy.ndarray
        1 where the push lost the search, else 0.
    l2 : float
        Penalty ``l2 / 2 * |w|^2`` on the weights of the standardised features and of the
        hidden units (not on the biases), against the summed log-likelihood.
    iterations : int, optional
        Newton steps of the logistic regression (default 50), or L-BFGS iterations of the
        network (default 300).
    meta : dict, optional
        Stored with the model.
    hidden : int
        Hidden ``tanh`` units (0: a logistic regression, fitted by Newton's method).
    seed : int
        Seed of the network's initial weights (the fit is otherwise deterministic).
    features : tuple of str
        The columns fitted on (:func:`feature_columns`; default all of :data:`FEATURES`).
    """
    x = np.asarray(x, float)
    y = np.asarray(lost, float).ravel()
    if x.ndim != 2 or x.shape[1] != len(FEATURES) or len(y) != len(x):
        raise ValueError(f"need rows of {len(FEATURES)} features and one label each, "
                         f"got {x.shape} and {y.shape}")
    if len(y) == 0 or y.min() == y.max():
        raise ValueError("need both lost and not-lost pushes to fit a risk model")
    if hidden < 0:
        raise ValueError(f"hidden units must be >= 0, got {hidden}")
    features = tuple(features)
    x = x[:, feature_columns(features)]
    mean, scale = x.mean(0), x.std(0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    if hidden:
        return _fit_network((x - mean) / scale, y, mean, scale, l2, hidden, seed,
                            300 if iterations is None else iterations, dict(meta or {}),
                            features)
    z = np.c_[np.ones(len(x)), (x - mean) / scale]
    w = np.zeros(z.shape[1])
    ridge = l2 * np.diag(np.r_[0.0, np.ones(len(w) - 1)])
    for _ in range(50 if iterations is None else iterations):
        p = 1.0 / (1.0 + np.exp(-np.clip(z @ w, -50, 50)))
        grad = z.T @ (p - y) + ridge @ w
        hess = (z * (p * (1 - p))[:, None]).T @ z + ridge
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-10:
            break
    return RiskModel(mean, scale, w[1:], float(w[0]), features, dict(meta or {}))


def _fit_network(z: np.ndarray, y: np.ndarray, mean: np.ndarray, scale: np.ndarray, l2: float,
                 units: int, seed: int, iterations: int, meta: dict[str, Any],
                 features: tuple[str, ...] = FEATURES) -> RiskModel:
    """One hidden ``tanh`` layer on standardised rows ``z``, by L-BFGS (scipy)."""
    from scipy.optimize import minimize

    n = z.shape[1]
    rng = np.random.default_rng(seed)
    bound = 1.0 / math.sqrt(n)
    w0 = np.r_[rng.uniform(-bound, bound, units * (n + 1)),
               rng.uniform(-1 / math.sqrt(units), 1 / math.sqrt(units), units + 1)]
    za = np.c_[z, np.ones(len(z))]
    cut = units * (n + 1)

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        hid = w[:cut].reshape(units, n + 1)
        out = w[cut:]
        a = np.tanh(za @ hid.T)
        logit = a @ out[:-1] + out[-1]
        # summed log-loss, stable: log(1 + e^t) - y t
        f = float(np.sum(np.logaddexp(0.0, logit) - y * logit))
        f += 0.5 * l2 * (float(np.sum(hid[:, :-1] ** 2)) + float(np.sum(out[:-1] ** 2)))
        d = 1.0 / (1.0 + np.exp(-np.clip(logit, -50, 50))) - y
        g_out = np.r_[a.T @ d + l2 * out[:-1], d.sum()]
        da = np.outer(d, out[:-1]) * (1.0 - a * a)
        g_hid = da.T @ za
        g_hid[:, :-1] += l2 * hid[:, :-1]
        return f, np.r_[g_hid.ravel(), g_out]

    res = minimize(loss, w0, jac=True, method="L-BFGS-B", options={"maxiter": iterations})
    w = res.x
    return RiskModel(mean, scale, w[cut:-1], float(w[-1]), features, meta,
                     w[:cut].reshape(units, n + 1))


def auc(lost: np.ndarray, score: np.ndarray) -> float:
    """Area under the ROC curve of ``score`` for ``lost`` (ties counted half)."""
    y = np.asarray(lost, bool).ravel()
    s = np.asarray(score, float).ravel()
    n1, n0 = int(y.sum()), int((~y).sum())
    if n1 == 0 or n0 == 0:
        return float("nan")
    order = np.argsort(s, kind="mergesort")
    sorted_s = s[order]
    # average 1-based rank over each run of equal scores
    first = np.r_[True, sorted_s[1:] != sorted_s[:-1]]
    run = np.cumsum(first) - 1
    starts = np.flatnonzero(first)
    ends = np.r_[starts[1:], len(s)]
    ranks = np.empty(len(s))
    ranks[order] = ((starts + ends + 1) / 2.0)[run]
    return float((ranks[y].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))
