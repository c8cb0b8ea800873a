"""Ray-cast depth, segmentation and RGB of a shelf scene, and the target's visible fraction.

Every body is intersected exactly (extruded convex polygons by plane clipping, cylinders by the
circle equation), only over the pixels its bounding box projects to. The empty shelf (floor, side
walls, back, top and the frame around the open face) depends only on the camera and the shelf,
and is cached.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numba as nb
import numpy as np

from .camera import Camera
from .observation import Observation
from .scene import Scene, Shelf

#: RGB of the shelf's inside (light wood) and of the frame around its open face.
SHELF_COLOR = (205, 190, 165)
FRAME_COLOR = (150, 135, 115)
_FACE_NORMALS = np.array([
    [0.0, -1.0, 0.0],   # 0: frame around the open face (y = 0)
    [0.0, 0.0, 1.0],    # 1: floor
    [1.0, 0.0, 0.0],    # 2: left wall (x = -W/2), facing +x
    [-1.0, 0.0, 0.0],   # 3: right wall
    [0.0, -1.0, 0.0],   # 4: back
    [0.0, 0.0, -1.0],   # 5: top (ceiling)
])


@nb.njit(cache=True)
def _shade(nx: float, ny: float, nz: float, dx: float, dy: float, dz: float) -> float:
    ln = math.sqrt(dx * dx + dy * dy + dz * dz)
    c = abs(nx * dx + ny * dy + nz * dz) / ln
    return 0.30 + 0.55 * c + 0.15 * max(nz, 0.0)


@nb.njit(cache=True)
def _ray(rot, a, b):
    """World direction of the camera ray through normalised image point ``(a, b)``."""
    return (rot[0, 0] * a + rot[0, 1] * b + rot[0, 2], rot[1, 0] * a + rot[1, 1] * b + rot[1, 2],
            rot[2, 0] * a + rot[2, 1] * b + rot[2, 2])


@nb.njit(cache=True)
def _background(o, rot, fx, fy, cx, cy, width, height, sw, sd, sh, normals):
    depth = np.full((height, width), np.nan)
    face = np.zeros((height, width), dtype=np.int8)
    shade = np.zeros((height, width))
    hw = 0.5 * sw
    for v in range(height):
        for u in range(width):
            a = (u - cx) / fx
            b = (v - cy) / fy
            dx, dy, dz = _ray(rot, a, b)
            if dy <= 1e-12:
                continue
            lam0 = -o[1] / dy
            if lam0 <= 0.0:
                continue
            px = o[0] + lam0 * dx
            pz = o[2] + lam0 * dz
            f = 0
            lam = lam0
            if -hw <= px <= hw and 0.0 <= pz <= sh:
                lam = (sd - o[1]) / dy
                f = 4
                if dx > 1e-15:
                    t = (hw - o[0]) / dx
                    if t < lam:
                        lam = t
                        f = 3
                elif dx < -1e-15:
                    t = (-hw - o[0]) / dx
                    if t < lam:
                        lam = t
                        f = 2
                if dz < -1e-15:
                    t = -o[2] / dz
                    if t < lam:
                        lam = t
                        f = 1
                elif dz > 1e-15:
                    t = (sh - o[2]) / dz
                    if t < lam:
                        lam = t
                        f = 5
            depth[v, u] = lam
            face[v, u] = f
            shade[v, u] = _shade(normals[f, 0], normals[f, 1], normals[f, 2], dx, dy, dz)
    return depth, face, shade


@nb.njit(cache=True)
def _hit(o, dx, dy, dz, verts, nv, radius, top):
    """Entry depth of the ray into one body and the entry normal; depth inf on a miss."""
    inf = math.inf
    t_in = -inf
    t_out = inf
    nx_in = 0.0
    ny_in = 0.0
    nz_in = 0.0
    # floor and top slabs
    if abs(dz) < 1e-15:
        if o[2] < 0.0 or o[2] > top:
            return inf, 0.0, 0.0, 0.0
    else:
        t0 = -o[2] / dz
        t1 = (top - o[2]) / dz
        if t0 < t1:
            t_in = t0
            t_out = t1
            nz_in = -1.0
        else:
            t_in = t1
            t_out = t0
            nz_in = 1.0
    if radius > 0.0:
        ex = o[0] - verts[0, 0]
        ey = o[1] - verts[0, 1]
        a = dx * dx + dy * dy
        if a < 1e-18:
            if ex * ex + ey * ey > radius * radius:
                return inf, 0.0, 0.0, 0.0
        else:
            b = ex * dx + ey * dy
            c = ex * ex + ey * ey - radius * radius
            disc = b * b - a * c
            if disc <= 0.0:
                return inf, 0.0, 0.0, 0.0
            sq = math.sqrt(disc)
            s0 = (-b - sq) / a
            s1 = (-b + sq) / a
            if s0 > t_in:
                t_in = s0
                hx = ex + s0 * dx
                hy = ey + s0 * dy
                nx_in = hx / radius
                ny_in = hy / radius
                nz_in = 0.0
            if s1 < t_out:
                t_out = s1
    else:
        for i in range(nv):
            j = i + 1
            if j == nv:
                j = 0
            ex = verts[j, 0] - verts[i, 0]
            ey = verts[j, 1] - verts[i, 1]
            ln = math.sqrt(ex * ex + ey * ey)
            nx = ey / ln
            ny = -ex / ln
            h = nx * (verts[i, 0] - o[0]) + ny * (verts[i, 1] - o[1])
            den = nx * dx + ny * dy
            if abs(den) < 1e-15:
                if h < 0.0:
                    return inf, 0.0, 0.0, 0.0
            elif den < 0.0:
                t = h / den
                if t > t_in:
                    t_in = t
                    nx_in = nx
                    ny_in = ny
                    nz_in = 0.0
            else:
                t = h / den
                if t < t_out:
                    t_out = t
    if t_in < t_out and t_in > 0.0:
        return t_in, nx_in, ny_in, nz_in
    return inf, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _pixel_box(o, w2c, fx, fy, cx, cy, width, height, verts, nv, radius, top):
    x0 = verts[0, 0]
    x1 = verts[0, 0]
    y0 = verts[0, 1]
    y1 = verts[0, 1]
    for i in range(nv):
        x0 = min(x0, verts[i, 0])
        x1 = max(x1, verts[i, 0])
        y0 = min(y0, verts[i, 1])
        y1 = max(y1, verts[i, 1])
    x0 -= radius
    x1 += radius
    y0 -= radius
    y1 += radius
    umin = math.inf
    umax = -math.inf
    vmin = math.inf
    vmax = -math.inf
    for k in range(8):
        px = x0 if (k & 1) == 0 else x1
        py = y0 if (k & 2) == 0 else y1
        pz = 0.0 if (k & 4) == 0 else top
        zc = w2c[2, 0] * px + w2c[2, 1] * py + w2c[2, 2] * pz + w2c[2, 3]
        if zc <= 1e-6:
            return 0, width, 0, height
        xc = w2c[0, 0] * px + w2c[0, 1] * py + w2c[0, 2] * pz + w2c[0, 3]
        yc = w2c[1, 0] * px + w2c[1, 1] * py + w2c[1, 2] * pz + w2c[1, 3]
        uu = fx * xc / zc + cx
        vv = fy * yc / zc + cy
        umin = min(umin, uu)
        umax = max(umax, uu)
        vmin = min(vmin, vv)
        vmax = max(vmax, vv)
    u0 = max(0, int(math.floor(umin)) - 1)
    u1 = min(width, int(math.ceil(umax)) + 2)
    v0 = max(0, int(math.floor(vmin)) - 1)
    v1 = min(height, int(math.ceil(vmax)) + 2)
    return u0, u1, v0, v1


@nb.njit(cache=True)
def _pixel_boxes(o, w2c, fx, fy, cx, cy, width, height, verts, nverts, radii, heights):
    boxes = np.empty((verts.shape[0], 4), dtype=np.int64)
    for k in range(verts.shape[0]):
        u0, u1, v0, v1 = _pixel_box(o, w2c, fx, fy, cx, cy, width, height, verts[k], nverts[k],
                                    radii[k], heights[k])
        boxes[k, 0] = u0
        boxes[k, 1] = u1
        boxes[k, 2] = v0
        boxes[k, 3] = v1
    return boxes


@nb.njit(cache=True)
def _render_bodies(depth, seg, rgb, o, rot, w2c, fx, fy, cx, cy, verts, nverts, radii,
                   heights, ids, colors, target):
    """Draw every body over the background in place; return the target's amodal mask."""
    height, width = depth.shape
    amodal = np.zeros((height, width), dtype=np.bool_)
    for k in range(verts.shape[0]):
        nv = nverts[k]
        u0, u1, v0, v1 = _pixel_box(o, w2c, fx, fy, cx, cy, width, height, verts[k], nv,
                                    radii[k], heights[k])
        for v in range(v0, v1):
            b = (v - cy) / fy
            for u in range(u0, u1):
                a = (u - cx) / fx
                dx, dy, dz = _ray(rot, a, b)
                lam, nx, ny, nz = _hit(o, dx, dy, dz, verts[k], nv, radii[k], heights[k])
                if lam == math.inf:
                    continue
                if k == target:
                    amodal[v, u] = True
                if not (lam >= depth[v, u]):  # also replaces NaN (no reading)
                    depth[v, u] = lam
                    seg[v, u] = ids[k]
                    s = _shade(nx, ny, nz, dx, dy, dz)
                    for c in range(3):
                        rgb[v, u, c] = min(255.0, colors[k, c] * s)
    return amodal


