"""What a robot has: the Observation handed to perception and policies.

The ground-truth amodal mask of the target is produced by the renderer for scoring and for
training labels, but it is not something a robot sees. :meth:`Observation.without_truth` drops it;
the search loop hands policies only that copy, and perception refuses an observation that still
carries it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .camera import Camera
from .scene import Shelf


@dataclass(frozen=True, eq=False)
class Observation:
    """One camera frame of the shelf.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(h, w)`` float32, metres along the optical axis (REP 118); NaN where no reading.
    rgb : numpy.ndarray
        ``(h, w, 3)`` uint8.
    segmentation : numpy.ndarray or None
        ``(h, w)`` int32 body ids, 0 for the shelf (ground truth in simulation, or from
        depth-discontinuity segmentation on real data).
    target_mask : numpy.ndarray
        ``(h, w)`` bool, the target's visible (modal) pixels.
    camera : Camera
        Intrinsics and pose.
    shelf : Shelf
        Interior size of the shelf.
    target_size : tuple of float
        Known target dimensions ``(sx, sy, height)`` in metres (footprint side lengths before
        yaw, and height).
    amodal_mask : numpy.ndarray or None
        Ground truth: every pixel the target would cover with nothing in front. ``None`` in
        what a policy receives.
    """

    depth: np.ndarray
    rgb: np.ndarray
    segmentation: np.ndarray | None
    target_mask: np.ndarray
    camera: Camera
    shelf: Shelf
    target_size: tuple[float, float, float]
    amodal_mask: np.ndarray | None = field(default=None, repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Image ``(height, width)``."""
        return self.depth.shape  # type: ignore[return-value]

    @property
    def target_visible(self) -> bool:
        """Whether any target pixel is seen."""
        return bool(self.target_mask.any())

    def without_truth(self) -> Observation:
        """The observation as a robot would have it (no amodal mask)."""
        if self.amodal_mask is None:
            return self
        return replace(self, amodal_mask=None)
