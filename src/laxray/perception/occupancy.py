"""Exact target occupancy: X-RAY style pose enumeration, computed instead of learned.

Target poses on the shelf floor (x positions x depths x rotations, at least the paper's
14 x 16 x 8 = 1792) are rendered once per camera, shelf and target size, and stored sparsely:
for each pose, the pixels the target would cover (its amodal mask) and its depth there.

The truth is never exactly on the grid, so a pose stands for every target pose within half a
grid step of it. Each grid pose is therefore rendered three times: the target itself (whose
masks are summed into ``p_t``), a *core* box that fits inside every target pose it stands for,
and a *grown* box that contains them all. A pose is kept when

* no core pixel would be seen in front of an observed surface that is not the target
  (nearer by more than ``depth_tol``); a core pixel is "seen" there if the depth image says
  something stands further back than the core would;
* every observed target pixel lies inside the grown box's mask (up to ``mask_tol`` of them).

Because core is inside the truth and the truth inside grown, the grid pose nearest the true
pose always passes both tests: the true location always carries mass, whatever the grid. A finer
grid makes core and grown tighter and the distribution sharper. ``p_t`` is the sum of the kept
poses' amodal masks, normalised. The test for all poses is one compiled pass over their pixels.

**Bare shelf.** A kept grid pose's whole amodal mask is summed although only its core had to
be hidden, so the sum spills onto pixels where the camera sees the empty shelf (floor, walls,
back) at the empty shelf's own depth (:func:`laxray.render.background`). No target can cover
such a pixel: a target there stands in front of that surface, and the first surface along the
ray would be the target's (or something nearer), not the shelf. ``p_t`` is therefore zeroed
on every pixel whose observed depth is at least the empty shelf's depth less ``depth_tol``
(:func:`bare_shelf_pixels`), before normalising. The test uses depth alone (a real frame has no
segmentation); a pixel without a reading (NaN) is unknown, not bare, and the target's own
visible pixels are never bare. It is exact up to the pose test's own tolerance: along the ray
the first surface is at the observed depth, which is no deeper than a target covering the
pixel (seen, or hidden by something nearer), so the true target loses a pixel only where its
own surface lies within ``depth_tol`` of the empty shelf's, where the pose test, too, takes
the two for one surface.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np

from ..camera import Camera
from ..geometry import box_vertices, boxes_vertices
from ..observation import Observation
from ..render import _hit, _pixel_box, background
from ..scene import Shelf


@dataclass(frozen=True)
class GridSpec:
    """How finely target poses are enumerated.

    Parameters
    ----------
    nx, ny, nrot : int
        Positions across the shelf, depths into it, and rotations about the vertical.
    """

    nx: int = 14
    ny: int = 16
    nrot: int = 8

    def __post_init__(self) -> None:
        for name in ("nx", "ny", "nrot"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"grid {name} must be a positive integer, got {v!r}")

    @property
    def size(self) -> int:
        """Number of poses."""
        return self.nx * self.ny * self.nrot


#: The paper's enumeration (Section IV-A).
PAPER_GRID = GridSpec(14, 16, 8)
#: The default enumeration: the paper's. Finer grids sharpen the distribution at a cost.
DEFAULT_GRID = PAPER_GRID
FINE_GRID = GridSpec(28, 32, 8)


@nb.njit(cache=True)
def _pose_pixels(o, rot, w2c, fx, fy, cx, cy, width, height, foot, top):
    """Pixels and depths of every pose's amodal mask, flattened with offsets."""
    n = foot.shape[0]
    boxes = np.empty((n, 4), dtype=np.int64)
    total = 0
    for i in range(n):
        u0, u1, v0, v1 = _pixel_box(o, w2c, fx, fy, cx, cy, width, height, foot[i], 4, 0.0, top)
        boxes[i, 0] = u0
        boxes[i, 1] = u1
        boxes[i, 2] = v0
        boxes[i, 3] = v1
        total += max(0, u1 - u0) * max(0, v1 - v0)
    index = np.empty(total, dtype=np.int32)
    depth = np.empty(total, dtype=np.float32)
    start = np.zeros(n + 1, dtype=np.int64)
    k = 0
    for i in range(n):
        for v in range(boxes[i, 2], boxes[i, 3]):
            b = (v - cy) / fy
            for u in range(boxes[i, 0], boxes[i, 1]):
                a = (u - cx) / fx
                dx = rot[0, 0] * a + rot[0, 1] * b + rot[0, 2]
                dy = rot[1, 0] * a + rot[1, 1] * b + rot[1, 2]
                dz = rot[2, 0] * a + rot[2, 1] * b + rot[2, 2]
                lam, _, _, _ = _hit(o, dx, dy, dz, foot[i], 4, 0.0, top)
                if lam < math.inf:
                    index[k] = v * width + u
                    depth[k] = lam
                    k += 1
        start[i + 1] = k
    return index[:k].copy(), depth[:k].copy(), start


