"""Object segmentation from depth discontinuities, and colour-threshold target detection.

Two things a robot in front of a shelf can compute from its own sensors (Sections IV-B and VI-D
of the paper): a segmentation of the depth image into one region per object, used to place
pushes, and the mask of the green target in the colour image.

Depth segmentation
------------------
:func:`segment_depth` sees only a depth image, the camera and the shelf's interior size.

1. **Foreground.** A pixel is an object pixel when its depth is clearly in front of the empty
   shelf seen from the same camera (:func:`laxray.render.background`, i.e. known shelf geometry,
   not ground truth) and its back-projected point lies inside the shelf.
2. **Discontinuities.** Bodies on a shelf are convex. Under a perspective camera the inverse
   depth ``w = 1 / z`` of the surface of one convex body, seen from outside, is a *concave*
   function of the pixel coordinates (the map ``(X, Y, Z) -> (X/Z, Y/Z, 1/Z)`` is projective and
   keeps the body convex; the visible surface is the upper boundary in ``w``), and samples of a
   concave function form a concave sequence. Along every image row and column, therefore, the
   slope of ``w`` never increases inside one body, whatever its faces, edges or how grazing the
   view. A slope that *increases* by more than ``concavity_tol`` (a valley) can only be a boundary
   between two bodies: an occluding contour or the crease where two bodies meet. Of the two
   pixel links at a valley, the one with the steeper slope is cut. Links whose 4-pixel window
   leaves the foreground (or crosses a hole) fall back to a relative depth-jump test
   (``jump_rel``); any jump larger than ``jump_max`` is always cut.
3. **Regions.** Pixels away from every cut link (and from links marked as possible
   boundaries) are joined over uncut links by union-find; groups of at least ``seed_size``
   pixels seed one region each. The seeds then grow over the boundary bands by a priority
   flood (as a watershed): an unlabelled pixel is claimed, cheapest first, by the neighbouring
   region whose surface it continues best (the relative second difference of ``w``), never at
   a misfit above ``grow_max``. Foreground no seed reached (thin bodies that are all boundary)
   forms regions of its own. Regions smaller than ``min_size`` pixels are merged into the
   neighbour across their smallest depth jump (in increasing order of jump, as Felzenszwalb and
   Huttenlocher's post-processing) if that jump is below ``merge_max``; those left too small
   are dropped to 0.
4. **Colour** (optional, ``rgb=``). A link whose two sides differ in chromaticity is a possible
   boundary as well; afterwards neighbouring regions of one colour whose border the growth
   would accept are joined (:func:`_merge_same_colour`).
5. **Holes.** Pixels without a reading (NaN, inf, <= 0) take the depth and the fore/background
   state of their nearest reading before linking (``fill_holes``); links that touch such a pixel
   use only the depth-jump test. Hole pixels thus get their surroundings' label.

What depth cannot tell apart: two bodies whose visible faces continue each other smoothly
(coplanar front faces side by side, or a body just behind another whose surface happens to
continue the front one's curvature) come out as one region.

Target detection
----------------
:func:`detect_target` thresholds the colour image in HSV (hue range, minimum saturation and
value), then removes connected components smaller than ``min_pixels``. The default range fits
the simulator's green target, ``(40, 190, 60)`` at any Lambertian shading, and none of the
occluder palette or the wooden shelf.

This module is perception: it must not import :mod:`laxray.sim` nor read a
:class:`~laxray.scene.Scene`.
"""

from __future__ import annotations

import heapq
import math

import numba as nb
import numpy as np

from ..camera import Camera
from ..render import background
from ..scene import Shelf
from .colour import (
    DEFAULT_TARGET_HUE,
    chroma_excess,
    detect_target,
    rgb_to_hsv,
    window_colour,
)
from .segment_quality import match_labels, segmentation_iou

__all__ = [
    "DEFAULT_TARGET_HUE",
    "detect_target",
    "match_labels",
    "rgb_to_hsv",
    "segment_depth",
    "segmentation_iou",
]


# ---------------------------------------------------------------------------------------------
# depth segmentation


