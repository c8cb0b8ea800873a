"""Colour-threshold target detection: the target's visible pixels from an RGB frame by a hue
window in HSV (the paper's robot found its target by colour, Section VI-D)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy import ndimage

#: Hue range (degrees) of the default target colour: the simulator's green, hue 128.
DEFAULT_TARGET_HUE = (95.0, 160.0)


def rgb_to_hsv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue (degrees, [0, 360)), saturation and value ([0, 1]) of an RGB image.

    Parameters
    ----------
    rgb : numpy.ndarray
        ``(..., 3)`` uint8 (0-255) or float in [0, 1].

    Returns
    -------
    hue, saturation, value : numpy.ndarray
        float64 arrays of shape ``rgb.shape[:-1]``; hue is 0 where the pixel is grey.
    """
    a = np.asarray(rgb)
    if a.ndim < 1 or a.shape[-1] != 3:
        raise ValueError(f"rgb must have 3 channels in its last axis, got shape {a.shape}")
    if a.dtype.kind not in "fiu":
        raise ValueError(f"rgb must be numeric, got dtype {a.dtype}")
    x = a.astype(np.float64) / 255.0 if a.dtype.kind in "iu" else a.astype(np.float64)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    mx = np.max(x, axis=-1)
    mn = np.min(x, axis=-1)
    delta = mx - mn
    safe = np.where(delta > 0, delta, 1.0)
    hue = np.where(mx == r, ((g - b) / safe) % 6.0,
                   np.where(mx == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0))
    hue = np.where(delta > 0, 60.0 * hue, 0.0) % 360.0
    sat = np.where(mx > 0, delta / np.where(mx > 0, mx, 1.0), 0.0)
    return hue, sat, mx


def detect_target(rgb: np.ndarray, hue: tuple[float, float] = DEFAULT_TARGET_HUE,
                  min_saturation: float = 0.4, min_value: float = 0.08,
                  min_pixels: int = 10) -> np.ndarray:
    """Mask of the target's visible pixels by colour thresholds in HSV.

    Parameters
    ----------
    rgb : numpy.ndarray
        ``(h, w, 3)`` uint8 colour image.
    hue : tuple of float, default (95, 160)
        Accepted hue range ``(lo, hi)`` in degrees; ``lo > hi`` wraps through 0 (e.g.
        ``(340, 20)`` for red). The default is green around the simulator's target (hue 128).
    min_saturation : float, default 0.4
        Smallest saturation accepted, in [0, 1]; the wooden shelf is about 0.2, the target 0.79.
    min_value : float, default 0.08
        Smallest value (brightness) accepted, in [0, 1]; the target in the deepest simulated
        shade is about 0.22.
    min_pixels : int, default 10
        Connected components (8-connected) smaller than this are removed as speckle; 1 keeps
        everything.

    Returns
    -------
    numpy.ndarray
        ``(h, w)`` bool mask.
    """
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[-1] != 3:
        raise ValueError(f"rgb must be an (h, w, 3) image, got shape {a.shape}")
    try:
        lo, hi = (float(h) for h in hue)
    except (TypeError, ValueError):
        raise ValueError(f"hue must be a pair of degrees (lo, hi), got {hue!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"hue bounds must be finite, got {hue!r}")
    for name, v in (("min_saturation", min_saturation), ("min_value", min_value)):
        if not (isinstance(v, int | float) and 0.0 <= v <= 1.0):
            raise ValueError(f"{name} must be in [0, 1], got {v!r}")
    if isinstance(min_pixels, bool) or not isinstance(min_pixels, int | np.integer) \
            or min_pixels < 1:
        raise ValueError(f"min_pixels must be an integer >= 1, got {min_pixels!r}")
    h, s, v = rgb_to_hsv(a)
    if hi - lo >= 360.0:
        in_hue = np.ones(h.shape, dtype=bool)
    else:
        lo, hi = lo % 360.0, hi % 360.0  # (300, 360) -> (300, 0): wraps, as it should
        in_hue = (h >= lo) & (h <= hi) if lo <= hi else (h >= lo) | (h <= hi)
    mask = in_hue & (s >= min_saturation) & (v >= min_value)
    if min_pixels > 1 and mask.any():
        lab, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
        sizes = np.bincount(lab.ravel(), minlength=n + 1)
        keep = sizes >= min_pixels
        keep[0] = False
        mask = keep[lab]
    return mask


@nb.njit(cache=True)
def chroma_excess(ra, ga, ba, na, rb, gb, bb, nb_, colour_tol, rgb_noise):
    """How far two colour sums (``na`` and ``nb_`` pixels) differ in chromaticity beyond the
    tolerance (``colour_tol`` widened by 3.5 sigma of the colour noise ``rgb_noise``):
    > 0 differs, <= 0 one colour, NaN when either is too dark (under 30 levels) to tell."""
    sa = (ra + ga + ba) / na
    sb = (rb + gb + bb) / nb_
    if sa < 30.0 or sb < 30.0:
        return math.nan
    d = max(abs(ra / (sa * na) - rb / (sb * nb_)), abs(ga / (sa * na) - gb / (sb * nb_)),
            abs(ba / (sa * na) - bb / (sb * nb_)))
    sig = rgb_noise * math.sqrt(1.0 / (na * sa * sa) + 1.0 / (nb_ * sb * sb))
    return d - (colour_tol + 3.5 * sig)


@nb.njit(cache=True)
def window_colour(rgb, mask, v0, v1, u0, u1):
    """Channel sums of the ``mask`` pixels in rows v0..v1-1, columns u0..u1-1 (the window
    clipped to the image), and their count."""
    height, width = mask.shape
    r = 0.0
    g = 0.0
    b = 0.0
    n = 0
    for y in range(max(v0, 0), min(v1, height)):
        for x in range(max(u0, 0), min(u1, width)):
            if mask[y, x]:
                r += rgb[y, x, 0]
                g += rgb[y, x, 1]
                b += rgb[y, x, 2]
                n += 1
    return r, g, b, n
