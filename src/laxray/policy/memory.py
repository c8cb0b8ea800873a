"""Background memory: per pixel, the depth an earlier frame saw behind what stands there now.

A push's prediction (:func:`~laxray.policy.actions.predict`) has to say what the pixels a
moved body vacates will show. The paper's answer is the empty shelf. Where an earlier frame of
the episode saw that pixel while the body now in front of it stood elsewhere, it saw what is
behind: that depth is a better guess, unless a push since then moved something through that
place. :class:`BackgroundMemory` keeps it, from the observations alone:

* after each frame, a pixel remembers the previous frame's depth where that was deeper than
  the new frame's (something came in front of a surface that was seen), else the depth it
  already remembered where that is still deeper than the new frame's (a remembered surface
  that is now seen, or seen through, is forgotten);
* before that, every remembered surface (and every point of the previous frame) whose floor
  position lies in what the push between the two frames swept (the pushed bodies' guessed
  footprints from where they stood to where they were planned to go, and the blade's lane,
  grown by ``margin``) is dropped: it may have been moved.

The same rule carries the memory through a predicted push (:func:`advance`, without the
sweep), so that a lookahead that moves a body onto a seen surface and back again gets that
surface back.
"""

from __future__ import annotations

import numpy as np

from ..observation import Observation
from .actions import Action, BodyView, _rays


def advance(memory: np.ndarray | None, before: np.ndarray, after: np.ndarray,
            tol: float = 0.01, labels: np.ndarray | None = None,
            before_labels: np.ndarray | None = None) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """The memory behind ``after``, given the one behind ``before``.

    ``before``'s depth where it is deeper than ``after``'s by more than ``tol`` (a seen
    surface something now stands in front of), else ``memory`` where it is deeper than
    ``after`` by more than ``tol``; NaN elsewhere. Where ``after`` has no reading the memory
    is kept as it was. With ``labels`` (the memory's segmentation labels) and
    ``before_labels`` (``before``'s), returns the new memory's labels too.
    """
    after = np.asarray(after, np.float32)
    before = np.asarray(before, np.float32)
    with np.errstate(invalid="ignore"):
        covered = before > after + tol
        out = np.where(covered, before, np.nan).astype(np.float32)
        keep = np.zeros(after.shape, bool)
        if memory is not None:
            keep = (~covered & (memory > after + tol)) | ~np.isfinite(after)
            out[keep] = memory[keep]
    if labels is None or before_labels is None:
        return out
    lab = np.where(covered, before_labels, 0).astype(np.int32)
    lab[keep] = labels[keep]
    return out, lab


def swept_boxes(action: Action, views: dict[int, BodyView], margin: float = 0.01,
                blade_thickness: float = 0.01) -> np.ndarray:
    """``(k, 4)`` floor rectangles ``(x0, x1, y0, y1)`` a push sweeps: each moved body's guessed
    footprint (its seen x range, from its nearest seen point back by its seen width) from where
    it stands to where it is planned to go, and the blade's lane, grown by ``margin``."""
    boxes = []
    for m, d in action.planned_moves:
        v = views.get(m)
        if v is None:
            continue
        lo, hi = (v.x_min, v.x_max + d) if d > 0 else (v.x_min + d, v.x_max)
        boxes.append((lo, hi, v.y_front, v.y_front + max(v.width, 0.02)))
    x, travel, t2 = action.start[0], action.sign * action.distance, blade_thickness / 2
    boxes.append((min(x, x + travel) - t2, max(x, x + travel) + t2, -np.inf, action.start[1]))
    b = np.array(boxes, dtype=float).reshape(-1, 4)
    return b + np.array([-margin, margin, -margin, margin])


def in_boxes(obs: Observation, depth: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``(h, w)`` bool: pixels whose point at ``depth`` stands inside one of the floor
    rectangles ``boxes`` (``(x0, x1, y0, y1)``); False where ``depth`` is NaN."""
    out = np.zeros(depth.shape, bool)
    ok = np.isfinite(depth).ravel()
    if not ok.any() or not len(boxes):
        return out
    pts = obs.camera.position + depth.ravel()[ok, None].astype(float) * _rays(obs)[ok]
    x, y = pts[:, 0], pts[:, 1]
    hit = np.zeros(len(pts), bool)
    for x0, x1, y0, y1 in boxes:
        hit |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    out.ravel()[np.flatnonzero(ok)[hit]] = True
    return out


class BackgroundMemory:
    """The episode's background memory (see the module's docstring).

    Parameters
    ----------
    tol : float
        Metres by which a surface must lie behind the front one to be remembered (or kept).
    margin : float
        Metres by which a push's swept rectangles are grown before they drop what is remembered
        inside them.
    """

    def __init__(self, tol: float = 0.01, margin: float = 0.01) -> None:
        self.tol = float(tol)
        self.margin = float(margin)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.depth: np.ndarray | None = None  # remembered depth behind the last frame, NaN: none
        self.labels: np.ndarray | None = None  # the segmentation label it was seen with
        self._frame: Observation | None = None

    def observe(self, obs: Observation, moved: np.ndarray | None = None,
                pushed: tuple[int, ...] = ()) -> np.ndarray:
        """Take in a new frame; ``moved`` is the floor rectangles (:func:`swept_boxes`) the
        push since the last frame swept, ``pushed`` the labels it was planned to move. Returns
        the memory behind ``obs`` (NaN: none).

        Dropped before the frame is taken in: what lies in ``moved``; what was seen with a
        label in ``pushed`` or with the label of a body that vacated pixels between the two
        frames (``min_vacated`` of them or more: it moved, pushed along or not).
        """
        prev = self._frame
        if prev is not None and obs is prev:
            return self.depth
        if (prev is None or prev.depth.shape != obs.depth.shape
                or prev.camera.key != obs.camera.key or prev.segmentation is None
                or obs.segmentation is None):
            self.depth = np.full(obs.depth.shape, np.nan, np.float32)
            self.labels = np.zeros(obs.depth.shape, np.int32)
        else:
            before = np.array(prev.depth, np.float32)
            before_labels = prev.segmentation
            memory, labels = self.depth.copy(), self.labels
            gone = set(int(g) for g in pushed) | self.vacated(prev, obs)
            gone.discard(0)
            if gone:
                g = np.array(sorted(gone))
                before[np.isin(before_labels, g)] = np.nan
                memory[np.isin(labels, g)] = np.nan
            if moved is not None and len(moved):
                before[in_boxes(prev, before, moved)] = np.nan
                memory[in_boxes(prev, memory, moved)] = np.nan
            self.depth, self.labels = advance(memory, before, obs.depth, self.tol, labels,
                                              before_labels)
        self._frame = obs
        return self.depth

    def vacated(self, prev: Observation, obs: Observation, min_vacated: int = 20) -> set[int]:
        """Labels of the bodies that left ``min_vacated`` or more of their pixels in ``prev``
        (``obs`` sees deeper there by more than ``tol``): they moved."""
        with np.errstate(invalid="ignore"):
            left = (prev.segmentation > 0) & (obs.depth > prev.depth + self.tol)
        lab, n = np.unique(prev.segmentation[left], return_counts=True)
        return {int(v) for v, k in zip(lab, n, strict=True) if k >= min_vacated}