@nb.njit(cache=True)
def _foreground(depth, bg, o, rot, fx, fy, cx, cy, half_w, shelf_d, shelf_h, tol, noise):
    """Valid readings and object pixels: in front of the empty shelf and inside it."""
    height, width = depth.shape
    valid = np.zeros((height, width), dtype=np.bool_)
    fg = np.zeros((height, width), dtype=np.bool_)
    for v in range(height):
        b = (v - cy) / fy
        for u in range(width):
            d = depth[v, u]
            if not (d > 0.0 and d < math.inf):
                continue
            valid[v, u] = True
            if not (d < bg[v, u] - tol - 4.0 * noise * d * d):  # also False where bg is NaN
                continue
            a = (u - cx) / fx
            px = o[0] + d * (rot[0, 0] * a + rot[0, 1] * b + rot[0, 2])
            py = o[1] + d * (rot[1, 0] * a + rot[1, 1] * b + rot[1, 2])
            pz = o[2] + d * (rot[2, 0] * a + rot[2, 1] * b + rot[2, 2])
            if -half_w < px < half_w and 0.0 < py < shelf_d and 0.0 < pz < shelf_h:
                fg[v, u] = True
    return valid, fg


@nb.njit(cache=True)
def _fill_holes(depth, fg, valid):
    """Depth and foreground state of the nearest valid reading (breadth-first, 4-neighbours)."""
    height, width = depth.shape
    n = height * width
    d = depth.copy()
    f = fg.copy()
    done = valid.copy()
    queue = np.empty(n, dtype=np.int64)
    head = 0
    tail = 0
    for v in range(height):
        for u in range(width):
            if done[v, u]:
                queue[tail] = v * width + u
                tail += 1
    dv = (0, 0, 1, -1)
    du = (1, -1, 0, 0)
    while head < tail:
        p = queue[head]
        head += 1
        v = p // width
        u = p % width
        for k in range(4):
            y = v + dv[k]
            x = u + du[k]
            if 0 <= y < height and 0 <= x < width and not done[y, x]:
                done[y, x] = True
                d[y, x] = d[v, u]
                f[y, x] = f[v, u]
                queue[tail] = y * width + x
                tail += 1
    return d, f