@nb.njit(cache=True)
def _consistency(depth_flat, mask_flat, n_mask, core_index, core_depth, core_start, grown_index,
                 grown_start, depth_tol, core_tol, mask_tol):
    """Per pose: core pixels seen in front of a non-target surface, observed target pixels
    outside the grown mask, and whether the pose is kept."""
    n = core_start.shape[0] - 1
    violations = np.zeros(n)
    missing = np.zeros(n)
    keep = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        bad = 0
        for j in range(core_start[i], core_start[i + 1]):
            p = core_index[j]
            # NaN (no reading) says nothing: the comparison is false
            if not mask_flat[p] and core_depth[j] < depth_flat[p] - depth_tol:
                bad += 1
        area = core_start[i + 1] - core_start[i]
        violations[i] = bad / area if area > 0 else 0.0
        ok = violations[i] <= core_tol
        if n_mask > 0:
            inside = 0
            for j in range(grown_start[i], grown_start[i + 1]):
                if mask_flat[grown_index[j]]:
                    inside += 1
            missing[i] = (n_mask - inside) / n_mask
            ok = ok and missing[i] <= mask_tol
        keep[i] = ok
    return violations, missing, keep


@nb.njit(cache=True)
def _bare(depth_flat, mask_flat, background_flat, tol):
    """Pixels read at least as deep as the empty shelf less ``tol`` (NaN compares false)."""
    out = np.zeros(depth_flat.shape[0], dtype=np.bool_)
    for p in range(depth_flat.shape[0]):
        out[p] = depth_flat[p] >= background_flat[p] - tol and not mask_flat[p]
    return out


def bare_shelf_pixels(depth: np.ndarray, camera: Camera, shelf: Shelf, tol: float = 0.005,
                      target_mask: np.ndarray | None = None) -> np.ndarray:
    """Pixels that show the bare shelf at its own depth, where no target can be.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(h, w)`` observed (or predicted) depth, metres; NaN where there is no reading.
    camera : Camera
        The camera that took it.
    shelf : Shelf
        The shelf's interior size.
    tol : float
        A reading at least the empty shelf's depth (:func:`laxray.render.background`, cached per
        camera and shelf) less ``tol`` counts as the shelf. One-sided: a reading deeper than
        the shelf also says nothing stands in front of it.
    target_mask : numpy.ndarray, optional
        The target's visible pixels, never bare.

    Returns
    -------
    numpy.ndarray
        ``(h, w)`` bool. NaN readings (unknown) and pixels outside the shelf's view are False.
    """
    bg = background(camera, shelf)[0]
    d = np.ascontiguousarray(depth, dtype=np.float32)
    if d.shape != bg.shape:
        raise ValueError(f"depth image is {d.shape[1]} x {d.shape[0]} but the camera is "
                         f"{bg.shape[1]} x {bg.shape[0]}")
    m = (np.zeros(d.size, dtype=bool) if target_mask is None
         else np.ascontiguousarray(target_mask, dtype=bool).ravel())
    return _bare(d.ravel(), m, bg.ravel(), float(tol)).reshape(bg.shape)


@nb.njit(cache=True)
def _zero(acc, exclude_flat):
    """``acc[exclude] = 0`` in place (numpy's boolean assignment is 20 times slower here)."""
    for p in range(acc.shape[0]):
        if exclude_flat[p]:
            acc[p] = 0.0


@nb.njit(cache=True)
def _accumulate(index, start, keep, npix):
    acc = np.zeros(npix)
    for i in range(keep.shape[0]):
        if keep[i]:
            for j in range(start[i], start[i + 1]):
                acc[index[j]] += 1.0
    return acc


