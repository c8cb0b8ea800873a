"""What the learned models' training searches are run on, shared by their specs
(:class:`laxray.learn.risk.RiskSpec`, :class:`laxray.learn.pose.PoseSpec`): the checks of
their scenes, the list of them, and running a job per scene in order."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from ..bench.conditions import get_condition

R = TypeVar("R")

#: The learned models' default training scenes: root seeds none of the benchmark, design or
#: check runs use.
TRAINING_SEEDS = (100, 101, 102, 103, 104, 105)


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


def check_search_fields(spec: Any, names: Sequence[str]) -> None:
    """Raise a ValueError naming the field unless each of ``names`` of ``spec`` is at least 1
    and its ``success`` (the visible fraction that counts as revealed) lies in (0, 1]."""
    for name in names:
        if getattr(spec, name) < 1:
            raise ValueError(f"{name} must be at least 1, got {getattr(spec, name)}")
    if not 0.0 < spec.success <= 1.0:
        raise ValueError(f"success must be in (0, 1], got {spec.success}")


def scene_jobs(conditions: Sequence[str], seeds: Sequence[int], counts: Sequence[int],
               scenes: int) -> list[tuple[str, int, int, int]]:
    """``(condition, seed, count, index)`` of every scene of a spec."""
    return [(k, s, c, i) for k in conditions for s in seeds for c in counts
            for i in range(scenes)]


def each_scene(work: Callable[[tuple[tuple[str, int, int, int], Any]], R],
               jobs: list[tuple[str, int, int, int]], spec: Any,
               workers: int = 1) -> Iterator[tuple[tuple[str, int, int, int], R]]:
    """``(job, work((job, spec)))`` for every job, in their order: in this process, or on a
    pool of ``workers`` processes (``work`` then a module-level function)."""
    if workers <= 1:
        for job in jobs:
            yield job, work((job, spec))
        return
    with ProcessPoolExecutor(workers) as ex:
        yield from zip(jobs, ex.map(work, [(j, spec) for j in jobs], chunksize=2), strict=True)
