"""What a seen point says about the floor below it: the target cannot stand there.

Every body on the shelf is an upright extrusion standing on the floor (:class:`laxray.scene.Body`),
so a point the camera sees on a body at ``(x, y, z)`` means the body fills ``(x, y)`` from the
floor up to ``z``. A camera above the shelf sees the tops of most bodies, and of bodies behind
others where they stand taller: those points mark floor where no target can be. The pose set
of the views alone (:class:`~laxray.perception.occupancy.ExactOccupancy`) knows only that a
pose is hidden; it keeps poses inside a body whose top the camera sees, often half of the
poses a first view leaves open. :func:`inside_seen` rules those out.

The footprint a pose is tested with is the target's, shrunk by ``margin`` on every side, so
that a point at the target's own edge (a pixel mixed between the target and a body) or a few
millimetres of depth noise do not rule out the true pose. Only the observation is read: the
segmented bodies' points (the target's own pixels are not a body's).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..observation import Observation
from .actions import BodyView

#: Grid (metres) the seen points' floor projections are snapped to before they are tested.
CELL = 0.002


def floor_points(views: list[BodyView], cell: float = CELL, support: int = 1) -> np.ndarray:
    """``(n, 2)`` distinct floor projections of the bodies' seen points, snapped to ``cell``.

    ``support``: a cell is kept only where at least that many of the nine cells around it
    (itself included) hold a point, so that a lone point (a noisy reading at an edge) is not
    taken for a body; 1 keeps every cell.
    """
    if support < 1:
        raise ValueError(f"support must be at least 1, got {support}")
    if not views:
        return np.zeros((0, 2))
    xy = np.concatenate([v.points[:, :2] for v in views])
    xy = xy[np.isfinite(xy).all(axis=1)]
    if not len(xy):
        return np.zeros((0, 2))
    cells = np.unique(np.round(xy / cell).astype(np.int64), axis=0)
    if support > 1:
        lo = cells.min(axis=0) - 1
        idx = cells - lo
        grid = np.zeros(tuple(idx.max(axis=0) + 2), np.int32)
        grid[idx[:, 0], idx[:, 1]] = 1
        near = sum(np.roll(np.roll(grid, dx, 0), dy, 1) for dx in (-1, 0, 1) for dy in (-1, 0, 1))
        cells = cells[near[idx[:, 0], idx[:, 1]] >= support]
    return cells.astype(np.float64) * cell


@nb.njit(cache=True)
def _inside(poses, which, hx, hy, pts):
    out = np.zeros(which.shape[0], dtype=np.bool_)
    r2 = hx * hx + hy * hy
    for k in range(which.shape[0]):
        i = which[k]
        x, y, yaw = poses[i, 0], poses[i, 1], poses[i, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        for j in range(pts.shape[0]):
            dx = pts[j, 0] - x
            dy = pts[j, 1] - y
            if dx * dx + dy * dy > r2:
                continue
            if abs(c * dx + s * dy) < hx and abs(-s * dx + c * dy) < hy:
                out[k] = True
                break
    return out


def inside_seen(poses: np.ndarray, which: np.ndarray, target_size: tuple[float, ...],
                points: np.ndarray, margin: float = 0.005) -> np.ndarray:
    """Which of the poses ``poses[which]`` would put the target over a seen body's point.

    Parameters
    ----------
    poses : numpy.ndarray
        ``(n, 3)`` target poses ``(x, y, yaw)`` in the shelf frame.
    which : numpy.ndarray
        Indices into ``poses`` of the poses to test.
    target_size : tuple of float
        The target's ``(sx, sy, ...)``: its footprint before ``yaw``.
    points : numpy.ndarray
        ``(m, 2)`` floor points a seen body stands on (:func:`floor_points`).
    margin : float
        Metres the footprint is shrunk by on every side before it is tested.

    Returns
    -------
    numpy.ndarray
        Bool per tested pose: True where some point lies inside its shrunk footprint.
    """
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    hx, hy = target_size[0] / 2 - margin, target_size[1] / 2 - margin
    which = np.ascontiguousarray(which, dtype=np.int64)
    if hx <= 0 or hy <= 0 or not len(points) or not len(which):
        return np.zeros(len(which), dtype=bool)
    return _inside(np.ascontiguousarray(poses, dtype=np.float64), which, float(hx), float(hy),
                   np.ascontiguousarray(points, dtype=np.float64))


@nb.njit(cache=True)
def _columns(xyz, lab, nlab, w2c, fx, fy, cx, cy, height, width, step):
    out = np.full((nlab, height, width), np.inf, dtype=np.float32)
    for i in range(xyz.shape[0]):
        px, py, top = xyz[i, 0], xyz[i, 1], xyz[i, 2]
        k = lab[i]
        z = top
        while z >= 0.0:
            xc = w2c[0, 0] * px + w2c[0, 1] * py + w2c[0, 2] * z + w2c[0, 3]
            yc = w2c[1, 0] * px + w2c[1, 1] * py + w2c[1, 2] * z + w2c[1, 3]
            zc = w2c[2, 0] * px + w2c[2, 1] * py + w2c[2, 2] * z + w2c[2, 3]
            z -= step
            if zc <= 1e-6:
                continue
            uf = fx * xc / zc + cx
            vf = fy * yc / zc + cy
            vv = int(math.floor(vf + 0.5))
            uu = int(math.floor(uf + 0.5))
            if 0 <= vv < height and 0 <= uu < width and zc < out[k, vv, uu]:
                out[k, vv, uu] = zc
    return out


class Columns:
    """The depth the columns below the seen points of each body would show, per body.

    A body seen at ``(x, y, z)`` fills ``(x, y)`` from the floor up to ``z``; where another
    body now stands in front of that column, the camera sees the column once that body is
    pushed away. :meth:`fill` is what the pixels a push vacates show, as far as the seen bodies
    it does not move tell: their columns, else nothing (``inf``).

    Parameters
    ----------
    obs : Observation
        The frame (its camera).
    views : list of BodyView
        Its segmented bodies.
    step : float
        Metres between the heights each column is sampled at.
    """

    def __init__(self, obs: Observation, views: list[BodyView], step: float = 0.002) -> None:
        self.labels = [v.label for v in views]
        cam = obs.camera
        shape = (int(cam.height), int(cam.width))
        self._shape = shape
        xyz, lab = [], []
        for k, v in enumerate(views):
            p = v.points[np.isfinite(v.points).all(axis=1)]
            if not len(p):
                continue
            cells = np.round(p[:, :2] / CELL).astype(np.int64)
            # the highest seen point over each floor cell: the column below it
            order = np.lexsort((-p[:, 2], cells[:, 1], cells[:, 0]))
            cells, p = cells[order], p[order]
            first = np.ones(len(p), bool)
            first[1:] = (cells[1:] != cells[:-1]).any(axis=1)
            xyz.append(p[first])
            lab.append(np.full(int(first.sum()), k, np.int64))
        w2c = np.ascontiguousarray(cam.world_to_camera, dtype=np.float64)
        if not xyz:  # no body, or none with a finite point
            self._depth = np.full((len(views), *shape), np.inf, np.float32)
            return
        d = _columns(np.concatenate(xyz), np.concatenate(lab), len(views), w2c,
                     float(cam.fx), float(cam.fy), float(cam.cx), float(cam.cy),
                     shape[0], shape[1], float(step))
        # a pixel at a column's edge may see past it: kept only with its four neighbours
        fin = np.isfinite(d)
        inner = fin.copy()
        inner[:, 1:, :] &= fin[:, :-1, :]
        inner[:, :-1, :] &= fin[:, 1:, :]
        inner[:, :, 1:] &= fin[:, :, :-1]
        inner[:, :, :-1] &= fin[:, :, 1:]
        d[~inner] = np.inf
        self._depth = d

    def fill(self, moved: tuple[int, ...] | set[int],
             pixels: np.ndarray | None = None) -> np.ndarray:
        """``(h, w)`` nearest column depth of the seen bodies not in ``moved`` (inf: none), at
        the flat ``pixels`` only when they are given (inf elsewhere)."""
        return self.nearest(moved, pixels)[0]

    def nearest(self, moved: tuple[int, ...] | set[int], pixels: np.ndarray | None = None,
                ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`fill`, and the label of the body whose column it is (0: none)."""
        depth = np.full(self._shape, np.inf, np.float32)
        owner = np.zeros(self._shape, np.int32)
        keep = [k for k, lab in enumerate(self.labels) if lab not in moved]
        if not keep:
            return depth, owner
        flat = self._depth.reshape(len(self.labels), -1)
        pix = np.arange(flat.shape[1]) if pixels is None else np.asarray(pixels, np.int64)
        d = flat[np.ix_(keep, pix)]
        k = d.argmin(axis=0)
        best = d[k, np.arange(len(pix))]
        labels = np.asarray([self.labels[i] for i in keep], np.int32)[k]
        depth.ravel()[pix] = best
        owner.ravel()[pix] = np.where(np.isfinite(best), labels, 0)
        return depth, owner
