"""First-order, frictionless pushes (paper Section V).

A thin blade enters from the open front along +y to its start point beside the pushed body, then
translates along the push direction. Whatever it meets moves with it for the rest of the push, and
so does whatever a moving body meets (chains too). The push stops early when any moving body (or
the blade) would cross a wall, or when anything moving meets the target, which never moves.
Contact distances are exact sweeps of the convex footprints; there is no time stepping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from ..geometry import EPS, Footprint, gap, sweep_distance, wall_distance
from ..scene import TOLERANCE, Scene

#: Why a push ended.
STOP_COMPLETED = "completed"
STOP_WALL = "wall"
STOP_TARGET = "target"
STOP_REFUSED = "refused"
_REASONS = (STOP_COMPLETED, STOP_WALL, STOP_TARGET)

DIRECTIONS = {"left": (-1.0, 0.0), "right": (1.0, 0.0)}


@dataclass(frozen=True)
class Blade:
    """The pushing tool: a thin vertical plate held parallel to the shelf's depth axis.

    Parameters
    ----------
    thickness : float
        Plate thickness along x, metres.
    height : float
        Plate height, metres.
    z : float
        Height of its lower edge above the floor ("a fixed low blade height").
    reach : float
        How far in front of the open face the plate extends (its holder), metres.
    """

    thickness: float = 0.01
    height: float = 0.03
    z: float = 0.01
    reach: float = 0.05

    def footprint(self, x: float, y: float) -> Footprint:
        """Plate footprint with its tip centred at ``(x, y)``, running out through the front."""
        t = 0.5 * self.thickness
        v = np.array([[x - t, -self.reach], [x + t, -self.reach], [x + t, y], [x - t, y]])
        return Footprint(v, 0.0)


@dataclass(frozen=True)
class PushResult:
    """What a push did.

    Attributes
    ----------
    distance : float
        Distance the blade travelled (0 for a refused push).
    moved : tuple of int
        Ids of the bodies that moved.
    stopped_by : str
        ``"completed"``, ``"wall"``, ``"target"`` or ``"refused"``.
    start : tuple of float
        Blade tip start point ``(x, y)`` in the shelf frame.
    direction : tuple of float
        Unit push direction in the floor plane.
    requested : float
        Distance asked for.
    detail : str
        Why a push was refused, or which body or wall stopped it.
    """

    distance: float
    moved: tuple[int, ...]
    stopped_by: str
    start: tuple[float, float]
    direction: tuple[float, float]
    requested: float
    detail: str = field(default="")

    @property
    def refused(self) -> bool:
        """True when nothing happened because the blade could not be placed."""
        return self.stopped_by == STOP_REFUSED


@nb.njit(cache=True)
def _shape_at(verts, nv, k, off_x, off_y):
    out = np.empty((nv[k], 2))
    for i in range(nv[k]):
        out[i, 0] = verts[k, i, 0] + off_x
        out[i, 1] = verts[k, i, 1] + off_y
    return out


#: Clearance (metres) beyond which two bounding boxes cannot hold a contact that a sweep would
#: report (a sweep stops within a few EPS of touching): pairs farther apart are not swept.
_BOX_MARGIN = 1e-6


@nb.njit(cache=True)
def _bounds(verts, nverts, radii):
    """Axis-aligned bounds ``(xmin, xmax, ymin, ymax)`` of each body's rounded footprint."""
    n = verts.shape[0]
    out = np.empty((n, 4))
    for k in range(n):
        x0 = x1 = verts[k, 0, 0]
        y0 = y1 = verts[k, 0, 1]
        for i in range(1, nverts[k]):
            x0 = min(x0, verts[k, i, 0])
            x1 = max(x1, verts[k, i, 0])
            y0 = min(y0, verts[k, i, 1])
            y1 = max(y1, verts[k, i, 1])
        out[k, 0] = x0 - radii[k]
        out[k, 1] = x1 + radii[k]
        out[k, 2] = y0 - radii[k]
        out[k, 3] = y1 + radii[k]
    return out


