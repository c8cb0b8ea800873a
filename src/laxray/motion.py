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


def blade_path(start: tuple[float, float], direction: str, distance: float, *,
               mid_height: float, standoff: float = DEFAULT_STANDOFF,
               home: np.ndarray | None = None) -> list[Waypoint]:
    """The blade's path for one push.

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

    Returns
    -------
    list of Waypoint
        ``pre-insertion``, ``insertion`` (the push's start), ``push`` (its end), ``retract``
        (back to the start), ``back-out`` (the pre-insertion point again), ``home``.
    """
    if direction not in ("left", "right"):
        raise ValueError(f"push direction must be 'left' or 'right', got {direction!r}")
    if not (np.isfinite(distance) and distance >= 0):
        raise ValueError(f"push distance must be a non-negative number, got {distance!r}")
    sign = -1.0 if direction == "left" else 1.0
    z = float(mid_height)
    x, y = float(start[0]), float(start[1])
    home_pt = np.array([0.0, -standoff, z]) if home is None else np.asarray(home, float)
    pre = np.array([x, min(float(home_pt[1]), -standoff), z])
    first = np.array([x, y, z])
    end = np.array([x + sign * distance, y, z])
    points = (pre, first, end, first, pre, home_pt)
    return [Waypoint(n, p) for n, p in zip(WAYPOINT_NAMES, points, strict=True)]


def push_of_path(path: list[Waypoint]) -> tuple[tuple[float, float], str, float]:
    """The push a path executes: ``(start, direction, distance)``.

    Raises
    ------
    ValueError
        When the path is not one :func:`blade_path` makes (a lane along +y to the start, then
        a move along x).
    """
    names = tuple(w.name for w in path)
    if names != WAYPOINT_NAMES:
        raise ValueError(f"a push path has the points {', '.join(WAYPOINT_NAMES)}; got "
                         f"{', '.join(names) or 'none'}")
    pre, first, end = (np.asarray(w.point, float) for w in path[:3])
    if abs(pre[0] - first[0]) > 1e-9 or pre[1] > first[1]:
        raise ValueError("the blade must enter along +y from in front of its start point")
    if abs(end[1] - first[1]) > 1e-9:
        raise ValueError("a push moves the blade along x only")
    dx = float(end[0] - first[0])
    return (float(first[0]), float(first[1])), ("left" if dx < 0 else "right"), abs(dx)
