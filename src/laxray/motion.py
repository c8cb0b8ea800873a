"""The blade's motion for one push: the waypoints a robot (or a physical world) follows.

A push as the policies choose it is a start point, a direction and a distance. A robot (and the
MuJoCo world) executes it as a path of the blade's tip through the shelf frame, the paper's
Fig. 7 (Section VI-D): from home to a pre-insertion point in front of the shelf, in along the
lane to the push's start, the push, back along the push, out along the lane, and home. Points
are the blade's tip (its edge inside the shelf) at the blade's mid-height, shelf frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Default distance of home and pre-insertion in front of the shelf's open face, metres.
DEFAULT_STANDOFF = 0.10
#: The names of a push path's points, in order.
WAYPOINT_NAMES = ("pre-insertion", "insertion", "push", "retract", "back-out", "home")


@dataclass(frozen=True)
class Waypoint:
    """One point of a blade path.

    Attributes
    ----------
    name : str
        One of :data:`WAYPOINT_NAMES`.
    point : numpy.ndarray
        ``(3,)`` blade tip at mid-height, shelf frame, metres.
    """

    name: str
    point: np.ndarray


@dataclass(frozen=True)
class BladePath:
    """One push as the blade's motion.

    Attributes
    ----------
    start : tuple of float
        Blade tip start ``(x, y)`` in the shelf frame (the ``insertion`` point).
    direction : str
        ``"left"`` (-x) or ``"right"`` (+x).
    distance : float
        Blade travel along the push, metres (exactly as the policy planned it).
    mid_height : float
        Height of the path (the blade's mid-height above the floor).
    standoff : float
        How far in front of the open face (``y = -standoff``) the blade turns into its lane.
    home : tuple of float or None
        Home position in the shelf frame (default ``(0, -standoff, mid_height)``).
    """

    start: tuple[float, float]
    direction: str
    distance: float
    mid_height: float
    standoff: float = DEFAULT_STANDOFF
    home: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.direction not in ("left", "right"):
            raise ValueError(f"push direction must be 'left' or 'right', got "
                             f"{self.direction!r}")
        if not (np.isfinite(self.distance) and self.distance >= 0):
            raise ValueError(f"push distance must be a non-negative number, got "
                             f"{self.distance!r}")

    @property
    def sign(self) -> float:
        """-1 for left, +1 for right."""
        return -1.0 if self.direction == "left" else 1.0

    @property
    def waypoints(self) -> list[Waypoint]:
        """``pre-insertion``, ``insertion`` (the push's start), ``push`` (its end), ``retract``
        (back to the start), ``back-out`` (the pre-insertion point again), ``home``."""
        z = float(self.mid_height)
        x, y = float(self.start[0]), float(self.start[1])
        home = np.array([0.0, -self.standoff, z]) if self.home is None else \
            np.asarray(self.home, float)
        pre = np.array([x, min(float(home[1]), -self.standoff), z])
        first = np.array([x, y, z])
        end = np.array([x + self.sign * self.distance, y, z])
        points = (pre, first, end, first, pre, home)
        return [Waypoint(n, p) for n, p in zip(WAYPOINT_NAMES, points, strict=True)]


def blade_path(start: tuple[float, float], direction: str, distance: float, *,
               mid_height: float, standoff: float = DEFAULT_STANDOFF,
               home: np.ndarray | None = None) -> BladePath:
    """The blade's path for one push (:class:`BladePath`; its ``waypoints`` are the points).

    Parameters
    ----------
    start : tuple of float
        Blade tip start ``(x, y)`` in the shelf frame.
    direction : {"left", "right"}
        Push direction (-x or +x).
    distance : float
        Blade travel along the push, metres (>= 0).
    mid_height : float
        Height of the path (the blade's mid-height above the floor).
    standoff : float
        How far in front of the open face (``y = -standoff``) the blade turns into its lane.
    home : numpy.ndarray, optional
        Home position in the shelf frame (default ``(0, -standoff, mid_height)``).
    """
    return BladePath((float(start[0]), float(start[1])), direction, float(distance),
                     float(mid_height), float(standoff),
                     None if home is None else tuple(float(v) for v in home))
