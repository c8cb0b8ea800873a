"""Benchmark tasks and their execution: serial, a local process pool, or Ray.

A task is one (policy, occluder count, scene index) under a root seed; its scene comes from a
seed derived from those three numbers, so the same command gives the same scenes anywhere.
Results go to the :class:`~laxray.bench.store.ResultStore` as each episode finishes, from the
process that drives the run (workers never write), so a run can be stopped at any moment and
resumed by the same command.
"""

from __future__ import annotations

import contextlib
import functools
import os
import platform
import signal
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from types import ModuleType
from typing import Any

import numpy as np

from .store import ResultStore, episode_key

PAPER_POLICIES = ("uniform", "dar", "der-1", "der-2", "der-3")
#: What ``laxray benchmark`` runs by default: the paper's five, REVEAL, the best policy here
#: (``endgame-poses``, :data:`laxray.policy.base.DEFAULT_POLICY`), and the oracle.
DEFAULT_POLICIES = (*PAPER_POLICIES, "reveal", "endgame-poses", "oracle")
PAPER_COUNTS = (2, 4, 6, 8)
PAPER_SCENES = 200
QUICK_SCENES = 25
#: Sensor models by the name a Task records ("" = none).
NOISE_MODELS = ("", "primesense")


@dataclass(frozen=True)
class Task:
    """One episode to run."""

    policy: str
    perception: str
    fusion: str
    occluders: int
    index: int
    scene_seed: int
    root_seed: int
    max_steps: int = 10
    success_at: float = 0.9
    noise: str = ""  # sensor model: "" for none, "primesense" for laxray.robot.sensor.PRIMESENSE
    world: str = ""  # sim.world.world_spec: "" for FOSS, e.g. "mujoco:friction=0.3"
    condition: str = ""  # bench.conditions name: "" for the paper's, e.g. "held-out-shapes"

    @property
    def key(self) -> str:
        """The store key of this episode."""
        return episode_key(asdict(self))


def scene_seed(root: int, occluders: int, index: int) -> int:
    """The generator seed of scene ``index`` with ``occluders`` under ``root``."""
    ss = np.random.SeedSequence([int(root), int(occluders), int(index)])
    return int(ss.generate_state(1, np.uint32)[0])


def make_tasks(policies: Sequence[str], counts: Sequence[int], scenes: int, seed: int,
               perception: str = "exact", fusion: str = "min", max_steps: int = 10,
               success_at: float = 0.9, noise: str = "", world: str = "",
               condition: str = "") -> list[Task]:
    """Every (policy, count, index) task, scene index first so partial runs stay balanced.

    ``noise``: ``""`` (none) or ``"primesense"`` (:data:`laxray.robot.sensor.PRIMESENSE`); the
    oracle sees the true scene and runs without. ``world``: a
    :func:`laxray.sim.world.world_spec` (``""``: FOSS), where every policy's pushes, the
    oracle's too, are executed and judged. ``condition``: a name of
    :data:`laxray.bench.conditions.CONDITIONS` (``""`` or ``"paper"``: the paper's scenes),
    which decides how the scenes are drawn from the same seeds, and brings its own sensor
    model and world: a condition's noise is the task's (``noise`` may name the same model or
    add one to a noiseless condition), and a condition with a world of its own refuses
    another ``world`` (:class:`ValueError`).
    """
    from .conditions import get_condition

    cond = get_condition(condition)  # ValueError naming the known ones
    if noise not in NOISE_MODELS:
        raise ValueError(f"unknown noise model {noise!r} (known: primesense)")
    if cond.noise and noise and noise != cond.noise:
        raise ValueError(f"condition {cond.name} has sensor model {cond.noise}; "
                         f"it cannot also have {noise}")
    if cond.world and world and world != cond.world:
        raise ValueError(f"condition {cond.name} runs in its own world ({cond.world}); "
                         f"it cannot run in {world}")
    noise = noise or cond.noise
    world = world or cond.world
    return [Task(p, perception if p != "oracle" else "ground-truth", fusion, c, i,
                 scene_seed(seed, c, i), seed, max_steps, success_at,
                 noise if p != "oracle" else "", world, cond.key)
            for i in range(scenes) for c in counts for p in policies]