@nb.njit(cache=True)
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@nb.njit(cache=True)
def _union(parent, size, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra == rb:
        return
    if size[ra] < size[rb]:
        ra, rb = rb, ra
    parent[rb] = ra
    size[ra] += size[rb]


@nb.njit(cache=True)
def _cut(wpp, wp, wq, wqn, okpp, okp, okq, okqn, concavity_tol, jump_rel, jump_max, noise):
    """Whether the link between neighbours p and q (scan order pp, p, q, qn) may be a boundary.

    ``w`` is inverse depth; ``ok`` says a pixel is a real foreground reading (not a filled
    hole, not background). ``noise`` (depth noise sigma at 1 m, growing as depth squared) widens
    the tolerances: about 3 sigma of a second difference, of a first difference.
    """
    s = wq - wp
    wm = max(wp, wq)
    r = abs(s) / wm
    sig = noise / wm  # relative sigma of one reading: noise * d^2 / d
    if r > jump_max:
        return True
    jump = jump_rel + 4.2 * sig
    if not (okp and okq):
        return r > jump
    tol = (concavity_tol + 7.3 * sig) * wm
    tests = 0
    if okpp:
        tests += 1
        if s - (wp - wpp) > tol:  # the slope rises at p: a valley
            return True
    if okqn:
        tests += 1
        if (wqn - wq) - s > tol:  # valley at q
            return True
    return tests < 2 and r > jump


@nb.njit(cache=True)
def _colour_cut(rgb, fg, v, u, dv, du, colour_tol, rgb_noise):
    """Whether the colours on the two sides of the link (v, u) -> (v + dv, u + du) differ.

    Compares the chromaticity (each channel over their sum, which Lambertian shading leaves
    as it is) of the mean colour of a 3 x 2 window on each side (the link's two pixels and
    the one beyond each, over three rows or columns). The tolerance is widened by 3.5 sigma of
    the difference that colour noise of ``rgb_noise`` levels per channel gives at the windows'
    brightness; windows darker than 10 levels a channel say nothing.
    """
    if dv == 0:  # horizontal link: p side columns u-1, u; q side u+1, u+2
        ra, ga, ba, na = window_colour(rgb, fg, v - 1, v + 2, u - 1, u + 1)
        rb, gb, bb, nb_ = window_colour(rgb, fg, v - 1, v + 2, u + 1, u + 3)
    else:
        ra, ga, ba, na = window_colour(rgb, fg, v - 1, v + 1, u - 1, u + 2)
        rb, gb, bb, nb_ = window_colour(rgb, fg, v + 1, v + 3, u - 1, u + 2)
    if na < 2 or nb_ < 2:
        return False
    return chroma_excess(ra, ga, ba, na, rb, gb, bb, nb_, colour_tol, rgb_noise) > 0.0


@nb.njit(cache=True)
def _flag_links(w, fg, ok, concavity_tol, jump_rel, jump_max, noise, rgb, colour_tol,
                rgb_noise):
    """Links that may be a boundary: ``hcut[v, u]`` between (v, u) and (v, u + 1), ``vcut[v, u]``
    between (v, u) and (v + 1, u); ``marked``: pixels at either end of one (a band 2-3 wide).
    With a colour image (``rgb.shape[0] > 0``) a link across a change of colour is one too."""
    use_rgb = rgb.shape[0] > 0
    height, width = w.shape
    hcut = np.zeros((height, width), dtype=np.bool_)
    vcut = np.zeros((height, width), dtype=np.bool_)
    marked = np.zeros((height, width), dtype=np.bool_)
    for v in range(height):
        for u in range(width - 1):
            if not (fg[v, u] and fg[v, u + 1]):
                continue
            okpp = u >= 1 and ok[v, u - 1]
            okqn = u + 2 < width and ok[v, u + 2]
            wpp = w[v, u - 1] if okpp else 0.0
            wqn = w[v, u + 2] if okqn else 0.0
            if _cut(wpp, w[v, u], w[v, u + 1], wqn, okpp, ok[v, u], ok[v, u + 1], okqn,
                    concavity_tol, jump_rel, jump_max, noise) or (
                    use_rgb and _colour_cut(rgb, fg, v, u, 0, 1, colour_tol, rgb_noise)):
                hcut[v, u] = True
                marked[v, u] = True
                marked[v, u + 1] = True
    for v in range(height - 1):
        for u in range(width):
            if not (fg[v, u] and fg[v + 1, u]):
                continue
            okpp = v >= 1 and ok[v - 1, u]
            okqn = v + 2 < height and ok[v + 2, u]
            wpp = w[v - 1, u] if okpp else 0.0
            wqn = w[v + 2, u] if okqn else 0.0
            if _cut(wpp, w[v, u], w[v + 1, u], wqn, okpp, ok[v, u], ok[v + 1, u], okqn,
                    concavity_tol, jump_rel, jump_max, noise) or (
                    use_rgb and _colour_cut(rgb, fg, v, u, 1, 0, colour_tol, rgb_noise)):
                vcut[v, u] = True
                marked[v, u] = True
                marked[v + 1, u] = True
    return hcut, vcut, marked


@nb.njit(cache=True)
def _components(keep, hcut, vcut, parent, size):
    """Union-find over 4-neighbours that are both ``keep`` and whose link is not cut."""
    height, width = keep.shape
    for v in range(height):
        for u in range(width):
            if not keep[v, u]:
                continue
            p = v * width + u
            if u + 1 < width and keep[v, u + 1] and not hcut[v, u]:
                _union(parent, size, p, p + 1)
            if v + 1 < height and keep[v + 1, u] and not vcut[v, u]:
                _union(parent, size, p, p + width)


@nb.njit(cache=True)
def _step_cost(lab, w, ok, v, u, y, x, dy, dx):
    """Relative misfit of pixel (v, u) to the surface of its labelled neighbour (y, x).

    The second difference through the neighbour and the pixel beyond it, where that has the same
    label (a plane or a smooth surface continues at no cost); else the plain relative step.
    """
    height, width = lab.shape
    yy = y - dy
    xx = x - dx
    if (0 <= yy < height and 0 <= xx < width and lab[yy, xx] == lab[y, x] and ok[y, x]
            and ok[yy, xx] and ok[v, u]):
        return abs(w[v, u] - 2.0 * w[y, x] + w[yy, xx]) / w[v, u]
    return abs(w[v, u] - w[y, x]) / w[v, u]


@nb.njit(cache=True)
def _grow(lab, w, fg, ok, grow_max, noise):
    """Give unlabelled foreground pixels the label of the surface they continue best.

    A priority flood (as a watershed): pixels are claimed in increasing order of their misfit
    (:func:`_step_cost`) to a labelled neighbour; misfits above ``grow_max`` (plus 3 sigma of
    the noise of a second difference) are never taken.
    """
    height, width = lab.shape
    dv = (0, 0, 1, -1)
    du = (1, -1, 0, 0)
    heap = [(0.0, np.int64(0), np.int32(0))]
    heap.pop()
    for v in range(height):
        for u in range(width):
            if lab[v, u] == 0:
                continue
            for k in range(4):
                y = v + dv[k]
                x = u + du[k]
                if 0 <= y < height and 0 <= x < width and fg[y, x] and lab[y, x] == 0:
                    c = _step_cost(lab, w, ok, y, x, v, u, dv[k], du[k])
                    if c < grow_max + 7.3 * noise / w[y, x]:
                        heapq.heappush(heap, (c, np.int64(y * width + x), lab[v, u]))
    while heap:
        c, p, label = heapq.heappop(heap)
        v = p // width
        u = p % width
        if lab[v, u] != 0:
            continue
        lab[v, u] = label
        for k in range(4):
            y = v + dv[k]
            x = u + du[k]
            if 0 <= y < height and 0 <= x < width and fg[y, x] and lab[y, x] == 0:
                c = _step_cost(lab, w, ok, y, x, v, u, dv[k], du[k])
                if c < grow_max + 7.3 * noise / w[y, x]:
                    heapq.heappush(heap, (c, np.int64(y * width + x), label))


@nb.njit(cache=True)
def _number(keep, hcut, vcut, lab, first, min_count):
    """Label the components of ``keep`` (over uncut links) from ``first + 1`` on, skipping
    those smaller than ``min_count``; returns the last label used."""
    height, width = keep.shape
    n = height * width
    parent = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    _components(keep, hcut, vcut, parent, size)
    lut = np.zeros(n, dtype=np.int32)
    nxt = first
    for v in range(height):
        for u in range(width):
            if not keep[v, u]:
                continue
            root = _find(parent, v * width + u)
            if size[root] < min_count:
                continue
            if lut[root] == 0:
                nxt += 1
                lut[root] = nxt
            lab[v, u] = lut[root]
    return nxt


@nb.njit(cache=True)
def _segment(depth, fg, real, concavity_tol, jump_rel, jump_max, noise, seed_size, grow_max,
             min_size, merge_max, rgb, colour_tol, rgb_noise):
    height, width = depth.shape
    n = height * width
    w = np.zeros((height, width))
    ok = np.zeros((height, width), dtype=np.bool_)
    for v in range(height):
        for u in range(width):
            if fg[v, u]:
                w[v, u] = 1.0 / depth[v, u]
                ok[v, u] = real[v, u]
    hcut, vcut, marked = _flag_links(w, fg, ok, concavity_tol, jump_rel, jump_max, noise, rgb,
                                     colour_tol, rgb_noise)
    # seeds: foreground away from every possible boundary, grown over the boundary bands
    lab = np.zeros((height, width), dtype=np.int32)
    nxt = _number(fg & ~marked, hcut, vcut, lab, 0, seed_size)
    _grow(lab, w, fg, ok, grow_max, noise)
    # foreground that no seed reached (thin bodies that are all boundary): its own components
    # (plain 4-connectivity: within a thin strip the links are too often cut)
    none = np.zeros((height, width), dtype=np.bool_)
    nxt = _number(fg & (lab == 0), none, none, lab, nxt, 1)
    # regions still too small join the neighbour across their smallest jump, smallest first
    areas = np.zeros(nxt + 1, dtype=np.int64)
    for v in range(height):
        for u in range(width):
            areas[lab[v, u]] += 1
    rp = np.arange(nxt + 1)
    ca = np.empty(2 * n, dtype=np.int64)
    cb = np.empty(2 * n, dtype=np.int64)
    cr = np.empty(2 * n)
    nc = 0
    for v in range(height):
        for u in range(width):
            a = lab[v, u]
            if a == 0:
                continue
            for k in range(2):
                y = v + k
                x = u + 1 - k
                if y >= height or x >= width:
                    continue
                b = lab[y, x]
                if b == 0 or b == a or (areas[a] >= min_size and areas[b] >= min_size):
                    continue
                ca[nc] = a
                cb[nc] = b
                cr[nc] = abs(w[v, u] - w[y, x]) / max(w[v, u], w[y, x])
                nc += 1
    order = np.argsort(cr[:nc])
    for k in range(nc):
        i = order[k]
        if cr[i] >= merge_max:
            break
        ra = _find(rp, ca[i])
        rb = _find(rp, cb[i])
        if ra != rb and (areas[ra] < min_size or areas[rb] < min_size):
            _union(rp, areas, ra, rb)
    # final labels 1..k in raster order of first pixel; regions still too small -> 0
    out = np.zeros((height, width), dtype=np.int32)
    lut = np.zeros(nxt + 1, dtype=np.int32)
    k = 0
    for v in range(height):
        for u in range(width):
            if lab[v, u] == 0:
                continue
            root = _find(rp, lab[v, u])
            if areas[root] < min_size:
                continue
            if lut[root] == 0:
                k += 1
                lut[root] = k
            out[v, u] = lut[root]
    return out


def _border_misfits(lab: np.ndarray, w: np.ndarray):
    """Every link between two labelled regions as (label a, label b, misfit, inverse depth).

    The misfit is :func:`_step_cost`'s, taken from the side where it is smaller: the relative
    second difference of inverse depth through the link and the pixel behind one end, where
    that pixel has the same label as its end; else the relative step across the link.
    """
    out = []
    for axis in (1, 0):
        n = lab.shape[axis]

        def cut(a: int, b: int, axis: int = axis, n: int = n) -> tuple:
            """Pixels ``a`` .. ``n + b - 1`` along ``axis``."""
            return (slice(a, n + b), slice(None)) if axis == 0 else (slice(None), slice(a, n + b))

        # p, q, the pixel before p and the one after q, over links that have all four
        lp, lq = lab[cut(1, -2)], lab[cut(2, -1)]
        lpp, lqn = lab[cut(0, -3)], lab[cut(3, 0)]
        wp, wq = w[cut(1, -2)], w[cut(2, -1)]
        wpp, wqn = w[cut(0, -3)], w[cut(3, 0)]
        keep = (lp > 0) & (lq > 0) & (lp != lq)
        step = np.abs(wq - wp) / np.maximum(wp, wq)
        fwd = np.where(lpp == lp, np.abs(wq - 2.0 * wp + wpp) / wq, np.inf)
        bwd = np.where(lqn == lq, np.abs(wp - 2.0 * wq + wqn) / wp, np.inf)
        mis = np.minimum(np.minimum(fwd, bwd), step)
        out.append((lp[keep], lq[keep], mis[keep], np.maximum(wp, wq)[keep]))
    return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))


