"""Push candidates from an observation, and the observation predicted after a push (IV-B).

Everything here works from what a robot has: the depth image, its segmentation, the target's
visible mask, the camera and the shelf. For each visible occluder and each direction:

* the blade starts at the body's edge (its visible points' extreme x, plus a small clearance),
  at a fixed low height, inserted to a depth proportional to the body's visible width
  (``insertion`` x width behind its front surface);
* the push distance is how far the body can go before it would meet something seen (another
  body's visible points in the depth band the body sweeps, or the target) or the wall;
* the blade's way in from the open front must be clear of every seen point;
* the depth image after the push is predicted by moving the body's pixels (back-projected,
  translated, re-projected) and filling the pixels it uncovers with the empty shelf, as if
  nothing stood behind it (the paper's assumption), or with a remembered depth where one is
  given (``background``: what earlier frames saw there, :mod:`laxray.policy.memory`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numba as nb
import numpy as np

from ..observation import Observation
from ..render import background

DIRECTIONS = ("left", "right")


@dataclass(frozen=True)
class BladeSpec:
    """The blade as the policy plans with it (the simulator has its own copy).

    Parameters
    ----------
    thickness : float
        Plate thickness, metres.
    height : float
        Plate height, metres.
    z : float
        Height of its lower edge above the floor.
    """

    thickness: float = 0.01
    height: float = 0.03
    z: float = 0.01


@dataclass(frozen=True)
class Action:
    """One push: the paper's ``a(t) = (D, d, (x, z))``.

    Attributes
    ----------
    label : int
        Segmentation label of the pushed body.
    direction : str
        ``"left"`` (-x) or ``"right"`` (+x).
    distance : float
        Blade travel, metres.
    start : tuple of float
        Blade tip start ``(x, y)`` in the shelf frame (the paper's lateral position and depth).
    approach : float
        Blade travel before it meets the body (the clearance it starts at); the body is
        expected to move ``distance - approach``.
    group : tuple of int
        Further labels the push is planned to carry along (bodies touching the pushed one in
        the direction of the push); empty for a push of one body.
    shifts : tuple of float
        Planned move of each body, the pushed one first then ``group``'s (unsigned); empty
        when they all move ``distance - approach``.
    carried : int
        How many of ``group``'s last labels are bodies the blade's plate (which runs from the
        open front to the tip) sweeps along in front of the pushed one, rather than bodies
        of the row it pushes (:func:`~laxray.policy.options.push_options`' ``carry``).
    """

    label: int
    direction: str
    distance: float
    start: tuple[float, float]
    approach: float = 0.0
    group: tuple[int, ...] = ()
    shifts: tuple[float, ...] = ()
    carried: int = 0

    @property
    def body_shift(self) -> float:
        """Expected signed displacement of the body along x."""
        return self.sign * max(self.distance - self.approach, 0.0)

    @property
    def sign(self) -> float:
        """-1 for left, +1 for right."""
        return -1.0 if self.direction == "left" else 1.0

    @property
    def planned_moves(self) -> list[tuple[int, float]]:
        """``(label, signed x displacement)`` the push is planned to give each body it moves,
        the pushed one first, then ``group``'s."""
        members = [self.label, *self.group]
        each = ([self.sign * abs(v) for v in self.shifts] if self.shifts
                else [self.body_shift] * len(members))
        return list(zip(members, each, strict=True))

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        out = {"label": int(self.label), "direction": self.direction,
               "distance": float(self.distance), "start": [float(v) for v in self.start],
               "approach": float(self.approach)}
        if self.group:
            out["group"] = [int(g) for g in self.group]
        if self.shifts:
            out["shifts"] = [float(v) for v in self.shifts]
        if self.carried:
            out["carried"] = int(self.carried)
        return out

    @classmethod
    def from_dict(cls, d: dict) -> Action:
        """Inverse of :meth:`to_dict`."""
        return cls(int(d["label"]), d["direction"], float(d["distance"]),
                   (float(d["start"][0]), float(d["start"][1])), float(d.get("approach", 0.0)),
                   tuple(int(g) for g in d.get("group", ())),
                   tuple(float(v) for v in d.get("shifts", ())), int(d.get("carried", 0)))


@dataclass(frozen=True, eq=False)
class BodyView:
    """What the observation shows of one segmented body.

    Attributes
    ----------
    label : int
    pixels : numpy.ndarray
        Flat pixel indices.
    points : numpy.ndarray
        ``(n, 3)`` world points of those pixels.
    """

    label: int
    pixels: np.ndarray
    points: np.ndarray

    @property
    def x_min(self) -> float:
        """Leftmost visible point."""
        return float(self.points[:, 0].min())

    @property
    def x_max(self) -> float:
        """Rightmost visible point."""
        return float(self.points[:, 0].max())

    @property
    def y_front(self) -> float:
        """Nearest visible depth into the shelf."""
        return float(self.points[:, 1].min())

    @property
    def width(self) -> float:
        """Visible extent across the shelf."""
        return self.x_max - self.x_min


def body_views(obs: Observation, min_pixels: int = 4) -> list[BodyView]:
    """Every segmented body except the target, with its world points (NaN pixels dropped)."""
    seg = obs.segmentation
    if seg is None:
        raise ValueError("the observation has no segmentation (segment the depth image first)")
    flat = seg.ravel()
    depth = obs.depth.ravel()
    target_labels = set(np.unique(seg[obs.target_mask]).tolist()) - {0}
    order = np.argsort(flat, kind="stable")
    sorted_labels = flat[order]
    labels, starts = np.unique(sorted_labels, return_index=True)
    ends = np.append(starts[1:], len(flat))
    rays = _rays(obs)
    origin = obs.camera.position
    views = []
    for lab, a, b in zip(labels, starts, ends, strict=True):
        if lab <= 0 or lab in target_labels:
            continue
        pix = order[a:b]
        d = depth[pix]
        ok = np.isfinite(d)
        pix = pix[ok]
        if len(pix) < min_pixels:
            continue
        pts = origin + d[ok, None] * rays[pix]
        views.append(BodyView(int(lab), pix, pts))
    return views


_RAYS: dict[bytes, np.ndarray] = {}


def _rays(obs: Observation) -> np.ndarray:
    key = obs.camera.key
    r = _RAYS.get(key)
    if r is None:
        if len(_RAYS) > 16:
            _RAYS.clear()
        r = obs.camera.ray_directions().reshape(-1, 3)
        _RAYS[key] = r
    return r


def world_points(obs: Observation) -> np.ndarray:
    """``(h * w, 3)`` world point of every pixel (NaN where no reading)."""
    return obs.camera.position + obs.depth.ravel()[:, None].astype(float) * _rays(obs)


def seen_points(obs: Observation, views: list[BodyView]) -> tuple[np.ndarray, np.ndarray]:
    """Every seen object point and its owner: the body's label, -1 for the target."""
    pts = [v.points for v in views]
    owner = [np.full(len(v.points), v.label) for v in views]
    if obs.target_mask.any():
        tp = world_points(obs)[obs.target_mask.ravel()]
        tp = tp[np.isfinite(tp).all(axis=1)]
        pts.append(tp)
        owner.append(np.full(len(tp), -1))
    return np.concatenate(pts), np.concatenate(owner)


def candidates(obs: Observation, blade: BladeSpec = BladeSpec(), insertion: float = 0.5,
               clearance: float = 0.005, min_distance: float = 0.01,
               max_distance: float = 0.3, views: list[BodyView] | None = None) -> list[Action]:
    """Every feasible push of a visible occluder, left and right.

    Parameters
    ----------
    obs : Observation
        With a segmentation.
    blade : BladeSpec
        Blade geometry.
    insertion : float
        Blade tip depth behind the body's front surface, as a multiple of its visible width.
    clearance : float
        Gap kept between the blade and the body, and between bodies at the end of a push.
    min_distance, max_distance : float
        Pushes shorter than ``min_distance`` are dropped; longer ones are capped.
    views : list of BodyView, optional
        Precomputed :func:`body_views`.

    Returns
    -------
    list of Action
    """
    views = body_views(obs) if views is None else views
    if not views:
        return []
    hw = obs.shelf.width / 2
    # every seen object point (occluders and the target), for obstacles and the blade's way in
    pts_all, owner = seen_points(obs, views)
    out = []
    t2 = blade.thickness / 2
    for v in views:
        x0, x1, yf, w = v.x_min, v.x_max, v.y_front, v.width
        y_back = yf + max(w, 0.02)
        y_tip = min(yf + insertion * max(w, 0.02), obs.shelf.depth - 1e-3)
        others = owner != v.label
        band = others & (pts_all[:, 1] > yf - clearance) & (pts_all[:, 1] < y_back + clearance)
        for direction in DIRECTIONS:
            if direction == "right":
                xs = x0 - clearance - t2
                ahead = band & (pts_all[:, 0] > x1 - 1e-3)
                room = (pts_all[ahead, 0].min() if ahead.any() else math.inf) - x1 - clearance
                room = min(room, hw - x1 - clearance)
            else:
                xs = x1 + clearance + t2
                ahead = band & (pts_all[:, 0] < x0 + 1e-3)
                room = x0 - (pts_all[ahead, 0].max() if ahead.any() else -math.inf) - clearance
                room = min(room, x0 + hw - clearance)
            dist = min(room, max_distance)
            if dist < min_distance or not (-hw + t2 <= xs <= hw - t2):
                continue
            # the blade's way in: a plate from the front to the tip at x = xs
            lane = others & (np.abs(pts_all[:, 0] - xs) < t2 + clearance) & (pts_all[:, 1] < y_tip)
            if lane.any():
                continue
            out.append(Action(v.label, direction, float(dist + clearance),
                              (float(xs), float(y_tip)), clearance))
    return out


@nb.njit(cache=True)
def _move_pixels(depth, seg, label, pixels, pts, shift, bg, w2c, fx, fy, cx, cy):
    labels = np.full(pixels.shape[0], label, dtype=np.int32)
    shifts = np.full(pixels.shape[0], shift)
    return _move_group(depth, seg, labels, pixels, pts, shifts, bg, w2c, fx, fy, cx, cy)


@nb.njit(cache=True)
def _move_group(depth, seg, labels, pixels, pts, shifts, bg, w2c, fx, fy, cx, cy):
    """Every given pixel cleared to the empty shelf, then its point moved by its ``shifts``
    along x and splatted back (nearest surface wins); ``labels`` per pixel."""
    height, width = depth.shape
    nd = depth.copy()
    ns = seg.copy()
    for i in range(pixels.shape[0]):
        p = pixels[i]
        v = p // width
        u = p - v * width
        nd[v, u] = bg[v, u]
        ns[v, u] = 0
    for i in range(pixels.shape[0]):
        label = labels[i]
        px = pts[i, 0] + shifts[i]
        py = pts[i, 1]
        pz = pts[i, 2]
        xc = w2c[0, 0] * px + w2c[0, 1] * py + w2c[0, 2] * pz + w2c[0, 3]
        yc = w2c[1, 0] * px + w2c[1, 1] * py + w2c[1, 2] * pz + w2c[1, 3]
        zc = w2c[2, 0] * px + w2c[2, 1] * py + w2c[2, 2] * pz + w2c[2, 3]
        if zc <= 1e-6:
            continue
        uf = fx * xc / zc + cx
        vf = fy * yc / zc + cy
        vv = int(math.floor(vf + 0.5))
        if vv < 0 or vv >= height:
            continue
        # splat to both neighbouring columns so a lateral move leaves no holes
        for uu in (int(math.floor(uf)), int(math.ceil(uf))):
            if 0 <= uu < width and not (zc >= nd[vv, uu]):
                nd[vv, uu] = zc
                ns[vv, uu] = label
    return nd, ns


def predict(obs: Observation, action: Action, view: BodyView | None = None,
            background: np.ndarray | None = None) -> Observation:
    """The observation expected after ``action``, assuming nothing stands behind the body.

    The target mask loses the pixels the moved body would cover. ``background`` (an ``(h, w)``
    depth image, NaN where unknown: a :class:`~laxray.policy.memory.BackgroundMemory`'s) is
    what the pixels the body vacates show where it has a value; elsewhere they show the empty
    shelf.
    """
    if action.group:
        return predict_group(obs, action, background=background)
    if view is None:
        view = next((v for v in body_views(obs) if v.label == action.label), None)
        if view is None:
            raise ValueError(f"no visible body with label {action.label}")
    depth, seg = _move_pixels(obs.depth, obs.segmentation, np.int32(action.label), view.pixels,
                              view.points, action.body_shift, _fill(obs, background),
                              np.ascontiguousarray(obs.camera.world_to_camera), obs.camera.fx,
                              obs.camera.fy, obs.camera.cx, obs.camera.cy)
    mask = obs.target_mask & (seg != action.label)
    return replace(obs, depth=depth, segmentation=seg, target_mask=mask, amodal_mask=None)


def _background32(obs: Observation) -> np.ndarray:
    return background(obs.camera, obs.shelf)[0].astype(np.float32)


def _fill(obs: Observation, remembered: np.ndarray | None) -> np.ndarray:
    """What a vacated pixel shows: the remembered depth where there is one, else the shelf."""
    shelf = _background32(obs)
    if remembered is None:
        return shelf
    if remembered.shape != shelf.shape:
        raise ValueError(f"background of shape {remembered.shape} for a {shelf.shape} image")
    return np.where(np.isfinite(remembered), remembered, shelf).astype(np.float32)


def predict_group(obs: Observation, action: Action,
                  views: dict[int, BodyView] | None = None,
                  background: np.ndarray | None = None) -> Observation:
    """:func:`predict` for a push that carries ``action.group`` along with its body."""
    if views is None:
        views = {v.label: v for v in body_views(obs)}
    members = [action.label, *action.group]
    missing = [m for m in members if m not in views]
    if missing:
        raise ValueError(f"no visible body with label {missing[0]}")
    pixels = np.concatenate([views[m].pixels for m in members])
    pts = np.concatenate([views[m].points for m in members])
    labels = np.concatenate([np.full(len(views[m].pixels), m, dtype=np.int32)
                             for m in members])
    shifts = np.concatenate([np.full(len(views[m].pixels), d) for m, d in action.planned_moves])
    depth, seg = _move_group(obs.depth, obs.segmentation, labels, pixels, pts,
                             shifts, _fill(obs, background),
                             np.ascontiguousarray(obs.camera.world_to_camera), obs.camera.fx,
                             obs.camera.fy, obs.camera.cx, obs.camera.cy)
    mask = obs.target_mask & ~np.isin(seg, members)
    return replace(obs, depth=depth, segmentation=seg, target_mask=mask, amodal_mask=None)