@dataclass(frozen=True, eq=False)
class PoseTable:
    """Every enumerated target pose and the pixels it covers, for one camera, shelf and target.

    Attributes
    ----------
    poses : numpy.ndarray
        ``(n, 3)`` pose ``(x, y, yaw)`` in the shelf frame.
    index, depth, start : numpy.ndarray
        Pose ``i`` covers flat pixels ``index[start[i]:start[i+1]]`` at target depths
        ``depth[start[i]:start[i+1]]``.
    core_index, core_depth, core_start : numpy.ndarray
        The same for the core box of each pose.
    grown_index, grown_start : numpy.ndarray
        Pixels of the grown box of each pose.
    shape : tuple of int
        Image ``(height, width)``.
    """

    poses: np.ndarray
    index: np.ndarray
    depth: np.ndarray
    start: np.ndarray
    core_index: np.ndarray
    core_depth: np.ndarray
    core_start: np.ndarray
    grown_index: np.ndarray
    grown_start: np.ndarray
    shape: tuple[int, int]

    def __len__(self) -> int:
        return len(self.poses)

    @property
    def areas(self) -> np.ndarray:
        """Amodal pixel count of each pose."""
        return np.diff(self.start)

    @cached_property
    def cells(self) -> np.ndarray:
        """``(n, 3)``: how far each grid pose's cell reaches from it, ``(hx, hy, dyaw)``: half
        the grid's steps in x and y among the poses of its yaw, and half its yaw step (the
        targets a pose stands for, turns near a wall aside; 0 along an axis of one value)."""
        out = np.zeros((len(self.poses), 3))
        yaws = np.unique(self.poses[:, 2])
        out[:, 2] = 0.5 * float(np.min(np.diff(yaws))) if len(yaws) > 1 else 0.0
        for yaw in yaws:
            rows = self.poses[:, 2] == yaw
            for axis in (0, 1):
                values = np.unique(self.poses[rows, axis])
                out[rows, axis] = 0.5 * float(np.min(np.diff(values))) if len(values) > 1 else 0.0
        return out

    def mask(self, i: int) -> np.ndarray:
        """Amodal mask of pose ``i``."""
        m = np.zeros(self.shape[0] * self.shape[1], dtype=bool)
        m[self.index[self.start[i]:self.start[i + 1]]] = True
        return m.reshape(self.shape)

    def occupancy(self, keep: np.ndarray, exclude: np.ndarray | None = None) -> np.ndarray:
        """Sum of the kept poses' amodal masks (unnormalised), shape ``shape``.

        ``exclude`` (bool, shape ``shape``): pixels set to zero, e.g. :func:`bare_shelf_pixels`.
        """
        acc = _accumulate(self.index, self.start, keep, self.shape[0] * self.shape[1])
        if exclude is not None:
            _zero(acc, np.ascontiguousarray(exclude, dtype=bool).ravel())
        return acc.reshape(self.shape)