@nb.njit(cache=True)
def _target_rays(o, rot, w2c, fx, fy, cx, cy, width, height, verts, nv, radius, top):
    """Pixels ``(u, v)`` the target covers, each ray's direction and where it meets the
    target (what :func:`_target_visibility` walks)."""
    u0, u1, v0, v1 = _pixel_box(o, w2c, fx, fy, cx, cy, width, height, verts, nv, radius, top)
    cap = max(0, u1 - u0) * max(0, v1 - v0)
    pu = np.empty(cap, dtype=np.int64)
    pv = np.empty(cap, dtype=np.int64)
    lam = np.empty(cap)
    d = np.empty((cap, 3))
    m = 0
    for v in range(v0, v1):
        b = (v - cy) / fy
        for u in range(u0, u1):
            a = (u - cx) / fx
            dx, dy, dz = _ray(rot, a, b)
            t, _, _, _ = _hit(o, dx, dy, dz, verts, nv, radius, top)
            if t == np.inf:
                continue
            pu[m] = u
            pv[m] = v
            lam[m] = t
            d[m, 0] = dx
            d[m, 1] = dy
            d[m, 2] = dz
            m += 1
    return pu[:m], pv[:m], lam[:m], d[:m]


@nb.njit(cache=True)
def _visible_rays(o, w2c, fx, fy, cx, cy, width, height, pu, pv, lam, d, verts, nverts, radii,
                   heights, rows, still):
    """Rays that no body of ``rows`` meets before the target, among those where ``still`` (the
    count of the other bodies that hide the ray) is 0."""
    boxes = np.empty((rows.shape[0], 4), dtype=np.int64)
    for i in range(rows.shape[0]):
        k = rows[i]
        u0, u1, v0, v1 = _pixel_box(o, w2c, fx, fy, cx, cy, width, height, verts[k],
                                    nverts[k], radii[k], heights[k])
        boxes[i, 0] = u0
        boxes[i, 1] = u1
        boxes[i, 2] = v0
        boxes[i, 3] = v1
    visible = 0
    for p in range(pu.shape[0]):
        if still[p] > 0:
            continue
        u = pu[p]
        v = pv[p]
        seen = True
        for i in range(rows.shape[0]):
            if not (boxes[i, 0] <= u < boxes[i, 1] and boxes[i, 2] <= v < boxes[i, 3]):
                continue
            k = rows[i]
            t, _, _, _ = _hit(o, d[p, 0], d[p, 1], d[p, 2], verts[k], nverts[k], radii[k],
                              heights[k])
            if t < lam[p]:
                seen = False
                break
        if seen:
            visible += 1
    return visible


