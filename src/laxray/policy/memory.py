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
            tol: float = 0.01) -> np.ndarray:
    """The memory behind ``after``, given the one behind ``before``.

    ``before``'s depth where it is deeper than ``after``'s by more than ``tol`` (a seen
    surface something now stands in front of), else ``memory`` where it is deeper than
    ``after`` by more than ``tol``; NaN elsewhere. Where ``after`` has no reading the memory
    is kept as it was.
    """
    after = np.asarray(after, np.float32)
    before = np.asarray(before, np.float32)
    with np.errstate(invalid="ignore"):
        covered = before > after + tol
        out = np.where(covered, before, np.nan).astype(np.float32)
        if memory is not None:
            behind = ~covered & (memory > after + tol)
            out[behind] = memory[behind]
            unread = ~np.isfinite(after)
            out[unread] = memory[unread]
    return out


def swept_boxes(action: Action, views: dict[int, BodyView], margin: float = 0.01,
                blade_thickness: float = 0.01) -> np.ndarray:
    """``(k, 4)`` floor rectangles ``(x0, x1, y0, y1)`` a push sweeps: each moved body's guessed
    footprint (its seen x range, from its nearest seen point back by its seen width) from where
    it stands to where it is planned to go, and the blade's lane, grown by ``margin``."""
    members = [action.label, *action.group]
    each = ([action.sign * abs(v) for v in action.shifts] if action.shifts
            else [action.body_shift] * len(members))
    boxes = []
    for m, d in zip(members, each, strict=True):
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
        self._frame: Observation | None = None

    def observe(self, obs: Observation, moved: np.ndarray | None = None) -> np.ndarray:
        """Take in a new frame; ``moved`` is the floor rectangles (:func:`swept_boxes`) the
        push since the last frame swept. Returns the memory behind ``obs`` (NaN: none)."""
        prev = self._frame
        if prev is not None and obs is prev:
            return self.depth
        if (prev is None or prev.depth.shape != obs.depth.shape
                or prev.camera.key != obs.camera.key):
            self.depth = np.full(obs.depth.shape, np.nan, np.float32)
        else:
            before = np.array(prev.depth, np.float32)
            memory = self.depth
            if moved is not None and len(moved):
                before[in_boxes(prev, before, moved)] = np.nan
                memory = memory.copy()
                memory[in_boxes(prev, memory, moved)] = np.nan
            self.depth = advance(memory, before, obs.depth, self.tol)
        self._frame = obs
        return self.depth
