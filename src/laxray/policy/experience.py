"""Experience: what a push already made from the same layout showed.

REVEAL predicts a push's frame by moving the pushed bodies' pixels and showing the empty shelf
where they stood. Where something stands behind, the prediction is wrong, and it is wrong the
same way every time the search comes back to that layout: the search can shuttle a body left
and right, each time expecting the poses behind it to be revealed, until its push budget is
spent (docs/robustness.md, "Shuttles"). The robot has seen what that push shows: the frame
that followed it. :class:`Experience` keeps, for every push made, the frame it was made from
and the frame that followed; when the current frame shows the same layout (the same depth,
pixel for pixel, within a tolerance) and a candidate push is the one made then, that push is
predicted by the frame that followed it, not by the empty-shelf guess. Everything here comes
from the observations: nothing reads the scene.
"""

from __future__ import annotations

import numpy as np

from ..observation import Observation
from .actions import Action


def same_layout(a: np.ndarray, b: np.ndarray, tol: float = 0.01,
                share: float = 0.005) -> bool:
    """Whether two depth images show the same layout: at most ``share`` of the pixels read in
    both differ by more than ``tol`` metres (and at least half the pixels are read in both)."""
    if a.shape != b.shape:
        return False
    both = np.isfinite(a) & np.isfinite(b)
    if both.sum() < 0.5 * a.size:
        return False
    return float((np.abs(a[both] - b[both]) > tol).mean()) <= share


def same_push(a: Action, b: Action, tol: float = 0.005) -> bool:
    """Whether two pushes are the same: direction, blade start and travel within ``tol``
    metres (labels may differ between frames)."""
    return (a.direction == b.direction and abs(a.distance - b.distance) <= tol
            and abs(a.start[0] - b.start[0]) <= tol and abs(a.start[1] - b.start[1]) <= tol)


class Experience:
    """The pushes of an episode, each with the frame it was made from and the one after it.

    Parameters
    ----------
    tol, share : float
        What :func:`same_layout` takes for the same layout.
    """

    def __init__(self, tol: float = 0.01, share: float = 0.005) -> None:
        self.tol = float(tol)
        self.share = float(share)
        self.reset()

    def reset(self) -> None:
        """Forget the episode."""
        self._made: list[tuple[np.ndarray, Action, Observation]] = []
        self._frame: np.ndarray | None = None  # depth of the frame observed last
        self._pending: tuple[np.ndarray, Action] | None = None

    def __len__(self) -> int:
        return len(self._made)

    def observe(self, obs: Observation) -> None:
        """A new frame: the outcome of the push noted last (if any), and the frame the next
        push is made from."""
        if self._pending is not None:
            depth, action = self._pending
            self._made.append((depth, action, obs))
            self._pending = None
        self._frame = np.asarray(obs.depth, np.float32)

    def made(self, action: Action) -> None:
        """The push ``action`` is made from the frame observed last (nothing without one)."""
        if self._frame is not None:
            self._pending = (self._frame, action)

    def outcome(self, obs: Observation, action: Action) -> Observation | None:
        """The frame that followed ``action`` when it was made from the layout ``obs`` shows
        (the latest such), or None when it was not."""
        depth = np.asarray(obs.depth, np.float32)
        for before, done, after in reversed(self._made):
            if same_push(action, done) and same_layout(depth, before, self.tol, self.share):
                return after
        return None