@nb.njit(cache=True)
def _target_visibility(o, rot, w2c, fx, fy, cx, cy, width, height, verts, nverts, radii,
                       heights, target):
    """Visible and amodal pixel counts of body ``target`` (the shelf never hides a body)."""
    boxes = _pixel_boxes(o, w2c, fx, fy, cx, cy, width, height, verts, nverts, radii, heights)
    u0, u1, v0, v1 = boxes[target]
    # only bodies whose pixel box meets the target's can hide it
    near = np.empty(verts.shape[0], dtype=np.int64)
    m = 0
    for k in range(verts.shape[0]):
        if k != target and boxes[k, 0] < u1 and u0 < boxes[k, 1] and boxes[k, 2] < v1 \
                and v0 < boxes[k, 3]:
            near[m] = k
            m += 1
    pu, pv, lam, d = _target_rays(o, rot, w2c, fx, fy, cx, cy, width, height, verts[target],
                                  nverts[target], radii[target], heights[target])
    still = np.zeros(pu.shape[0], dtype=np.int64)
    visible = _visible_rays(o, w2c, fx, fy, cx, cy, width, height, pu, pv, lam, d, verts,
                            nverts, radii, heights, near[:m], still)
    return visible, pu.shape[0]


def _shelf_rgb(face: np.ndarray, shade: np.ndarray) -> np.ndarray:
    base = np.where((face == 0)[..., None], np.array(FRAME_COLOR, float),
                    np.array(SHELF_COLOR, float))
    return np.minimum(255.0, base * shade[..., None]).astype(np.uint8)


