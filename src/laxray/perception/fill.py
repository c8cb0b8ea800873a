"""Missing depth readings filled from the neighbour the colour image says they continue.

A depth camera leaves pixels without a reading where it cannot measure, mostly beside the
edges of objects: a structured-light camera (PrimeSense, Kinect v1) cannot light the surface
just behind an edge from its projector (a *projector shadow*, on the side of the edge away from
the projector), and loses readings along depth edges; stereo and time-of-flight cameras lose
them at edges too. The colour camera still sees every such pixel. Left missing, they say
nothing: the exact occupancy cannot rule out a target pose whose core falls on them although
the camera sees the shelf there, the bare-shelf test puts mass on them, and the bodies'
visible extents shrink where their edge pixels dropped out.

:func:`fill_missing` fills each run of missing pixels along an image row (then, for what is
left, along a column) from the valid reading just before or just after it, whichever the
pixel's colour continues:

* the pixel's chromaticity (each channel over the sum, which Lambertian shading leaves as it
  is; the mean of the pixel and the ones above and below it) is compared with the mean of the
  valid readings in a 3 x 3 window beyond each end of the run; a side *matches* when they
  differ by at most ``colour_tol`` plus 3.5 sigma of what colour noise of ``rgb_noise`` levels
  gives at their brightness (as :func:`laxray.perception.segment.segment_depth` does);
* one side matches: the pixel takes that side's depth. In a projector shadow the pixels have
  the colour of the farther surface behind the edge, the surface the camera sees there, so they
  take its depth; the edge pixels of a body that dropped out have the body's colour and take
  the body's;
* both match: if the two ends lie within ``jump_rel`` of each other (one surface) the pixel
  takes the inverse depth interpolated between them (exact on a plane); across a larger step
  it takes the *nearer* end's depth, which rules out no target pose a too-far value could;
* neither matches (something of a third colour), the run is longer than ``max_gap`` pixels, or
  the pixel is too dark for its colour to say anything: the pixel stays missing.

A frame without missing readings comes back unchanged (the same values), so noiseless
simulation is not affected. This module is perception: it reads only the two images.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .colour import chroma_excess, window_colour

__all__ = ["fill_missing"]


@nb.njit(cache=True)
def _side(rgb, valid, v, u0, u1, vertical):
    """Channel sums and count of the valid pixels in a 3-wide window: along a row, rows
    v-1..v+1 and columns u0..u1-1; along a column (``vertical``), the transpose."""
    if vertical:
        return window_colour(rgb, valid, u0, u1, v - 1, v + 2)
    return window_colour(rgb, valid, v - 1, v + 2, u0, u1)


@nb.njit(cache=True)
def _match(pr, pg, pb, pn, sr, sg, sb, sn, colour_tol, rgb_noise):
    """Whether two colour sums (``pn`` and ``sn`` pixels) have one chromaticity."""
    if pn < 1 or sn < 2:
        return False
    return chroma_excess(pr, pg, pb, pn, sr, sg, sb, sn, colour_tol, rgb_noise) <= 0.0


@nb.njit(cache=True)
def _fill_lines(depth, rgb, valid, out, done, vertical, max_gap, colour_tol, rgb_noise,
                jump_rel, shelf):
    """One pass over every row (or column, ``vertical``): fill ``out`` and mark ``done``.
    ``shelf``: the bare shelf's depth per pixel (an empty array: not known)."""
    use_shelf = shelf.shape[0] > 0
    height, width = valid.shape
    lines = width if vertical else height
    length = height if vertical else width
    for v in range(lines):
        u = 0
        while u < length:
            y, x = (u, v) if vertical else (v, u)
            if valid[y, x]:
                u += 1
                continue
            a = u
            while u < length:
                y, x = (u, v) if vertical else (v, u)
                if valid[y, x]:
                    break
                u += 1
            b = u  # missing run a..b-1
            if b - a > max_gap:
                continue
            lo = a - 1
            hi = b
            has_lo = lo >= 0
            has_hi = hi < length
            if not (has_lo or has_hi):
                continue
            zl = 0.0
            zh = 0.0
            lr = lg = lb = hr = hg = hb = 0.0
            ln = hn = 0
            sl = False  # the end shows the bare shelf (its depth is the shelf's there)
            sh = False
            if has_lo:
                y, x = (lo, v) if vertical else (v, lo)
                zl = depth[y, x]
                lr, lg, lb, ln = _side(rgb, valid, v, lo - 2, lo + 1, vertical)
                sl = use_shelf and abs(zl - shelf[y, x]) <= jump_rel * shelf[y, x]
            if has_hi:
                y, x = (hi, v) if vertical else (v, hi)
                zh = depth[y, x]
                hr, hg, hb, hn = _side(rgb, valid, v, hi, hi + 3, vertical)
                sh = use_shelf and abs(zh - shelf[y, x]) <= jump_rel * shelf[y, x]
            for c in range(a, b):
                pr = 0.0
                pg = 0.0
                pb = 0.0
                pn = 0
                for k in range(-1, 2):  # the pixel and its neighbours across the line
                    y, x = (c, v + k) if vertical else (v + k, c)
                    if 0 <= y < height and 0 <= x < width:
                        pr += rgb[y, x, 0]
                        pg += rgb[y, x, 1]
                        pb += rgb[y, x, 2]
                        pn += 1
                ml = has_lo and _match(pr, pg, pb, pn, lr, lg, lb, ln, colour_tol, rgb_noise)
                mh = has_hi and _match(pr, pg, pb, pn, hr, hg, hb, hn, colour_tol, rgb_noise)
                y, x = (c, v) if vertical else (v, c)
                if (ml and sl and (sh or not mh)) or (mh and sh and not ml):
                    z = shelf[y, x]  # the pixel continues the bare shelf: the shelf's depth
                elif ml and mh:
                    if abs(zl - zh) <= jump_rel * min(zl, zh):
                        t = (c - lo) / (hi - lo)
                        z = 1.0 / ((1.0 - t) / zl + t / zh)
                    else:
                        z = min(zl, zh)
                elif ml:
                    z = zl
                elif mh:
                    z = zh
                else:
                    continue
                out[y, x] = z
                done[y, x] = True