def run_task(task: Task) -> dict[str, Any]:
    """Generate the task's scene, run the episode, return its record (JSON-friendly)."""
    from ..oracle import ORACLE_NAME, oracle_search
    from ..search import search
    from .conditions import get_condition

    t0 = time.perf_counter()
    # the condition decides how the scene is drawn from the seed ("": the paper's scenes)
    scene = get_condition(task.condition).scene(task.occluders, task.scene_seed)
    world: Any = "foss"
    if task.world:
        from ..sim.world import make_world

        world = make_world(task.world)
    if task.policy == ORACLE_NAME:
        ep = oracle_search(scene, task.max_steps, task.success_at, world=world,
                           world_seed=task.scene_seed)
    else:
        from ..robot.sensor import sensor_model

        ep = search(scene, task.policy, task.perception, task.max_steps, task.success_at,
                    task.fusion, noise=sensor_model(task.noise), noise_seed=task.scene_seed,
                    world=world, world_seed=task.scene_seed)
    if not isinstance(world, str):
        world.close()
    rec = asdict(task)
    for k in ("noise", "world", "condition"):
        if not rec[k]:
            del rec[k]  # records without them look as they always did
    rec.update(
        success=bool(ep.success), steps=int(ep.steps), end=ep.end, actions=ep.actions,
        visible=[r.visible_fraction for r in ep.records],
        entropy=[None if r.entropy != r.entropy else r.entropy for r in ep.records],
        moved=[r.moved for r in ep.records], stopped_by=[r.stopped_by for r in ep.records],
        decision_times=ep.decision_times, initial_visible=ep.initial_visible,
        wall_time=time.perf_counter() - t0, host=platform.node(), pid=os.getpid(),
    )
    if task.world:
        rec["world_params"] = ep.meta.get("world", {})
        rec["physics"] = [r.physics for r in ep.records]
    return rec


def caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` comes from a KeyboardInterrupt somewhere along its chain (Ctrl-C while a
    numba kernel runs surfaces as a ``SystemError`` whose context is the interrupt)."""
    seen = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return True
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return False


class Interrupted(Exception):
    """The run was stopped; what finished is in the store."""


class EpisodeFailed(Exception):
    """An episode raised (in this process or a worker); every finished episode is stored.

    Attributes
    ----------
    task : Task
        The episode that failed.
    computed : int
        Episodes stored by this run before the failure.
    """

    def __init__(self, task: Task, error: BaseException, computed: int) -> None:
        super().__init__(f"episode {task.policy}, {task.occluders} occluders, scene "
                         f"{task.index} (seed {task.scene_seed}) failed: "
                         f"{type(error).__name__}: {error}")
        self.task = task
        self.computed = computed


def pending(tasks: Iterable[Task], store: ResultStore) -> list[Task]:
    """The tasks whose episodes the store does not hold yet."""
    done = store.done()
    return [t for t in tasks if t.key not in done]


def run(tasks: Sequence[Task], store: ResultStore, workers: int = 1, backend: str = "local",
        address: str | None = None,
        progress: Callable[[dict[str, Any]], None] | None = None) -> int:
    """Run ``tasks`` not yet in ``store``, appending each record as it finishes.

    Returns the number of episodes computed. Raises :class:`Interrupted` on Ctrl-C (after
    stopping the workers) and :class:`EpisodeFailed` when an episode raises or its worker
    dies; either way every finished episode has been stored.
    """
    todo = pending(tasks, store)
    if not todo:
        return 0
    if backend == "ray":
        return _run_ray(todo, store, address, progress)
    if backend != "local":
        raise ValueError(f"unknown backend {backend!r} (use local or ray)")
    if workers <= 1:
        n = 0
        try:
            warm_kernels()
            for t in todo:
                try:
                    rec = run_task(t)
                except Exception as exc:
                    if caused_by_interrupt(exc):  # Ctrl-C inside a compiled kernel
                        raise KeyboardInterrupt from None
                    raise EpisodeFailed(t, exc, n) from exc
                store.append(rec)
                n += 1
                if progress:
                    progress(rec)
        except KeyboardInterrupt:
            raise Interrupted(n) from None
        return n
    return _run_pool(todo, store, workers, progress)


def _ignore_interrupts() -> None:
    """Worker initialiser: Ctrl-C is the driving process's to handle (it stops the workers),
    so a worker never prints a traceback of its own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@functools.cache
def warm_kernels() -> None:
    """Load (or compile) the compiled kernels that searches call, so that no episode's decision
    times include it: a short search on a small scene and a short plan on it (the planner the
    policies imagine pushes with, and the oracle, call kernels the first decisions may not).
    Once per process: later calls return at once."""
    from ..search import search
    from ..sim.generate import generate_scene
    from ..sim.planner import plan

    scene = generate_scene(4, 0)
    search(scene, "default", max_steps=1)
    plan(scene, budget=200)


def _start_worker(warm: bool) -> None:
    _ignore_interrupts()
    if warm:
        warm_kernels()


@contextlib.contextmanager
def worker_pool(workers: int, spawn: bool = False,
                warm: bool = False) -> Iterator[ProcessPoolExecutor]:
    """A local process pool that Ctrl-C (or any failure) stops at once: its workers ignore
    SIGINT and are terminated when the block raises, so no worker prints a traceback and
    nothing waits for queued work. ``spawn``: start the workers as fresh interpreters instead
    of forks (an OpenGL context, such as the MuJoCo renderer's, does not survive a fork).
    ``warm``: each worker first runs :func:`warm_kernels`."""
    import multiprocessing

    context = multiprocessing.get_context("spawn") if spawn else None
    ex = ProcessPoolExecutor(max_workers=workers, initializer=_start_worker, initargs=(warm,),
                             mp_context=context)
    try:
        yield ex
    except BaseException:
        _stop(ex)
        raise
    ex.shutdown(wait=True)


def _run_pool(todo: list[Task], store: ResultStore, workers: int,
              progress: Callable[[dict[str, Any]], None] | None) -> int:
    # a world with a renderer of its own (MuJoCo's GL context) needs fresh worker processes
    spawn = any(t.world for t in todo)
    # (each worker loads the kernels before its first episode: decision times leave it out)
    with worker_pool(workers, spawn, warm=True) as ex:  # an interrupt or a failure stops them
        return _drive_pool(ex, todo, store, workers, progress)


def _drive_pool(ex: ProcessPoolExecutor, todo: list[Task], store: ResultStore, workers: int,
                progress: Callable[[dict[str, Any]], None] | None) -> int:
    n = 0
    try:
        queue = list(reversed(todo))
        running: dict = {}
        # keep a few tasks per worker in flight, so a stop loses little queued work
        while queue or running:
            while queue and len(running) < 2 * workers:
                t = queue.pop()
                running[ex.submit(run_task, t)] = t
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            failed = None
            for f in finished:
                t = running.pop(f)
                try:
                    rec = f.result()
                except Exception as exc:  # the episode raised, or its worker process died
                    failed = failed or (t, exc)
                    continue
                store.append(rec)
                n += 1
                if progress:
                    progress(rec)
            if failed:
                raise EpisodeFailed(failed[0], failed[1], n) from failed[1]
    except KeyboardInterrupt:
        raise Interrupted(n) from None
    return n


def _stop(ex: ProcessPoolExecutor) -> None:
    """Stop a pool at once: its workers are terminated, their queued tasks dropped."""
    # shutdown() forgets the worker processes (it sets _processes to None): take them first
    processes = list((getattr(ex, "_processes", None) or {}).values())
    for p in processes:
        try:
            p.terminate()
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass
    try:
        ex.shutdown(wait=False, cancel_futures=True)
    except Exception:  # noqa: BLE001 - a broken pool is being left anyway
        pass


def ray_available() -> bool:
    """Whether the optional ``ray`` package can be imported."""
    import importlib.util

    return importlib.util.find_spec("ray") is not None


def start_ray(address: str | None = None) -> ModuleType:
    """Import Ray (the optional extra, only when asked for) and connect to ``address``, or
    start a local Ray; returns the ``ray`` module."""
    import ray

    if not ray.is_initialized():
        ray.init(address=address, ignore_reinit_error=True, include_dashboard=False,
                 log_to_driver=False, configure_logging=False)
    return ray


def _run_ray(todo: list[Task], store: ResultStore, address: str | None,
             progress: Callable[[dict[str, Any]], None] | None) -> int:
    ray = start_ray(address)
    remote = ray.remote(run_task)
    by_ref = {remote.remote(t): t for t in todo}
    refs = list(by_ref)
    n = 0
    try:
        while refs:
            ready, refs = ray.wait(refs, num_returns=1)
            for r in ready:
                try:
                    rec = ray.get(r)
                except Exception as exc:  # RayTaskError, a lost worker or node
                    for rest in refs:
                        ray.cancel(rest, force=True)
                    raise EpisodeFailed(by_ref[r], exc, n) from exc
                store.append(rec)
                n += 1
                if progress:
                    progress(rec)
    except KeyboardInterrupt:
        for r in refs:
            ray.cancel(r, force=True)
        raise Interrupted(n) from None
    return n
