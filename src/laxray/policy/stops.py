"""Bodies that a push left short of its plan: stopped by something the camera does not see.

A push whose body moves clearly less than planned was stopped by something unseen: the hidden
target, a hidden body, or a wall met sooner than the seen extents said (in FOSS these are the
only things that stop a push; in a physical world, mostly). Whatever it was does not move of
itself, so while a stopped body stays where it stopped, any later push that moves it further
the same way (the same body pushed from another place or with another blade depth, or a body
behind it pushing it along) is stopped again and spends a push of the budget on nothing.
:class:`StopMemory` keeps where each such body stopped and tells which pushes would move one
of them further that way. It reads what the camera sees of the bodies before and after a push,
nothing else.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .actions import Action, BodyView

#: How near (m) a body's seen centre and nearest depth must be to where a body stopped for it
#: to be taken as that body, still standing there.
NEAR_X = 0.012
NEAR_Y = 0.015
#: How deep (a multiple of its seen width) a stopped body is taken to reach back.
DEPTH_FACTOR = 1.3


class StopMemory:
    """Where bodies were stopped short of a push's plan, per direction.

    Parameters
    ----------
    short : float
        A body that moved at least this much (m) less than planned, and at least a tenth of
        the plan less, was stopped.
    shallower : float
        How much shallower (m) than a stopped push's blade a push of the same body must go in
        to be offered again that way.
    moved : float
        How far (m) a body must be seen to have moved to be kept: a push that moved nothing
        may never have met the body (its blade could not go in), and a body of a planned chain
        that did not move was not reached.
    """

    def __init__(self, short: float = 0.01, shallower: float = 0.01,
                 moved: float = 0.003) -> None:
        self.short = float(short)
        self.moved = float(moved)
        self.shallower = float(shallower)
        #: (direction, seen centre x, y_front, blade depth or None) per stopped body; the
        #: blade depth (the tip's y) where the body was the one the blade pushed
        self.stops: list[tuple[str, float, float, float | None]] = []
        #: (direction, x, nearest depth, farthest depth, seen centre x and nearest depth of
        #: the stopped body) per place where whatever stopped a push may stand: beside each
        #: stopped body's leading side (back to its front plus :data:`DEPTH_FACTOR` times its
        #: seen width), and beside the blade's plate, at the pushed body's trailing side,
        #: from the open front to the blade's tip (:func:`touching_poses`)
        self.leads: list[tuple[str, float, float, float, float, float]] = []
        #: Pushes made since the last stop was learned (or since the episode began).
        self.since = 0
        self._movers: tuple[Action, list[tuple[int, float, float, float]]] | None = None

    def before(self, action: Action, views: list[BodyView]) -> None:
        """Note where the bodies ``action`` is planned to move stand before it is made."""
        by = {v.label: v for v in views}
        movers = [(m, abs(d), _centre(by[m]), by[m].y_front)
                  for m, d in action.planned_moves if m in by]
        self._movers = (action, movers)
        self.since += 1

    def after(self, views: list[BodyView]) -> None:
        """Learn from the frame after the push noted by :meth:`before`: when the pushed body
        moved, but clearly short of its plan, it and every other planned body seen to have
        moved are kept as stopped."""
        if self._movers is None:
            return
        action, movers = self._movers
        self._movers = None
        if not movers:
            return
        direction, sign = action.direction, action.sign
        found = [_follow(views, m, d, cx, yf, sign) for m, d, cx, yf in movers]
        moved = [None if v is None else sign * (_centre(v) - cx)
                 for v, (_, _, cx, _) in zip(found, movers, strict=True)]
        if moved[0] is None or moved[0] < self.moved or not self._short(moved[0], movers[0][1]):
            return  # it went (about) as planned, or it did not move at all (the blade may not
            # have gone in): nothing is known to stand in its way
        for k, v in enumerate(found):
            if v is not None and moved[k] >= self.moved:
                blade = float(action.start[1]) if k == 0 and movers[0][0] == action.label else None
                self.stops.append((direction, _centre(v), v.y_front, blade))
                self.since = 0
                right = direction == "right"
                where = (_centre(v), v.y_front)
                self.leads.append((direction, v.x_max if right else v.x_min, v.y_front,
                                   v.y_front + DEPTH_FACTOR * max(v.width, 0.02), *where))
                if blade is not None:  # the plate, against the body's trailing side
                    self.leads.append((direction, v.x_min if right else v.x_max, 0.0,
                                       blade, *where))

    def blocks(self, action: Action, views: list[BodyView]) -> bool:
        """Whether ``action`` would move a body that was stopped going its way, and still
        stands where it stopped; a body the blade pushed is still offered with its blade
        going in shallower than the one that was stopped (by more than ``shallower``), which
        may have been what ran into something."""
        if not self.stops:
            return False
        by = {v.label: v for v in views}
        for m, d in action.planned_moves:
            if abs(d) <= 0 or m not in by:
                continue
            for sd, sx, sy, blade in self.stops:
                if sd != action.direction or not _stands_at(by[m], sx, sy):
                    continue
                if (m == action.label and blade is not None
                        and action.start[1] < blade - self.shallower):
                    continue
                return True
        return False

    def state(self) -> dict[str, Any]:
        """JSON-friendly form (what :meth:`restore` takes)."""
        movers = None if self._movers is None else [
            self._movers[0].to_dict(), [[int(m), float(d), float(x), float(y)]
                                        for m, d, x, y in self._movers[1]]]
        return {"stops": [[d, float(x), float(y), b] for d, x, y, b in self.stops],
                "leads": [[d, *(float(v) for v in rest)] for d, *rest in self.leads],
                "since": int(self.since),
                "movers": movers}

    def restore(self, meta: dict[str, Any]) -> None:
        """Take up the state :meth:`state` wrote (missing keys: nothing kept)."""
        self.stops = [(str(d), float(x), float(y), None if b is None else float(b))
                      for d, x, y, b in meta.get("stops", [])]
        self.leads = [(str(d), *(float(v) for v in rest)) for d, *rest in meta.get("leads", [])]
        self.since = int(meta.get("since", 0))
        movers = meta.get("movers")
        self._movers = None if movers is None else (
            Action.from_dict(movers[0]),
            [(int(m), float(d), float(x), float(y)) for m, d, x, y in movers[1]])

    def _short(self, moved: float, planned: float) -> bool:
        return moved < planned - max(self.short, 0.1 * planned)


def _centre(v: BodyView) -> float:
    return 0.5 * (v.x_min + v.x_max)


def _stands_at(v: BodyView, cx: float, y_front: float) -> bool:
    """Whether ``v`` is taken as the body that stopped with its seen centre at ``cx`` and its
    nearest depth at ``y_front``, still standing there."""
    return abs(_centre(v) - cx) < NEAR_X and abs(v.y_front - y_front) < NEAR_Y


def _follow(views: list[BodyView], label: int, planned: float, cx: float, yf: float,
            sign: float) -> BodyView | None:
    """The body of ``views`` that the one seen at ``(cx, yf)`` has become after a push that
    was planned to move it ``planned`` (m) the ``sign`` way: at about the same depth, moved
    between a centimetre back and a centimetre past the plan; the same label first, then the
    nearest to where it started."""
    fits = [v for v in views if abs(v.y_front - yf) < 0.02
            and -0.01 <= sign * (_centre(v) - cx) <= planned + 0.01]
    same = [v for v in fits if v.label == label]
    pool = same or fits
    return min(pool, key=lambda v: abs(_centre(v) - cx)) if pool else None


def standing(leads: list[tuple[str, float, float, float, float, float]],
             views: list[BodyView]) -> list[tuple[str, float, float, float, float, float]]:
    """The places of ``leads`` whose stopped body is still seen where it stopped (a body of
    ``views`` with its seen centre and nearest depth within :data:`NEAR_X`, :data:`NEAR_Y`
    of the stop's)."""
    return [s for s in leads if any(_stands_at(v, s[4], s[5]) for v in views)]


def touching_poses(poses: np.ndarray, target_size: tuple[float, ...],
                   leads: list[tuple[str, float, float, float, float, float]],
                   step: tuple[float, float], slack: float = 0.015) -> np.ndarray:
    """Which target poses ``(n, 3)`` (``x, y, yaw``) would have stopped a push at one of the
    places of ``leads`` (:attr:`StopMemory.leads`): the target's side facing the place's
    ``x`` within half a grid ``step`` ``(dx, dy)`` of it (and up to ``slack`` beyond it,
    where a body's unseen back reaches further out), and its depth range meeting the
    place's."""
    hit = np.zeros(len(poses), bool)
    if not len(poses) or not leads:
        return hit
    sx, sy = float(target_size[0]), float(target_size[1])
    c, s = np.abs(np.cos(poses[:, 2])), np.abs(np.sin(poses[:, 2]))
    hx, hy = 0.5 * (c * sx + s * sy), 0.5 * (s * sx + c * sy)
    tx, ty = 0.5 * step[0] + 0.005, 0.5 * step[1]
    for direction, x, y_lo, y_hi, _, _ in leads:
        near = poses[:, 0] - hx - x if direction == "right" else x - (poses[:, 0] + hx)
        across = (near >= -tx) & (near <= tx + slack)
        band = (poses[:, 1] + hy + ty >= y_lo) & (poses[:, 1] - hy - ty <= y_hi)
        hit |= across & band
    return hit


def grid_step(poses: np.ndarray) -> tuple[float, float]:
    """The grid's steps ``(dx, dy)`` among the poses ``(n, 3)`` of the first pose's yaw."""
    same = np.abs(poses[:, 2] - poses[0, 2]) < 1e-9
    out = []
    for k in (0, 1):
        u = np.unique(np.round(poses[same, k], 6))
        out.append(float(np.min(np.diff(u))) if len(u) > 1 else 0.0)
    return out[0], out[1]
