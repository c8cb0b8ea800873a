"""How likely each target pose is, given the bodies the camera sees in front of it.

REVEAL's pose set holds every pose the views have not ruled out, each equally likely. Yet a
pose just behind a seen body's front face would put the target *inside* that body: the camera
shows a body's front and none of its back, but a body has a back, and the target cannot stand
where the body does. :func:`pose_weights` weighs each pose by the chance that no seen body
reaches back to it:

* a seen body of seen width ``w`` (the x extent of its seen points) is taken to be ``D = f w``
  deep from its nearest seen point, ``f`` uniform in ``depth_factor`` (a square cuboid or a
  cylinder fully seen is as deep as it is wide: ``f = 1``);
* a pose's footprint (sampled on a small grid) that lies behind the body's seen front, within
  its seen x range, at ``d`` behind the nearest seen point at the least, is clear of the body
  when ``D <= d``, with probability ``P(f <= d / w)``;
* a pose's weight is ``floor + (1 - floor)`` times the product of that chance over the seen
  bodies: ``floor`` keeps every pose the views allow possible, since seen widths and fronts
  are only what a partial view shows.

The weights read the observation only (its segmented bodies and the target's known size).
"""

from __future__ import annotations

import numpy as np

from .actions import BodyView

#: Footprint samples per side of the target's footprint.
SAMPLES = 4
#: Width (metres) of the x bins a body's seen front is taken over.
FRONT_BIN = 0.005
#: Metres a footprint point may lie in front of a body's seen front and still count as behind.
FRONT_TOL = 0.01


def footprint_points(poses: np.ndarray, size: tuple[float, float], n: int = SAMPLES,
                     ) -> np.ndarray:
    """``(k, n*n, 2)`` floor points on an ``n`` x ``n`` grid over each pose's footprint."""
    u = (np.arange(n) + 0.5) / n - 0.5
    gx, gy = np.meshgrid(u * size[0], u * size[1], indexing="ij")
    local = np.stack([gx.ravel(), gy.ravel()], axis=1)  # (m, 2)
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, 0:1] + c * local[None, :, 0] - s * local[None, :, 1]
    y = poses[:, 1:2] + s * local[None, :, 0] + c * local[None, :, 1]
    return np.stack([x, y], axis=2)


def _front(view: BodyView) -> tuple[np.ndarray, np.ndarray]:
    """The centres of the x bins a body's seen points fall in, and the nearest seen y in each."""
    x, y = view.points[:, 0], view.points[:, 1]
    lo = float(x.min())
    bins = np.floor((x - lo) / FRONT_BIN).astype(np.int64)
    front = np.full(int(bins.max()) + 1, np.inf)
    np.minimum.at(front, bins, y)
    centres = lo + (np.arange(len(front)) + 0.5) * FRONT_BIN
    ok = np.isfinite(front)
    return centres[ok], front[ok]


def clear_chance(points: np.ndarray, view: BodyView,
                 depth_factor: tuple[float, float]) -> np.ndarray:
    """Chance, per pose, that body ``view`` does not reach back to the pose's footprint
    ``points`` (``(k, m, 2)``): 1 where no footprint point lies behind its seen front."""
    x_min, x_max = view.x_min, view.x_max
    width = max(x_max - x_min, 0.01)
    y0 = view.y_front
    cx, fy = _front(view)
    px, py = points[..., 0], points[..., 1]
    inside = (px >= x_min) & (px <= x_max)
    front_at = np.interp(px, cx, fy)
    behind = inside & (py >= front_at - FRONT_TOL)
    d = np.where(behind, py - y0, np.inf).min(axis=1)
    lo, hi = depth_factor
    ratio = d / width
    if hi > lo:
        p = np.clip((ratio - lo) / (hi - lo), 0.0, 1.0)
    else:
        p = (ratio >= lo).astype(float)
    return np.where(np.isfinite(d), p, 1.0)


def pose_weights(poses: np.ndarray, target_size: tuple[float, ...], views: list[BodyView],
                 depth_factor: tuple[float, float] = (0.7, 1.3), floor: float = 0.1,
                 ) -> np.ndarray:
    """Weight of each pose ``(x, y, yaw)`` (``(k, 3)``): ``floor + (1 - floor)`` times the
    chance that no seen body in ``views`` reaches back to it (see the module's description).

    Parameters
    ----------
    poses : numpy.ndarray
        ``(k, 3)`` target poses in the shelf frame.
    target_size : tuple of float
        The target's ``(sx, sy, height)``.
    views : list of BodyView
        The segmented bodies of the observation.
    depth_factor : tuple of float
        Range of a body's depth as a multiple of its seen width.
    floor : float
        Weight, in [0, 1], of a pose every seen body is sure to reach.

    Returns
    -------
    numpy.ndarray
        ``(k,)`` weights in ``[floor, 1]``.
    """
    lo, hi = depth_factor
    if not 0.0 < lo <= hi:
        raise ValueError(f"depth_factor must be a range 0 < low <= high, got {depth_factor}")
    if not 0.0 <= floor <= 1.0:
        raise ValueError(f"floor must be in [0, 1], got {floor}")
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    chance = np.ones(len(poses))
    if len(poses) == 0:
        return chance
    points = footprint_points(poses, (float(target_size[0]), float(target_size[1])))
    for v in views:
        if len(v.points) >= 3:
            chance *= clear_chance(points, v, (float(lo), float(hi)))
    return floor + (1.0 - floor) * chance