def _slack(a: float, b: float, hx: float, hy: float, yaw: float, delta: float,
           ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Half sizes of the core and grown boxes of a grid pose.

    The pose stands for targets within ``hx``, ``hy`` of its centre (world axes) and ``delta``
    of its yaw. Core: inside all of them; grown: containing all of them.
    """
    c, s = math.cos(delta), math.sin(delta)
    # offset bound along the box axes, worst case over the yaws the pose stands for
    angles = np.linspace(yaw - delta, yaw + delta, 9)
    rx = float(np.max(hx * np.abs(np.cos(angles)) + hy * np.abs(np.sin(angles))))
    ry = float(np.max(hx * np.abs(np.sin(angles)) + hy * np.abs(np.cos(angles))))
    det = c * c - s * s
    ca = (c * (a - rx) - s * (b - ry)) / det
    cb = (c * (b - ry) - s * (a - rx)) / det
    grown = (rx + a * c + b * s, ry + a * s + b * c)
    return (max(ca, 0.0), max(cb, 0.0)), grown


def turn_matched(grid: GridSpec | None, target_size: tuple[float, float, float]) -> GridSpec:
    """``grid`` with the rotation step a square target gets, whatever the target's footprint.

    A grid's ``nrot`` rotations span the footprint's period: a quarter turn for a square, a
    half turn for any other rectangle, so 8 rotations are 11.25 degrees apart for the cube but
    22.5 for a 2:1 box. A grid pose stands for every yaw within half a step of its own, and
    its core box (the part inside all of them, which decides whether the pose can be ruled out
    at all) shrinks with that half step: for a non-square box on the paper's grid it vanishes
    along one axis at every yaw (a 1:2 box: 65 % of the poses have no core pixel, so no view
    of the empty shelf where they stand ever rules them out). This doubles ``nrot`` for a
    non-square footprint, which keeps the square's step; a square's grid is returned as it is.
    """
    grid = grid or DEFAULT_GRID
    sx, sy = float(target_size[0]), float(target_size[1])
    if abs(sx - sy) < 1e-9:
        return grid
    return GridSpec(grid.nx, grid.ny, 2 * grid.nrot)


_TABLES: OrderedDict[tuple, PoseTable] = OrderedDict()


def _camera_args(camera: Camera) -> tuple:
    """The camera's pose and intrinsics as :func:`_pose_pixels` takes them."""
    return (camera.position, camera.rotation, np.ascontiguousarray(camera.world_to_camera),
            camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)


def pose_table(camera: Camera, shelf: Shelf, target_size: tuple[float, float, float],
               grid: GridSpec | None = None) -> PoseTable:
    """The (cached) pose table for a camera, shelf, target size and grid."""
    grid = grid or DEFAULT_GRID
    key = (camera.key, shelf.width, shelf.depth, shelf.height, tuple(target_size), grid)
    hit = _TABLES.get(key)
    if hit is not None:
        _TABLES.move_to_end(key)
        return hit
    sx, sy, h = (float(v) for v in target_size)
    a, b = sx / 2, sy / 2
    hw = shelf.width / 2
    period = math.pi / 2 if abs(sx - sy) < 1e-9 else math.pi
    delta = 0.5 * period / grid.nrot
    poses, full, core, grown = [], [], [], []
    for k in range(grid.nrot):
        yaw = k * period / grid.nrot
        ex = a * abs(math.cos(yaw)) + b * abs(math.sin(yaw))
        ey = a * abs(math.sin(yaw)) + b * abs(math.cos(yaw))
        xs = np.linspace(-hw + ex, hw - ex, grid.nx) if hw > ex else np.zeros(grid.nx)
        ys = (np.linspace(ey, shelf.depth - ey, grid.ny) if shelf.depth > 2 * ey
              else np.full(grid.ny, shelf.depth / 2))
        # half a step each way; plus what a turn within delta changes the extent by, since a
        # target turned so can stand that much nearer the wall than the end of the range
        turn = math.hypot(a, b) * math.sin(delta)
        hx = (0.5 * (xs[1] - xs[0]) if grid.nx > 1 else hw) + turn
        hy = (0.5 * (ys[1] - ys[0]) if grid.ny > 1 else shelf.depth / 2) + turn
        (ca, cb), (ga, gb) = _slack(a, b, hx, hy, yaw, delta)
        for x in xs:
            for y in ys:
                poses.append((x, y, yaw))
                full.append(box_vertices((x, y), (2 * a, 2 * b), yaw))
                core.append(box_vertices((x, y), (max(2 * ca, 1e-6), max(2 * cb, 1e-6)), yaw))
                grown.append(box_vertices((x, y), (2 * ga, 2 * gb), yaw))
    args = _camera_args(camera)
    index, depth, start = _pose_pixels(*args, np.stack(full), h)
    cindex, cdepth, cstart = _pose_pixels(*args, np.stack(core), h)
    gindex, _, gstart = _pose_pixels(*args, np.stack(grown), h)
    table = PoseTable(np.array(poses), index, depth, start, cindex, cdepth, cstart, gindex,
                      gstart, (camera.height, camera.width))
    _TABLES[key] = table
    if len(_TABLES) > 8:
        _TABLES.popitem(last=False)
    return table


def pose_disagreement(obs: Observation, poses: np.ndarray, depth_tol: float = 0.005,
                      ) -> tuple[np.ndarray, np.ndarray]:
    """How far each of any target poses is from the view, taken exactly (no grid slack).

    Parameters
    ----------
    obs : Observation
        The view: its depth, target mask, camera and target size.
    poses : numpy.ndarray
        ``(n, 3)`` poses ``(x, y, yaw)`` in the shelf frame.
    depth_tol : float
        Metres by which the target's surface must be nearer than the observed one to count
        as seen.

    Returns
    -------
    violations, missing : numpy.ndarray
        ``(n,)``: the share of each pose's amodal pixels at which the camera would see the
        target but sees something else, and the share of the observed target pixels outside
        its amodal mask (0 when none is observed).
    """
    sx, sy, h = (float(v) for v in obs.target_size)
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not len(poses):
        return np.zeros(0), np.zeros(0)
    foot = boxes_vertices(poses[:, :2], (sx, sy), poses[:, 2])
    index, depth, start = _pose_pixels(*_camera_args(obs.camera), foot, h)
    d = np.ascontiguousarray(obs.depth, dtype=np.float32).ravel()
    m = np.ascontiguousarray(obs.target_mask, dtype=bool).ravel()
    violations, missing, _ = _consistency(d, m, int(np.count_nonzero(m)), index, depth, start,
                                          index, start, depth_tol, 1.0, 1.0)
    return violations, missing


@dataclass(frozen=True, eq=False)
class Consistency:
    """Which poses an observation keeps, and how far each was from passing.

    Attributes
    ----------
    keep : numpy.ndarray
        ``(n,)`` bool, the consistent poses.
    violations : numpy.ndarray
        ``(n,)`` share of core pixels that would be seen in front of a non-target surface.
    missing : numpy.ndarray
        ``(n,)`` share of the observed target pixels outside the pose's grown mask.
    fallback : bool
        True when no pose passed and the least inconsistent ones were kept instead.
    """

    keep: np.ndarray
    violations: np.ndarray
    missing: np.ndarray
    fallback: bool


@dataclass(frozen=True)
class ExactOccupancy:
    """Exact occupancy from pose enumeration (see the module notes for the rules).

    Parameters
    ----------
    grid : GridSpec, optional
        Pose enumeration (default :data:`DEFAULT_GRID`, the paper's 14 x 16 x 8 = 1792).
    depth_tol : float
        Metres by which a core surface must be nearer than the observed one to count as seen.
    core_tol : float
        Share of core pixels that may be seen (rasterisation slack).
    mask_tol : float
        Share of the observed target pixels that may fall outside a pose's grown mask (noise in
        the target mask).
    bare_shelf : bool
        Put no mass on pixels that show the bare shelf at its own depth (within
        ``depth_tol``; :func:`bare_shelf_pixels`). Off gives the plain sum of the kept poses' masks
        (the labels the shipped network was trained on).
    """

    grid: GridSpec | None = None
    depth_tol: float = 0.005
    core_tol: float = 0.02
    mask_tol: float = 0.02
    bare_shelf: bool = True

    def table(self, obs: Observation) -> PoseTable:
        """The pose table for this observation's camera, shelf and target."""
        return pose_table(obs.camera, obs.shelf, obs.target_size, self.grid)

    def consistency(self, obs: Observation, table: PoseTable | None = None,
                    depth: np.ndarray | None = None,
                    target_mask: np.ndarray | None = None) -> Consistency:
        """Test every pose against the observation (or a predicted depth and mask)."""
        table = table or self.table(obs)
        d = obs.depth if depth is None else depth
        m = obs.target_mask if target_mask is None else target_mask
        d = np.ascontiguousarray(d, dtype=np.float32).ravel()
        m = np.ascontiguousarray(m, dtype=bool).ravel()
        n_mask = int(np.count_nonzero(m))
        violations, missing, keep = _consistency(
            d, m, n_mask, table.core_index, table.core_depth, table.core_start,
            table.grown_index, table.grown_start, self.depth_tol, self.core_tol, self.mask_tol)
        fallback = False
        if not keep.any() and len(keep):
            fallback = True
            badness = violations + missing
            keep = badness <= badness.min() + 1e-9
        return Consistency(keep, violations, missing, fallback)

    def bare(self, obs: Observation, depth: np.ndarray | None = None,
             target_mask: np.ndarray | None = None) -> np.ndarray | None:
        """Pixels of the observation (or a predicted depth and mask) where no target can be:
        :func:`bare_shelf_pixels` at ``depth_tol``; None when ``bare_shelf`` is off."""
        if not self.bare_shelf:
            return None
        return bare_shelf_pixels(obs.depth if depth is None else depth, obs.camera, obs.shelf,
                          self.depth_tol, obs.target_mask if target_mask is None else target_mask)

    def counts(self, obs: Observation, table: PoseTable | None = None,
               depth: np.ndarray | None = None, target_mask: np.ndarray | None = None,
               ) -> tuple[np.ndarray, Consistency]:
        """Unnormalised occupancy (kept poses covering each pixel, bare shelf zeroed) and the
        pose test it came from."""
        table = table or self.table(obs)
        cons = self.consistency(obs, table, depth, target_mask)
        return table.occupancy(cons.keep, self.bare(obs, depth, target_mask)), cons

    def __call__(self, obs: Observation) -> np.ndarray:
        """The normalised 2D occupancy ``p_t`` of an observation."""
        return normalise(self.counts(obs)[0])


def normalise(p: np.ndarray) -> np.ndarray:
    """``p / p.sum()``, or zeros when it sums to zero."""
    s = float(p.sum())
    return p / s if s > 0 else np.zeros_like(p, dtype=float)
