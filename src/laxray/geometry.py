"""Planar convex geometry for footprints: overlap, clearance and sweep distances.

Every footprint is a *rounded convex polygon*: the convex polygon ``vertices`` (counter-clockwise,
shape ``(n, 2)``) grown by a disc of ``radius``. A box or a prism has ``radius == 0``; a cylinder
is a single vertex (its centre) with its radius, so circles are exact, never approximated by
polygons. Minkowski differences of such shapes are again rounded convex polygons, which makes
every pairwise query (gap, sweep) the same small computation against the origin.

The kernels are compiled with numba (``cache=True``); the Python wrappers at the bottom are the
public face and accept plain arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np

#: Lengths below this (metres) count as contact rather than overlap or separation.
EPS = 1e-9

_INF = math.inf
#: Overlap (metres) up to which shapes count as touching in :func:`ray_entry` (a few EPS:
#: what a sweep leaves, with rounding); the step it probes the ray's way by, and the rate of
#: approach below which a ray only grazes (about 0.06 degrees).
_TOUCH = 4 * EPS
_STEP = 1e-6
_INWARD = 1e-3


@nb.njit(cache=True)
def _cross(ox: float, oy: float, ax: float, ay: float, bx: float, by: float) -> float:
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@nb.njit(cache=True)
def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain), collinear points dropped."""
    n = points.shape[0]
    if n <= 1:
        return points.copy()
    pts = points.copy()
    for i in range(1, n):  # insertion sort by (x, y): the inputs are a few dozen points
        x = pts[i, 0]
        y = pts[i, 1]
        j = i - 1
        while j >= 0 and (pts[j, 0] > x or (pts[j, 0] == x and pts[j, 1] > y)):
            pts[j + 1, 0] = pts[j, 0]
            pts[j + 1, 1] = pts[j, 1]
            j -= 1
        pts[j + 1, 0] = x
        pts[j + 1, 1] = y
    hull = np.empty((2 * n, 2))
    k = 0
    for i in range(n):
        while k >= 2 and _cross(hull[k - 2, 0], hull[k - 2, 1], hull[k - 1, 0], hull[k - 1, 1],
                                pts[i, 0], pts[i, 1]) <= 1e-18:
            k -= 1
        hull[k, 0] = pts[i, 0]
        hull[k, 1] = pts[i, 1]
        k += 1
    lower = k + 1
    for i in range(n - 2, -1, -1):
        while k >= lower and _cross(hull[k - 2, 0], hull[k - 2, 1], hull[k - 1, 0],
                                    hull[k - 1, 1], pts[i, 0], pts[i, 1]) <= 1e-18:
            k -= 1
        hull[k, 0] = pts[i, 0]
        hull[k, 1] = pts[i, 1]
        k += 1
    k -= 1  # the last point repeats the first
    if k < 1:
        k = 1
    return hull[:k].copy()