def _merge_same_colour(lab: np.ndarray, depth: np.ndarray, rgb: np.ndarray, colour_tol: float,
                       grow_max: float, noise: float) -> np.ndarray:
    """Join neighbouring regions of one colour whose surfaces continue across their border.

    Two regions are joined when their median chromaticities differ by less than ``colour_tol``
    (largest channel difference) and the median misfit of their common border's
    links (:func:`_border_misfits`) is one the growth would accept (``grow_max`` plus 7.3
    sigma of the noise at the border's depth, as :func:`_grow`): noise can draw a closed valley
    through one body, but not change its colour. Labels are renumbered 1..k in raster order.
    """
    n = int(lab.max(initial=0)) + 1
    if n <= 2:
        return lab
    a, b, mis, wm = _border_misfits(lab, 1.0 / depth)
    if len(a) == 0:
        return lab
    lo = np.minimum(a, b).astype(np.int64)
    hi = np.maximum(a, b).astype(np.int64)
    # each region's colour: the median chromaticity of its pixels (a filled hole or a boundary
    # pixel of another colour does not move it)
    flat = lab.ravel()
    pix = rgb.reshape(-1, 3)
    pix = pix / np.maximum(pix.sum(1, keepdims=True), 1e-9)
    order = np.argsort(flat, kind="stable")
    labels, starts = np.unique(flat[order], return_index=True)
    chroma = np.zeros((n, 3))
    for lab_k, part in zip(labels, np.split(order, starts[1:]), strict=True):
        chroma[lab_k] = np.median(pix[part], axis=0)
    parent = np.arange(n)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    pair = lo * n + hi
    order = np.argsort(pair, kind="stable")
    keys, starts = np.unique(pair[order], return_index=True)
    ends = np.append(starts[1:], len(order))
    for key, s0, s1 in zip(keys, starts, ends, strict=True):
        i, j = divmod(int(key), n)
        if np.abs(chroma[i] - chroma[j]).max() >= colour_tol:
            continue
        links = order[s0:s1]
        if np.median(mis[links]) >= grow_max + 7.3 * noise / np.median(wm[links]):
            continue
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    roots = np.array([find(i) for i in range(n)])
    merged = roots[lab]
    _, first = np.unique(merged.ravel(), return_index=True)
    lut = np.zeros(n, dtype=np.int32)
    ranked = [r for r in merged.ravel()[np.sort(first)] if r != 0]
    lut[np.array(ranked, dtype=np.int64)] = np.arange(1, len(ranked) + 1, dtype=np.int32)
    return lut[merged]