@nb.njit(cache=True)
def _may_meet(a, ox, oy, b, dx, dy, reach):
    """Whether bounds ``a`` moved by ``(ox, oy)`` and then swept ``reach`` along ``d`` come within
    :data:`_BOX_MARGIN` of bounds ``b`` (if not, the shapes cannot meet within ``reach``)."""
    x0 = a[0] + ox
    x1 = a[1] + ox
    y0 = a[2] + oy
    y1 = a[3] + oy
    ex = dx * reach
    ey = dy * reach
    if ex < 0.0:
        x0 += ex
    else:
        x1 += ex
    if ey < 0.0:
        y0 += ey
    else:
        y1 += ey
    m = _BOX_MARGIN
    return x0 - m <= b[1] and b[0] <= x1 + m and y0 - m <= b[3] and b[2] <= y1 + m


@nb.njit(cache=True)
def _simulate(verts, nverts, radii, blade_hits, target, blade, dx, dy, distance, hw, depth):
    """Core of :func:`push`. Returns (travel per body, blade travel, stop code, stopper).

    A body joins the moving ones only when one of them (or the blade) runs into it; one that a
    moving body merely touches from behind stays (:func:`~laxray.geometry.ray_entry`). A pair
    whose bounding boxes stay apart over the travel still possible is not swept (it could not
    end the step sooner)."""
    n = verts.shape[0]
    travel = np.zeros(n)
    moving = np.zeros(n, dtype=np.bool_)
    done = 0.0
    remaining = distance
    code = 0  # 0 completed, 1 wall, 2 target
    stopper = -1
    box = _bounds(verts, nverts, radii)
    bbox = np.empty(4)
    bbox[0] = blade[:, 0].min()
    bbox[1] = blade[:, 0].max()
    bbox[2] = blade[:, 1].min()
    bbox[3] = blade[:, 1].max()
    # wall half-planes: n . p <= c
    wn = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    wc = np.array([hw, hw, depth, 0.0])
    for _ in range(n + 2):
        if remaining <= 0.0:
            break
        best = remaining
        event = -1  # -1 none, >= 0 body index, -2 - w for wall w, -10 blade wall
        bl = blade.copy()
        bl[:, 0] += done * dx
        bl[:, 1] += done * dy
        for w in range(3):  # the blade runs out through the open front, so no front wall
            s = wall_distance(bl[2:], 0.0, wn[w, 0], wn[w, 1], wc[w], dx, dy)
            if s < best:
                best = s
                event = -2 - w
        for k in range(n):
            if not moving[k]:
                continue
            shp = _shape_at(verts, nverts, k, dx * travel[k], dy * travel[k])
            for w in range(4):
                s = wall_distance(shp, radii[k], wn[w, 0], wn[w, 1], wc[w], dx, dy)
                if s < best:
                    best = s
                    event = -2 - w
        for j in range(n):
            if moving[j]:
                continue
            other = _shape_at(verts, nverts, j, 0.0, 0.0)
            if blade_hits[j] and _may_meet(bbox, done * dx, done * dy, box[j], dx, dy, best):
                s = sweep_distance(bl, 0.0, other, radii[j], dx, dy)
                if s < best:
                    best = s
                    event = j
            for k in range(n):
                if not moving[k]:
                    continue
                if not _may_meet(box[k], dx * travel[k], dy * travel[k], box[j], dx, dy, best):
                    continue
                shp = _shape_at(verts, nverts, k, dx * travel[k], dy * travel[k])
                s = sweep_distance(shp, radii[k], other, radii[j], dx, dy)
                if s < best:
                    best = s
                    event = j
        if best < EPS:  # contact within tolerance: no travel
            best = 0.0
        for k in range(n):
            if moving[k]:
                travel[k] += best
        done += best
        remaining -= best
        if event == -1:
            break
        if event <= -2:
            code = 1
            stopper = -2 - event
            break
        if event == target:
            code = 2
            stopper = event
            break
        moving[event] = True
    return travel, done, code, stopper


