"""ORACLE: a reference planner that sees the true scene. Not a policy; an upper bound.

Breadth-first search over push sequences in FOSS itself: from the true scene, every occluder
pushed left or right, as far as it goes (until a wall, the target or a chain against a wall
stops it) or by ``short`` metres, with the blade placed by the simulator. The first sequence
that makes the target at least ``success`` visible is a shortest one among these pushes. The
search stops at ``max_depth`` pushes or after ``budget`` simulated pushes; the episode then
counts as not found. Within those limits no policy restricted to the same pushes can need
fewer; a policy with other pushes (other distances or start points) could, rarely, do better.
"""

from __future__ import annotations

import time

from .motion import blade_path
from .render import visible_fraction
from .scene import Scene
from .search import Episode, StepRecord, physics_record
from .sim.physics import Blade, push
from .sim.planner import OraclePush, plan
from .sim.world import World, make_world

ORACLE_NAME = "oracle"

__all__ = ["ORACLE_NAME", "OraclePush", "oracle_search", "plan"]


def oracle_search(scene: Scene, max_steps: int = 10, success: float = 0.9,
                  max_depth: int = 4, budget: int = 20000,
                  blade: Blade | None = None, world: str | World = "foss",
                  world_seed: int = 0) -> Episode:
    """Run the oracle as an episode record (policy name ``"oracle"``).

    In FOSS the plan found from the true scene is executed as it is (the planning time is the
    first step's decision time). In another world (``"mujoco"``) the oracle plans in FOSS from
    the world's true state, executes the plan's first push there as the blade's path FOSS
    predicts for it, and plans again from what the world then holds, until the target is
    revealed, no plan is found or ``max_steps`` pushes are spent.
    """
    blade = blade or Blade()
    if not (isinstance(world, str) and world.lower() == "foss"):
        w = world if isinstance(world, World) else make_world(world, blade=blade)
        try:
            return _oracle_in_world(scene, w, max_steps, success, max_depth, budget, blade,
                                    world_seed)
        finally:
            if w is not world:
                w.close()  # a world this made (a world object given stays the caller's)
    t0 = time.perf_counter()
    steps = plan(scene, success, min(max_depth, max_steps), budget, blade=blade)
    dt = time.perf_counter() - t0
    vf0 = visible_fraction(scene)
    ep = Episode(False, 0, [], [], "budget", vf0, float("nan"), ORACLE_NAME, "ground truth")
    if steps is None:
        ep.end = "not-found"
        ep.meta["planning_time"] = dt
        return ep
    s = scene
    for i, p in enumerate(steps):
        s, r = push(s, p.body, p.direction, p.distance, blade=blade)
        vf = visible_fraction(s)
        act = {"body": p.body, "direction": p.direction, "distance": p.distance,
               "start": list(r.start)}
        ep.actions.append(act)
        ep.records.append(StepRecord(act, r.distance, list(r.moved), r.stopped_by, vf,
                                     float("nan"), dt if i == 0 else 0.0))
        ep.steps += 1
    ep.success = visible_fraction(s) >= success
    ep.end = "revealed" if ep.success else "budget"
    ep.meta["planning_time"] = dt
    return ep


def _oracle_in_world(scene: Scene, w: World, max_steps: int, success: float, max_depth: int,
                     budget: int, blade: Blade, world_seed: int) -> Episode:
    w.reset(scene, seed=world_seed)
    truth = w.truth()
    ep = Episode(False, 0, [], [], "budget", truth.visible_fraction, float("nan"), ORACLE_NAME,
                 "ground truth", meta={"world": w.describe(), "planning_time": 0.0})
    mid_height = blade.z + 0.5 * blade.height
    while truth.visible_fraction < success and ep.steps < max_steps:
        t0 = time.perf_counter()
        steps = plan(truth.scene, success, min(max_depth, max_steps - ep.steps), budget,
                     blade=blade)
        dt = time.perf_counter() - t0
        ep.meta["planning_time"] += dt
        if not steps:
            ep.end = "not-found"
            break
        p = steps[0]
        # the blade's start and travel as FOSS predicts them for this push
        _, r = push(truth.scene, p.body, p.direction, p.distance, blade=blade)
        out = w.execute(blade_path(r.start, p.direction, r.distance, mid_height=mid_height))
        truth = w.truth()
        act = {"body": p.body, "direction": p.direction, "distance": p.distance,
               "start": list(r.start)}
        ep.actions.append(act)
        ep.records.append(StepRecord(act, out.distance, list(out.moved), out.stopped_by,
                                     truth.visible_fraction, float("nan"), dt,
                                     physics_record(out)))
        ep.steps += 1
    ep.success = truth.visible_fraction >= success
    if ep.success:
        ep.end = "revealed"
    return ep