def _check_depth(depth: np.ndarray, camera: Camera) -> np.ndarray:
    if not isinstance(camera, Camera):
        raise TypeError(f"camera must be a laxray Camera, got {type(camera).__name__}")
    arr = np.asarray(depth)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"depth must be a real-valued array, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise ValueError(f"depth must be a 2-D image, got shape {arr.shape}")
    if arr.shape != (camera.height, camera.width):
        raise ValueError(f"depth has shape {arr.shape} but the camera's image is "
                         f"{camera.height} x {camera.width} (height x width)")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.any(np.isfinite(arr) & (arr > 0)):
        raise ValueError("depth has no valid reading (every pixel is NaN, inf or <= 0)")
    return arr


def _check_positive(**values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


def segment_depth(depth: np.ndarray, camera: Camera, shelf: Shelf, *,
                  noise: float = 0.0, background_tol: float = 0.002,
                  concavity_tol: float = 0.002, jump_rel: float = 0.015,
                  jump_max: float = 0.08, seed_size: int = 4, grow_max: float = 0.02,
                  min_size: int = 15, merge_max: float = 0.10,
                  fill_holes: bool = True, rgb: np.ndarray | None = None,
                  colour_tol: float = 0.03, rgb_noise: float = 2.0,
                  merge_colour: bool = True) -> np.ndarray:
    """Segment a depth image of a shelf into one region per object.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(height, width)`` metres along the optical axis; NaN, inf or <= 0 where there is no
        reading. Must match the camera's image size.
    camera : Camera
        Intrinsics and camera-to-world pose in the shelf frame.
    shelf : Shelf
        Interior size of the shelf.
    noise : float, default 0.0
        Standard deviation of the sensor's depth noise at 1 m, metres, taken to grow as depth
        squared (structured-light and stereo sensors; about 0.001-0.003 for a PrimeSense). Every
        tolerance below is widened by its multiple of the noise at each pixel's depth (4 sigma
        for the background test, about 3 sigma of a first or second difference for the others).
        0 for noiseless (simulated) depth.
    background_tol : float, default 0.002
        Metres a reading must lie in front of the empty shelf's depth to be an object pixel.
    concavity_tol : float, default 0.002
        Largest rise of the slope of inverse depth between two neighbouring links, relative to
        the inverse depth, still taken as one convex body (a second difference; about 1.3 mm of
        depth at 0.65 m).
    jump_rel : float, default 0.015
        Relative depth jump that cuts a link where the concavity test cannot be made on both
        sides (at the foreground's border, next to holes).
    jump_max : float, default 0.08
        Relative depth jump that always cuts a link.
    seed_size : int, default 4
        Smallest group of pixels away from every cut link that seeds a region.
    grow_max : float, default 0.02
        Largest misfit (relative second difference of inverse depth, or relative step where no
        second difference can be formed) at which a region claims a boundary pixel.
    min_size : int, default 15
        Regions smaller than this (pixels) are merged into a neighbour or dropped.
    merge_max : float, default 0.10
        Largest relative depth jump across which a small region is merged into a neighbour.
    fill_holes : bool, default True
        Give pixels without a reading the depth and fore/background state of their nearest
        reading, so that they take their surroundings' label. Without it they are labelled 0
        and break the links around them.
    rgb : numpy.ndarray, optional
        ``(height, width, 3)`` integer colour image registered to the depth. A link across a
        change of chromaticity is then a possible boundary too, and neighbouring regions of
        one colour whose border continues are joined (see ``docs/segmentation.md``).
    colour_tol : float, default 0.03
        Chromaticity difference (largest channel of colour over the sum of channels) that
        counts as a change of colour; widened by 3.5 sigma of the colour noise.
    rgb_noise : float, default 2.0
        Standard deviation of the colour noise per channel, levels of 0-255.
    merge_colour : bool, default True
        With ``rgb``, join neighbouring regions of one colour whose surfaces continue.

    Returns
    -------
    numpy.ndarray
        ``(height, width)`` int32: 0 for the shelf (and dropped specks), ``1..k`` one label per
        region, numbered in raster order of their first pixel.

    Raises
    ------
    ValueError
        If the depth image does not match the camera, has no valid reading, or a parameter is
        out of range; also when the camera is not in front of the open face.
    TypeError
        If ``camera`` or ``shelf`` is not a laxray Camera / Shelf.

    Notes
    -----
    Runs in a few milliseconds for a 256 x 256 image (compiled with numba; the first call in a
    process compiles or loads the cache). Bodies whose visible faces continue each other
    smoothly (coplanar faces side by side) come out as one region, and a body seen on both
    sides of a nearer one as two.
    """
    d = _check_depth(depth, camera)
    if not isinstance(shelf, Shelf):
        raise TypeError(f"shelf must be a laxray Shelf, got {type(shelf).__name__}")
    _check_positive(noise=noise, background_tol=background_tol, concavity_tol=concavity_tol,
                    jump_rel=jump_rel, jump_max=jump_max, grow_max=grow_max,
                    merge_max=merge_max, colour_tol=colour_tol, rgb_noise=rgb_noise)
    for name, v in (("seed_size", seed_size), ("min_size", min_size)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    bg, _, _ = background(camera, shelf)
    valid, fg = _foreground(d, bg, camera.position, camera.rotation, camera.fx, camera.fy,
                            camera.cx, camera.cy, 0.5 * shelf.width, shelf.depth, shelf.height,
                            float(background_tol), float(noise))
    if fill_holes and not valid.all():
        d, fg = _fill_holes(d, fg, valid)
    if rgb is None:
        colour = np.zeros((0, 0, 3))
    else:
        colour = np.asarray(rgb)
        if colour.shape != (camera.height, camera.width, 3) or colour.dtype.kind not in "iu":
            raise ValueError(f"rgb is {colour.dtype} {colour.shape}, expected an integer "
                             f"{(camera.height, camera.width, 3)} image for the camera")
        colour = np.ascontiguousarray(colour, dtype=np.float64)
    lab = _segment(d, fg, valid, float(concavity_tol), float(jump_rel), float(jump_max),
                   float(noise), int(seed_size), float(grow_max), int(min_size),
                   float(merge_max), colour, float(colour_tol), float(rgb_noise))
    if rgb is not None and merge_colour:
        lab = _merge_same_colour(lab, d, colour, float(colour_tol), float(grow_max),
                                 float(noise))
    return lab
