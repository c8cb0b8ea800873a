"""What the learned models' training searches are run on: checks shared by their specs
(:class:`laxray.learn.risk.RiskSpec`, :class:`laxray.learn.pose.PoseSpec`)."""

from __future__ import annotations

from collections.abc import Sequence

from ..bench.conditions import get_condition


def check_scenes(seeds: Sequence[int], counts: Sequence[int], conditions: Sequence[str],
                 noise: bool) -> None:
    """Raise a ValueError that names the problem unless the scenes can be searched.

    Parameters
    ----------
    seeds, counts : sequence of int
        Root seeds and occluder counts (each 1 to 30); neither empty.
    conditions : sequence of str
        Named conditions, none repeated, none with another world than FOSS (an unknown name
        is refused naming the known ones).
    noise : bool
        Whether a condition with a sensor model may be named.
    """
    if not seeds or not counts:
        raise ValueError("need at least one seed and one occluder count")
    if not conditions:
        raise ValueError("need at least one condition")
    for name in conditions:
        cond = get_condition(name)  # ValueError naming the known ones
        if not noise and (cond.noise or cond.world):
            raise ValueError(f"condition {cond.name!r} changes the sensor or the world, "
                             "not the scenes: train on noiseless FOSS conditions")
        if cond.world:
            raise ValueError(f"condition {cond.name!r} changes the world: the frames are "
                             "FOSS's, train on FOSS conditions")
    if len(set(map(str.lower, conditions))) != len(conditions):
        raise ValueError(f"conditions repeat: {list(conditions)}")
    for c in counts:
        if not 1 <= c <= 30:
            raise ValueError(f"occluder counts must be 1 to 30, got {c}")