def fill_missing(depth: np.ndarray, rgb: np.ndarray, *, max_gap: int = 32,
                 colour_tol: float = 0.03, rgb_noise: float = 2.0,
                 jump_rel: float = 0.02, shelf_depth: np.ndarray | None = None,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Fill missing depth readings from the neighbour whose colour they continue.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(h, w)`` metres; NaN, inf or <= 0 where there is no reading.
    rgb : numpy.ndarray
        ``(h, w, 3)`` integer colour image registered to the depth.
    max_gap : int, default 32
        Longest run of missing pixels (along a row or column) that is filled. A projector
        shadow is ``f b (1/z_near - 1/z_far)`` pixels wide: 21 for a 0.45 m edge in front of a
        1 m wall at a 231 px focal length and a 7.5 cm baseline.
    colour_tol : float, default 0.03
        Chromaticity difference that counts as another colour; widened by 3.5 sigma of the
        colour noise.
    rgb_noise : float, default 2.0
        Colour noise per channel, levels of 0-255.
    jump_rel : float, default 0.02
        Relative difference of the two ends' depths up to which a run between two matching
        ends is taken for one surface (interpolated); above it, the nearer end's depth. Also
        how near the bare shelf's depth an end must read to show the shelf (``shelf_depth``).
    shelf_depth : numpy.ndarray, optional
        ``(h, w)`` depth of the empty shelf (:func:`laxray.render.background`), known from the
        camera and the shelf. A pixel whose colour continues an end that shows the bare shelf
        (and not another end that does not) takes the shelf's own depth at that pixel: a side
        wall seen at a grazing angle loses most of its readings, and neither end's depth is
        its depth across the gap (the wall recedes).

    Returns
    -------
    depth : numpy.ndarray
        ``(h, w)`` float64, the readings as they were, filled pixels set, NaN where still
        missing. With no missing reading, the input's values unchanged.
    filled : numpy.ndarray
        ``(h, w)`` bool, the pixels that were filled.
    """
    d = np.asarray(depth, dtype=np.float64)
    c = np.asarray(rgb)
    if d.ndim != 2 or c.shape != d.shape + (3,) or c.dtype.kind not in "iu":
        raise ValueError(f"depth {d.shape} and colour {c.dtype} {c.shape} do not match "
                         "(expected an integer (h, w, 3) image of the depth's size)")
    if isinstance(max_gap, bool) or not isinstance(max_gap, int | np.integer) or max_gap < 1:
        raise ValueError(f"max_gap must be an integer >= 1, got {max_gap!r}")
    for name, v in (("colour_tol", colour_tol), ("rgb_noise", rgb_noise),
                    ("jump_rel", jump_rel)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(d) & (d > 0)
    out = np.where(valid, d, np.nan)
    done = np.zeros(d.shape, dtype=bool)
    if valid.all() or not valid.any():
        return out, done
    colour = np.ascontiguousarray(c, dtype=np.float64)
    shelf = np.zeros((0, 0))
    if shelf_depth is not None:
        shelf = np.ascontiguousarray(shelf_depth, dtype=np.float64)
        if shelf.shape != d.shape:
            raise ValueError(f"shelf depth {shelf.shape} does not match the depth {d.shape}")
    args = (int(max_gap), float(colour_tol), float(rgb_noise), float(jump_rel), shelf)
    _fill_lines(out, colour, valid, out, done, False, *args)
    _fill_lines(out, colour, valid | done, out, done, True, *args)
    return out, done