def direction_vector(direction: str | tuple[float, float] | np.ndarray) -> np.ndarray:
    """Unit push direction from ``"left"``, ``"right"`` or a 2D vector in the floor plane."""
    if isinstance(direction, str):
        try:
            return np.array(DIRECTIONS[direction.lower()])
        except KeyError:
            raise ValueError(f"unknown direction {direction!r} (use left, right or a vector)")\
                from None
    d = np.asarray(direction, dtype=float).reshape(-1)
    if d.shape != (2,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-12:
        raise ValueError(f"a push direction must be a non-zero 2D vector, got {direction!r}")
    return d / np.linalg.norm(d)


def default_start(scene: Scene, body_id: int, direction: np.ndarray,
                  blade: Blade = Blade()) -> tuple[float, float]:
    """Blade tip start point touching the body from behind the push direction.

    The tip sits at the depth of the body's centre; it is placed by sweeping the blade toward
    the body along the push direction from a point clear of it.
    """
    body = scene.body(body_id)
    # it depends on the body alone: kept with the body object (planning asks it again and again
    # for the bodies a push left where they were)
    starts = body.__dict__.setdefault("_blade_starts", {})
    key = (float(direction[0]), float(direction[1]), blade)
    hit = starts.get(key)
    if hit is None:
        hit = starts[key] = _start(body.shape, np.asarray(direction, dtype=float), blade)
    return hit


def _start(shape: Footprint, direction: np.ndarray, blade: Blade) -> tuple[float, float]:
    c = shape.centroid
    reach = float(np.max(np.linalg.norm(shape.vertices - c, axis=1))) + shape.radius
    back = reach + blade.thickness
    p0 = c - direction * back
    s = blade.footprint(float(p0[0]), float(p0[1])).sweep(shape, direction)
    if not math.isfinite(s):  # cannot happen for a convex body; keep the clear point
        s = 0.0
    p = p0 + direction * s
    return float(p[0]), float(p[1])


def blade_blocker(scene: Scene, start: tuple[float, float], blade: Blade = Blade()) -> str | None:
    """Why the blade cannot be inserted from the front to ``start``, or None if it can."""
    x, y = start
    hw = scene.shelf.width / 2
    if not (-hw + blade.thickness / 2 - TOLERANCE <= x <= hw - blade.thickness / 2 + TOLERANCE):
        return f"blade start x = {x:.3f} m is outside the shelf"
    if not (0.0 <= y <= scene.shelf.depth + TOLERANCE):
        return f"blade start depth y = {y:.3f} m is outside the shelf"
    pk = scene.packed
    k = _blocker(blade.footprint(x, y).vertices, pk.verts, pk.nverts, pk.radii, pk.heights,
                 blade.z, -10 * TOLERANCE)
    if k >= 0:
        return f"body {int(pk.ids[k])} blocks the blade's way in"
    return None


@nb.njit(cache=True)
def _blocker(fp, verts, nverts, radii, heights, z, limit):
    """Index of the first body taller than ``z`` that the blade footprint ``fp`` overlaps by
    more than ``-limit``, or -1."""
    for k in range(verts.shape[0]):
        if heights[k] <= z:
            continue
        if gap(fp, 0.0, verts[k, : nverts[k]], radii[k]) < limit:
            return k
    return -1


def push(scene: Scene, body_id: int | None, direction: str | tuple[float, float] | np.ndarray,
         distance: float, blade: Blade = Blade(),
         start: tuple[float, float] | None = None) -> tuple[Scene, PushResult]:
    """Push one body sideways (or along any direction in the floor plane).

    Parameters
    ----------
    scene : Scene
        The scene before the push.
    body_id : int or None
        The body the blade is set against (only used to place the blade when ``start`` is not
        given; None needs a ``start``).
    direction : {"left", "right"} or array_like
        ``"left"`` is -x, ``"right"`` is +x; a 2D vector pushes in that direction.
    distance : float
        How far the blade should travel, metres (>= 0).
    blade : Blade, optional
        Blade geometry.
    start : tuple of float, optional
        Blade tip start point ``(x, y)``; by default it touches the body on the side away from
        the push, at the depth of the body's centre.

    Returns
    -------
    scene : Scene
        The scene after the push (the same object when nothing moved).
    result : PushResult
        Distance travelled, bodies moved, and why the push stopped.
    """
    if body_id is None:
        if start is None:
            raise ValueError("a push needs a body to set the blade against or a start point")
    elif not scene.has_body(body_id):
        raise ValueError(f"no body with id {body_id}")
    elif body_id == scene.target_id:
        raise ValueError(f"body {body_id} is the target, which is never pushed")
    if not (isinstance(distance, int | float) and math.isfinite(distance) and distance >= 0):
        raise ValueError(f"push distance must be a non-negative number, got {distance!r}")
    d = direction_vector(direction)
    if start is None:
        start = default_start(scene, body_id, d, blade)
    return push_from(scene, (float(d[0]), float(d[1])), float(distance), blade,
                     (float(start[0]), float(start[1])))


def push_from(scene: Scene, dvec: tuple[float, float], distance: float, blade: Blade,
              start: tuple[float, float], placed: bool = False) -> tuple[Scene, PushResult]:
    """:func:`push` from the blade start ``start`` along the unit vector ``dvec``, without
    checking its arguments (for planners, which push many times).

    ``placed``: the blade is known to go in at ``start`` in this scene (a push from the same
    start in the same scene was not refused), so that test is skipped.
    """
    if not placed:
        why = blade_blocker(scene, start, blade)
        if why:
            return scene, PushResult(0.0, (), STOP_REFUSED, start, dvec, distance, why)
    if distance == 0:
        return scene, PushResult(0.0, (), STOP_COMPLETED, start, dvec, 0.0)
    pk = scene.packed
    blade_hits = pk.heights > blade.z
    target = scene._index[scene.target_id]
    bl = blade.footprint(*start).vertices
    travel, done, code, stopper = _simulate(pk.verts, pk.nverts, pk.radii, blade_hits, target,
                                            bl, dvec[0], dvec[1], distance,
                                            scene.shelf.width / 2, scene.shelf.depth)
    moved_idx = np.flatnonzero(travel > 0.0)
    bodies = list(scene.bodies)
    for k in moved_idx:
        bodies[k] = bodies[k].translated(travel[k] * dvec[0], travel[k] * dvec[1])
    detail = ""
    if code == 1:
        detail = ("left wall", "right wall", "back wall", "front")[stopper]
    elif code == 2:
        detail = f"target (body {scene.target_id})"
    moved = tuple(int(pk.ids[k]) for k in moved_idx)
    new = scene.with_moved(bodies, moved_idx) if moved else scene
    return new, PushResult(float(done), moved, _REASONS[code], start, dvec, distance, detail)


def overlaps(scene: Scene, tol: float = 1e-6) -> list[tuple[int, int, float]]:
    """Pairs of bodies that interpenetrate by more than ``tol`` metres (for checks and tests)."""
    pk = scene.packed
    out = []
    for i in range(len(scene.bodies)):
        a = pk.verts[i, : pk.nverts[i]]
        for j in range(i + 1, len(scene.bodies)):
            g = gap(a, pk.radii[i], pk.verts[j, : pk.nverts[j]], pk.radii[j])
            if g < -tol:
                out.append((int(pk.ids[i]), int(pk.ids[j]), float(g)))
    return out


__all__ = ["Blade", "PushResult", "push", "push_from", "default_start", "blade_blocker", "overlaps",
           "direction_vector", "EPS"]