_BACKGROUNDS: OrderedDict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = OrderedDict()
_BACKGROUND_CACHE_SIZE = 32


def background(camera: Camera, shelf: Shelf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Depth (float64), face index (int8) and RGB (uint8) of the empty shelf, cached.

    Face indices: 0 the frame around the open face, 1 floor, 2 left wall, 3 right wall, 4 back,
    5 top.
    """
    key = (camera.key, shelf.width, shelf.depth, shelf.height)
    hit = _BACKGROUNDS.get(key)
    if hit is not None:
        _BACKGROUNDS.move_to_end(key)
        return hit
    o = camera.position
    if o[1] >= 0.0:
        raise ValueError("the camera must stand in front of the open face (world y < 0)")
    depth, face, shade = _background(o, camera.rotation, camera.fx, camera.fy, camera.cx,
                                     camera.cy, camera.width, camera.height, shelf.width,
                                     shelf.depth, shelf.height, _FACE_NORMALS)
    out = (depth, face, _shelf_rgb(face, shade))
    for a in out:
        a.setflags(write=False)
    _BACKGROUNDS[key] = out
    if len(_BACKGROUNDS) > _BACKGROUND_CACHE_SIZE:
        _BACKGROUNDS.popitem(last=False)
    return out


def render(scene: Scene, camera: Camera | None = None) -> Observation:
    """Render a scene as the camera sees it.

    Parameters
    ----------
    scene : Scene
        Ground truth.
    camera : Camera, optional
        Another camera than ``scene.camera``.

    Returns
    -------
    Observation
        Depth (float32, metres along the optical axis; the shelf's floor, walls, back and top
        are rendered too), segmentation (int32: 0 shelf, else body id), RGB (uint8), the target's
        visible mask, and, as ground truth, its amodal mask.
    """
    cam = camera or scene.camera
    bg_depth, _, bg_rgb = background(cam, scene.shelf)
    depth = bg_depth.copy()
    rgb = bg_rgb.copy()
    seg = np.zeros(depth.shape, dtype=np.int32)
    pk = scene.packed
    target = scene._index[scene.target_id]
    amodal = _render_bodies(depth, seg, rgb, cam.position, cam.rotation,
                            np.ascontiguousarray(cam.world_to_camera), cam.fx, cam.fy, cam.cx,
                            cam.cy, pk.verts, pk.nverts, pk.radii, pk.heights, pk.ids,
                            pk.colors, target)
    return Observation(
        depth=depth.astype(np.float32),
        rgb=rgb,
        segmentation=seg,
        target_mask=seg == scene.target_id,
        camera=cam,
        shelf=scene.shelf,
        target_size=target_size(scene),
        amodal_mask=amodal,
    )


def target_size(scene: Scene) -> tuple[float, float, float]:
    """The target's known dimensions ``(sx, sy, height)``: box sides before yaw, or extent."""
    t = scene.target
    if t.kind == "box":
        return float(t.size[0]), float(t.size[1]), float(t.height)
    dx, dy, h = t.extent
    return float(dx), float(dy), float(h)


def target_pixels(scene: Scene, camera: Camera | None = None) -> tuple[int, int]:
    """Visible and amodal pixel counts of the target, without rendering the whole image."""
    cam = camera or scene.camera
    pk = scene.packed
    return _target_visibility(cam.position, cam.rotation, np.ascontiguousarray(cam.world_to_camera),
                              cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height, pk.verts,
                              pk.nverts, pk.radii, pk.heights, scene._index[scene.target_id])


def visible_fraction(scene: Scene, camera: Camera | None = None) -> float:
    """Share of the target's amodal pixels that the camera sees (the paper's success measure).

    Returns 0 when the target projects to no pixel at all.
    """
    visible, total = target_pixels(scene, camera)
    return visible / total if total else 0.0
