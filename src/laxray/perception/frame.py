"""What a robot makes of one RGB-D frame: segmentation from depth, the target from colour.

On a real robot (and in simulation with ``--noise``) nothing hands the policy a ground-truth
segmentation. :func:`robot_view` builds the Observation a policy sees from the frame alone, as
the paper's robot did (Section VI-D): depth-discontinuity segmentation
(:func:`~laxray.perception.segment.segment_depth`) and a colour threshold for the target
(:func:`~laxray.perception.segment.detect_target`).

The colour mask decides which pixels are the target: they get a label of their own, and so does
every depth region that lies mostly inside it (a target face the depth split off). That keeps
the policy from taking an occluder that touches a few target-coloured pixels for the target
(:func:`laxray.policy.actions.body_views` skips every label under the target mask).

This module is perception: it reads no :class:`~laxray.scene.Scene`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..camera import Camera
from ..observation import Observation
from ..render import background
from ..scene import Shelf
from .fill import fill_missing
from .segment import DEFAULT_TARGET_HUE, detect_target, segment_depth

__all__ = ["TargetColour", "drop_specks", "frame_observation", "robot_view", "target_labels"]


@dataclass(frozen=True)
class TargetColour:
    """HSV thresholds of the target (:func:`~laxray.perception.segment.detect_target`).

    Parameters
    ----------
    hue : tuple of float, default (95, 160)
        Hue range in degrees (green); ``lo > hi`` wraps through 0.
    min_saturation, min_value : float, default 0.4 and 0.08
        In [0, 1].
    min_pixels : int, default 10
        Smallest connected component kept.
    """

    hue: tuple[float, float] = DEFAULT_TARGET_HUE
    min_saturation: float = 0.4
    min_value: float = 0.08
    min_pixels: int = 10

    def detect(self, rgb: np.ndarray) -> np.ndarray:
        """The target's visible mask in ``rgb``."""
        return detect_target(rgb, self.hue, self.min_saturation, self.min_value,
                             self.min_pixels)


def target_labels(segmentation: np.ndarray, target_mask: np.ndarray,
                  majority: float = 0.5) -> np.ndarray:
    """The segmentation with the target as one label of its own (the largest label + 1).

    Pixels of ``target_mask`` and every region with more than ``majority`` of its pixels in it
    get the new label; the target mask itself is not changed.

    Parameters
    ----------
    segmentation : numpy.ndarray
        ``(h, w)`` int labels, 0 = shelf.
    target_mask : numpy.ndarray
        ``(h, w)`` bool.
    majority : float, default 0.5
        Share of a region's pixels inside the mask that makes it the target's.

    Returns
    -------
    numpy.ndarray
        ``(h, w)`` int32.
    """
    seg = np.asarray(segmentation).astype(np.int32, copy=True)
    mask = np.asarray(target_mask, dtype=bool)
    if seg.shape != mask.shape:
        raise ValueError(f"segmentation {seg.shape} and target mask {mask.shape} differ")
    if not mask.any():
        return seg
    label = int(seg.max(initial=0)) + 1
    n = label
    inside = np.bincount(seg[mask].ravel(), minlength=n)
    total = np.bincount(seg.ravel(), minlength=n)
    share = inside / np.maximum(total, 1)
    share[0] = 0.0
    seg[(share > majority)[seg] | mask] = label
    return seg


def drop_specks(segmentation: np.ndarray, depth: np.ndarray, min_pixels: int = 15,
                ) -> np.ndarray:
    """The segmentation with regions of fewer than ``min_pixels`` real readings set to 0.

    :func:`~laxray.perception.segment.segment_depth` counts the hole pixels it fills towards a
    region's size; a few edge readings left between a projector shadow and edge dropouts can
    so form a region of mostly holes, which a policy would take for a body in its way.
    """
    seg = np.asarray(segmentation).astype(np.int32, copy=True)
    real = np.isfinite(np.asarray(depth))
    n = int(seg.max(initial=0)) + 1
    counts = np.bincount(seg[real].ravel(), minlength=n)
    small = counts < min_pixels
    small[0] = False
    seg[small[seg]] = 0
    return seg


def frame_observation(depth: np.ndarray, rgb: np.ndarray, camera: Camera, shelf: Shelf,
                      target_size: tuple[float, float, float], *, noise: float = 0.0,
                      colour: TargetColour | None = None, fill: bool = True) -> Observation:
    """The Observation a policy sees, from a depth and a colour image.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(h, w)`` metres along the optical axis, NaN where no reading.
    rgb : numpy.ndarray
        ``(h, w, 3)`` uint8, registered to the depth image.
    camera : Camera
        Intrinsics and pose in the shelf frame; must match the image size.
    shelf : Shelf
        Interior size.
    target_size : tuple of float
        ``(sx, sy, height)`` of the target, metres.
    noise : float, default 0.0
        Depth noise at 1 m (metres, growing as depth squared) for the segmentation's
        tolerances (:attr:`laxray.robot.sensor.SensorNoise.effective_sigma`).
    colour : TargetColour, optional
        Target colour thresholds (default green).
    fill : bool, default True
        Fill missing readings from the neighbour whose colour they continue
        (:func:`~laxray.perception.fill.fill_missing`: a projector shadow takes the farther
        surface's depth, a body's dropped edge pixels the body's, the bare shelf's its own
        depth there, known from the camera and the shelf) before segmenting; the
        Observation's depth is then the filled one. A frame without missing readings is
        unchanged.

    Returns
    -------
    Observation
        Depth as float32 (NaN kept where not filled), the segmentation without specks
        (:func:`drop_specks`, counting real readings only) and with the target as its own
        label (:func:`target_labels`), the colour mask as ``target_mask``, no amodal mask.

    Raises
    ------
    ValueError
        If an image does not match the camera or the depth has no valid reading.
    """
    d = np.asarray(depth)
    c = np.asarray(rgb)
    if c.shape != (camera.height, camera.width, 3) or c.dtype != np.uint8:
        raise ValueError(f"colour image is {c.dtype} {c.shape}, expected uint8 "
                         f"{(camera.height, camera.width, 3)} for the camera")
    real = d
    if fill and d.ndim == 2 and d.shape == c.shape[:2]:
        filled, done = fill_missing(d, c, shelf_depth=background(camera, shelf)[0])
        if done.any():
            d = filled
    seg = drop_specks(segment_depth(d, camera, shelf, noise=noise, rgb=c), real)  # checks depth
    mask = (colour or TargetColour()).detect(c)
    return Observation(depth=d.astype(np.float32), rgb=c, segmentation=target_labels(seg, mask),
                       target_mask=mask, camera=camera, shelf=shelf,
                       target_size=tuple(float(v) for v in target_size))  # type: ignore[arg-type]


def robot_view(obs: Observation, noise: float = 0.0,
               colour: TargetColour | None = None, fill: bool = True) -> Observation:
    """``obs`` with its segmentation and target mask recomputed from its own depth and colour.

    For a rendered (and possibly :class:`~laxray.robot.sensor.SensorNoise`-corrupted) observation:
    drops the renderer's ground truth (segmentation, target mask, amodal mask) and puts what a
    robot would compute in its place (:func:`frame_observation`).
    """
    out = frame_observation(obs.depth, obs.rgb, obs.camera, obs.shelf, obs.target_size,
                            noise=noise, colour=colour, fill=fill)
    return replace(out, amodal_mask=None)