@nb.njit(cache=True)
def minkowski_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hull of ``b - a``: the translations of ``a`` at which it meets ``b``."""
    na = a.shape[0]
    nbv = b.shape[0]
    pts = np.empty((na * nbv, 2))
    k = 0
    for i in range(na):
        for j in range(nbv):
            pts[k, 0] = b[j, 0] - a[i, 0]
            pts[k, 1] = b[j, 1] - a[i, 1]
            k += 1
    return convex_hull(pts)


@nb.njit(cache=True)
def _point_segment_distance(px: float, py: float, ax: float, ay: float, bx: float,
                            by: float) -> float:
    ex = bx - ax
    ey = by - ay
    ll = ex * ex + ey * ey
    t = 0.0
    if ll > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey) / ll
        t = min(1.0, max(0.0, t))
    dx = px - (ax + t * ex)
    dy = py - (ay + t * ey)
    return math.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True)
def origin_signed_distance(poly: np.ndarray) -> float:
    """Signed distance from the origin to a convex polygon (negative inside)."""
    n = poly.shape[0]
    if n == 1:
        return math.sqrt(poly[0, 0] ** 2 + poly[0, 1] ** 2)
    if n == 2:
        return _point_segment_distance(0.0, 0.0, poly[0, 0], poly[0, 1], poly[1, 0], poly[1, 1])
    inside = True
    worst = -_INF
    for i in range(n):
        j = (i + 1) % n
        ex = poly[j, 0] - poly[i, 0]
        ey = poly[j, 1] - poly[i, 1]
        ln = math.sqrt(ex * ex + ey * ey)
        nx = ey / ln
        ny = -ex / ln
        # inside iff n . p <= n . v_i, i.e. signed distance to the edge line = -h
        s = -(nx * poly[i, 0] + ny * poly[i, 1])
        if s > 0.0:
            inside = False
        if s > worst:
            worst = s
    if inside:
        return worst
    best = _INF
    for i in range(n):
        j = (i + 1) % n
        d = _point_segment_distance(0.0, 0.0, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1])
        if d < best:
            best = d
    return best


@nb.njit(cache=True)
def _ray_slab_polygon(poly: np.ndarray, shrink: float, dx: float, dy: float) -> float:
    """Entry distance of the ray ``s * d`` (s >= 0) into a convex polygon shrunk by ``shrink``.

    Returns inf when the ray never enters the interior (grazing contact is no contact).
    """
    n = poly.shape[0]
    t_enter = 0.0
    t_exit = _INF
    for i in range(n):
        j = (i + 1) % n
        ex = poly[j, 0] - poly[i, 0]
        ey = poly[j, 1] - poly[i, 1]
        ln = math.sqrt(ex * ex + ey * ey)
        nx = ey / ln
        ny = -ex / ln
        h = nx * poly[i, 0] + ny * poly[i, 1] - shrink
        den = nx * dx + ny * dy
        if abs(den) < 1e-15:
            if h < 0.0:
                return _INF
        elif den < 0.0:
            t = h / den
            if t > t_enter:
                t_enter = t
        else:
            t = h / den
            if t < t_exit:
                t_exit = t
    if t_enter < t_exit:
        return t_enter
    return _INF


@nb.njit(cache=True)
def _ray_disc(cx: float, cy: float, r: float, dx: float, dy: float) -> float:
    """Entry distance of the ray ``s * d`` into the open disc (centre c, radius r)."""
    # |s d - c|^2 = r^2, |d| = 1
    b = dx * cx + dy * cy
    c = cx * cx + cy * cy - r * r
    disc = b * b - c
    if disc <= 0.0:
        return _INF
    sq = math.sqrt(disc)
    s0 = b - sq
    s1 = b + sq
    if s1 <= 0.0:
        return _INF
    return max(s0, 0.0)


@nb.njit(cache=True)
def _ray_capsule(ax: float, ay: float, bx: float, by: float, r: float, dx: float,
                 dy: float) -> float:
    best = min(_ray_disc(ax, ay, r, dx, dy), _ray_disc(bx, by, r, dx, dy))
    ex = bx - ax
    ey = by - ay
    ln = math.sqrt(ex * ex + ey * ey)
    if ln <= 0.0:
        return best
    ux = ex / ln
    uy = ey / ln
    nx = uy
    ny = -ux
    rect = np.empty((4, 2))
    rect[0, 0] = ax - nx * r
    rect[0, 1] = ay - ny * r
    rect[1, 0] = bx - nx * r
    rect[1, 1] = by - ny * r
    rect[2, 0] = bx + nx * r
    rect[2, 1] = by + ny * r
    rect[3, 0] = ax + nx * r
    rect[3, 1] = ay + ny * r
    # make the rectangle counter-clockwise
    if _cross(rect[0, 0], rect[0, 1], rect[1, 0], rect[1, 1], rect[2, 0], rect[2, 1]) < 0.0:
        rect = rect[::-1].copy()
    return min(best, _ray_slab_polygon(rect, 0.0, dx, dy))


@nb.njit(cache=True)
def ray_entry(poly: np.ndarray, radius: float, dx: float, dy: float) -> float:
    """Distance the origin can travel along unit ``d`` before entering ``poly`` grown by ``radius``.

    Contact within :data:`EPS` counts as touching: a ray that starts touching and points inward
    returns 0, one that grazes or points away returns inf. A sweep stops where the shapes overlap
    by :data:`EPS`, so shapes left in contact by a push overlap by about that much (rounding puts
    it on either side); up to :data:`_TOUCH` of overlap still counts as touching, and which way
    the ray points decides, so that a body moved away from one it touches does not carry it.
    """
    gap0 = origin_signed_distance(poly) - radius
    if -_TOUCH <= gap0 <= _TOUCH:
        # touching: the ray enters only if it goes deeper (a convex shape is never re-entered)
        ahead = poly.copy()
        ahead[:, 0] -= _STEP * dx
        ahead[:, 1] -= _STEP * dy
        deeper = origin_signed_distance(ahead) - radius < gap0 - _INWARD * _STEP
        return 0.0 if deeper else _INF
    r = radius - EPS
    if r <= 0.0:
        if poly.shape[0] < 3:
            return _INF
        return _ray_slab_polygon(poly, EPS - radius, dx, dy)
    if gap0 < -EPS:  # overlapping (beyond touching): no travel
        return 0.0
    n = poly.shape[0]
    if n == 1:
        return _ray_disc(poly[0, 0], poly[0, 1], r, dx, dy)
    best = _INF
    for i in range(n):
        j = (i + 1) % n
        s = _ray_capsule(poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1], r, dx, dy)
        if s < best:
            best = s
        if n == 2:
            break
    return best


@nb.njit(cache=True)
def sweep_distance(a: np.ndarray, ra: float, b: np.ndarray, rb: float, dx: float,
                   dy: float) -> float:
    """How far shape ``a`` can translate along unit ``d`` before it runs into shape ``b``."""
    return ray_entry(minkowski_difference(a, b), ra + rb, dx, dy)


@nb.njit(cache=True)
def gap(a: np.ndarray, ra: float, b: np.ndarray, rb: float) -> float:
    """Signed clearance between two rounded convex polygons (negative: penetration depth)."""
    return origin_signed_distance(minkowski_difference(a, b)) - ra - rb


@nb.njit(cache=True)
def wall_distance(v: np.ndarray, r: float, nx: float, ny: float, c: float, dx: float,
                  dy: float) -> float:
    """Travel along ``d`` before the shape crosses the half-plane boundary ``n . p = c``."""
    den = nx * dx + ny * dy
    if den <= 1e-15:
        return _INF
    sup = -_INF
    for i in range(v.shape[0]):
        s = nx * v[i, 0] + ny * v[i, 1]
        if s > sup:
            sup = s
    return max((c - (sup + r)) / den, 0.0)


# ---------------------------------------------------------------------------------------------
# Python-level shape object


@dataclass(frozen=True, eq=False)
class Footprint:
    """A rounded convex polygon in the floor plane (metres).

    Parameters
    ----------
    vertices : numpy.ndarray
        ``(n, 2)`` counter-clockwise convex polygon; a single vertex for a circle.
    radius : float
        Disc the polygon is grown by (0 for boxes and prisms, the radius for cylinders).
    """

    vertices: np.ndarray
    radius: float = 0.0

    def translated(self, dx: float, dy: float) -> Footprint:
        """The footprint moved by ``(dx, dy)``."""
        return Footprint(self.vertices + np.array([dx, dy]), self.radius)

    @property
    def centroid(self) -> np.ndarray:
        """A point inside the footprint (vertex mean; the centre for a circle)."""
        return self.vertices.mean(axis=0)

    @cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds ``(xmin, ymin, xmax, ymax)``."""
        lo = self.vertices.min(axis=0) - self.radius
        hi = self.vertices.max(axis=0) + self.radius
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    @property
    def area(self) -> float:
        """Exact area of the rounded polygon."""
        v = self.vertices
        r = self.radius
        n = len(v)
        poly = 0.0
        perim = 0.0
        if n >= 3:
            x, y = v[:, 0], v[:, 1]
            poly = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        if n >= 2:
            perim = float(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).sum())
        return poly + perim * r + math.pi * r * r

    def gap(self, other: Footprint) -> float:
        """Signed clearance to ``other`` (negative when they overlap)."""
        return float(gap(self.vertices, self.radius, other.vertices, other.radius))

    def sweep(self, other: Footprint, direction: np.ndarray) -> float:
        """Distance this footprint can move along unit ``direction`` before touching ``other``."""
        return float(sweep_distance(self.vertices, self.radius, other.vertices, other.radius,
                                    float(direction[0]), float(direction[1])))


