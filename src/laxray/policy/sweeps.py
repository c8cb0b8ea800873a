"""What a planned push sweeps through, and which target poses stand in its way.

The push predictions (:func:`~laxray.policy.actions.predict`) assume nothing stands behind a
pushed body. These helpers say where that assumption is at risk: the horizontal segments a push
sweeps (the blade, the seen points of the bodies it moves, or a guessed footprint of those
bodies), and which enumerated target poses' footprints meet them.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..observation import Observation
from .actions import Action, BodyView


@nb.njit(cache=True)
def _collisions(poses, candidates, half_x, half_y, seg):
    """Which candidate poses' footprints meet one of the horizontal segments ``(y, x0, x1)``."""
    out = np.zeros(candidates.shape[0], dtype=np.bool_)
    reach = (half_x * half_x + half_y * half_y) ** 0.5
    for k in range(candidates.shape[0]):
        i = candidates[k]
        px = poses[i, 0]
        py = poses[i, 1]
        c = np.cos(poses[i, 2])
        s = np.sin(poses[i, 2])
        for m in range(seg.shape[0]):
            dy = seg[m, 0] - py
            if abs(dy) > reach or seg[m, 2] < px - reach or seg[m, 1] > px + reach:
                continue
            # the footprint's chord along this line: |c dx + s dy| <= a and |-s dx + c dy| <= b
            lo, hi = -np.inf, np.inf
            if abs(c) > 1e-12:
                u0, u1 = (-half_x - s * dy) / c, (half_x - s * dy) / c
                lo, hi = max(lo, min(u0, u1)), min(hi, max(u0, u1))
            elif abs(s * dy) > half_x:
                continue
            if abs(s) > 1e-12:
                w0, w1 = (c * dy - half_y) / s, (c * dy + half_y) / s
                lo, hi = max(lo, min(w0, w1)), min(hi, max(w0, w1))
            elif abs(c * dy) > half_y:
                continue
            if lo <= hi and lo <= seg[m, 2] - px and hi >= seg[m, 1] - px:
                out[k] = True
                break
    return out


def swept_segments(points: np.ndarray, shift: float, max_z: float,
                   bin_size: float = 0.005) -> np.ndarray:
    """Horizontal segments ``(y, x0, x1)`` that points sweep when moved ``shift`` along x.

    Points above ``max_z`` pass over the target and are left out; the rest are binned by depth
    ``y``, and each bin sweeps from its leftmost to its rightmost point, extended by the move.
    """
    pts = points[points[:, 2] <= max_z]
    if len(pts) == 0 or shift == 0:
        return np.zeros((0, 3))
    bins = np.floor(pts[:, 1] / bin_size).astype(np.int64)
    order = np.argsort(bins, kind="stable")
    bins, pts = bins[order], pts[order]
    starts = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    lo = np.minimum.reduceat(pts[:, 0], starts)
    hi = np.maximum.reduceat(pts[:, 0], starts)
    y = np.add.reduceat(pts[:, 1], starts) / np.diff(np.r_[starts, len(pts)])
    if shift > 0:
        hi = hi + shift
    else:
        lo = lo + shift
    return np.stack([y, lo, hi], axis=1)


def push_sweep(obs: Observation, action: Action, views: dict[int, BodyView],
               blade_thickness: float = 0.01, floor: bool = False) -> np.ndarray:
    """What a planned push sweeps through: the blade plate from the open front to its tip,
    and the seen points of every body it moves, as segments ``(y, x0, x1)``.

    ``floor``: every seen point stands for the column below it (the bodies are upright
    extrusions on the floor), so none is left out as passing over the target; else the
    points above the target's height are.
    """
    top = np.inf if floor else obs.target_size[2]
    segs = [swept_segments(views[m].points, d, top)
            for m, d in action.planned_moves if m in views]
    t2 = blade_thickness / 2
    x, travel = action.start[0], action.sign * action.distance
    ys = np.arange(0.0, action.start[1], 0.005)
    lo, hi = min(x, x + travel) - t2, max(x, x + travel) + t2
    segs.append(np.stack([ys, np.full_like(ys, lo), np.full_like(ys, hi)], axis=1))
    return np.concatenate(segs)


def guessed_sweep(obs: Observation, action: Action, views: dict[int, BodyView],
                  moved: bool = True, bin_size: float = 0.005) -> np.ndarray:
    """Segments ``(y, x0, x1)`` of the pushed bodies' guessed footprints, swept by the push.

    Each body is guessed to span its seen x range and to reach back from its nearest seen point
    by its seen width (the paper's occluders, square cuboids and cylinders, are as deep as they
    are wide). With ``moved=False`` the footprints where they stand now.
    """
    segs = []
    for m, d in action.planned_moves:
        v = views.get(m)
        if v is None:
            continue
        ys = np.arange(v.y_front, v.y_front + max(v.width, 0.02), bin_size)
        lo, hi = v.x_min, v.x_max
        if moved:
            lo, hi = (lo, hi + d) if d > 0 else (lo + d, hi)
        segs.append(np.stack([ys, np.full_like(ys, lo), np.full_like(ys, hi)], axis=1))
    return np.concatenate(segs) if segs else np.zeros((0, 3))
