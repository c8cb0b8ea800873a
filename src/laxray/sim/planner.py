"""Breadth-first search over FOSS pushes from a scene known in full.

The oracle plans with it from the true scene (:mod:`laxray.oracle`); a policy may plan with it
from a scene it imagined from the observation (:mod:`laxray.policy.foresight`): FOSS is the
planner's model as well as a world. Every occluder is pushed left or right, as far as it goes
(until a wall, the target or a chain against a wall stops it) or by ``short`` metres, with the
blade placed by the simulator; the first sequence that makes the target at least ``success``
visible is a shortest one among these pushes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene import Body, Scene
from ..target_view import TargetView
from .physics import Blade, default_start, direction_vector, push_from


@dataclass(frozen=True)
class OraclePush:
    """One push of a plan."""

    body: int
    direction: str
    distance: float


def _direction(name: str) -> tuple[str, np.ndarray, tuple[float, float]]:
    v = direction_vector(name)
    return name, v, (float(v[0]), float(v[1]))


#: Each push direction with its unit vector, as an array and as the pair push_from takes.
_DIRECTIONS = (_direction("left"), _direction("right"))


def _key(scene: Scene) -> tuple:
    return tuple(_place(b) for b in scene.bodies)


def _place(body: Body) -> tuple[float, float]:
    x, y = body.position
    return round(x, 3), round(y, 3)


def _moved_key(key: tuple, index: dict[int, int], new: Scene, moved: tuple[int, ...]) -> tuple:
    """:func:`_key` of ``new``, a push's result from a scene of key ``key`` and body index
    ``index`` (the same bodies in the same order; only ``moved`` moved)."""
    out = list(key)
    for m in moved:
        i = index[m]
        out[i] = _place(new.bodies[i])
    return tuple(out)


def plan(scene: Scene, success: float = 0.9, max_depth: int = 4, budget: int = 20000,
         short: float = 0.1, blade: Blade | None = None) -> list[OraclePush] | None:
    """The shortest push sequence found that reveals the target, or None.

    Parameters
    ----------
    scene : Scene
        The true scene.
    success : float
        Visible fraction to reach.
    max_depth : int
        Longest sequence searched.
    budget : int
        Pushes simulated at most.
    short : float
        The shorter of the two push distances tried.
    blade : Blade, optional
    """
    blade = blade or Blade()
    view = TargetView(scene)  # the target's rays, cast once: a push moves a few bodies
    if view.fraction(scene) >= success:
        return []
    # each state: the scene, the pushes to it, its layout key, the bodies moved since `scene`
    frontier: list[tuple[Scene, list[OraclePush], tuple, frozenset[int]]] = [
        (scene, [], _key(scene), frozenset())]
    seen = {frontier[0][2]}
    spent = 0
    for _ in range(max_depth):
        nxt = []
        for state, path, key, changed in frontier:
            for body in state.occluders:
                for direction, dvec, unit in _DIRECTIONS:
                    # the blade's start does not depend on the distance
                    start = default_start(state, body.id, dvec, blade)
                    far = None
                    for dist in (1.0, short):
                        if spent >= budget:
                            return None
                        spent += 1
                        if far is not None and (far.refused or not far.moved
                                                or far.distance <= dist):
                            # the shorter push would do what the longer one did: refused, or
                            # the same events up to where that one stopped (its layout seen)
                            continue
                        # (after a longer push that was not refused, the blade goes in)
                        new, r = push_from(state, unit, dist, blade, start,
                                           placed=far is not None)
                        far = r
                        if r.refused or not r.moved:
                            continue
                        k = _moved_key(key, state._index, new, r.moved)
                        if k in seen:
                            continue
                        seen.add(k)
                        step = path + [OraclePush(body.id, direction, dist)]
                        now = changed.union(state._index[m] for m in r.moved)
                        if view.fraction(new, now) >= success:
                            return step
                        nxt.append((new, step, k, now))
        frontier = nxt
        if not frontier:
            return None
    return None