def box_vertices(center: tuple[float, float], size: tuple[float, float], yaw: float) -> np.ndarray:
    """Counter-clockwise corners of a ``size`` rectangle at ``center`` turned by ``yaw``."""
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.asarray(center, dtype=float)


def boxes_vertices(centers: np.ndarray, size: tuple[float, float], yaws: np.ndarray,
                   ) -> np.ndarray:
    """:func:`box_vertices` of many rectangles of one ``size`` at once: ``(n, 4, 2)`` for
    ``centers`` ``(n, 2)`` and ``yaws`` ``(n,)`` (the same corners, to the bit)."""
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    yaws = np.asarray(yaws, dtype=float)
    c, s = np.cos(yaws), np.sin(yaws)
    rot_t = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], 1)  # each rot.T
    return local[None] @ rot_t + np.asarray(centers, dtype=float)[:, None, :]


def polygon_is_convex_ccw(vertices: np.ndarray) -> str | None:
    """Explain why ``vertices`` is not a strictly convex polygon, or return None.

    Clockwise input is accepted by callers after reversal; this checks the shape only.
    """
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    if v.ndim != 2 or v.shape[1] != 2:
        return "footprint must be a list of [x, y] points"
    if n < 3:
        return f"footprint needs at least 3 points, got {n}"
    if not np.all(np.isfinite(v)):
        return "footprint has a non-finite coordinate"
    e = np.roll(v, -1, axis=0) - v
    if np.any(np.linalg.norm(e, axis=1) <= 1e-9):
        return "footprint has repeated consecutive points"
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if not (np.all(cross > 1e-15) or np.all(cross < -1e-15)):
        return "footprint is not convex (or has collinear points)"
    # a star polygon turns the same way at every corner but winds more than once
    ang = np.arctan2(e[:, 1], e[:, 0])
    turn = np.diff(np.concatenate([ang, ang[:1]]))
    turn = (turn + np.pi) % (2 * np.pi) - np.pi
    if abs(abs(turn.sum()) - 2 * np.pi) > 1e-6:
        return "footprint is self-intersecting"
    return None
