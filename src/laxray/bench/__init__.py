"""The benchmark: the paper's Table I, in parallel, resumable, locally or on Ray."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .conditions import CONDITIONS, SUITE_CONDITIONS, condition_label, get_condition
from .report import Cell, cells, select, write_reports
from .runner import (
    DEFAULT_POLICIES,
    PAPER_COUNTS,
    PAPER_POLICIES,
    PAPER_SCENES,
    QUICK_SCENES,
    EpisodeFailed,
    Interrupted,
    Task,
    make_tasks,
    pending,
    ray_available,
    run,
    run_task,
    scene_seed,
)
from .store import EPISODES, ResultStore, run_key

__all__ = ["BenchmarkResult", "CONDITIONS", "Cell", "DEFAULT_POLICIES", "EpisodeFailed",
           "Interrupted", "PAPER_COUNTS", "PAPER_POLICIES", "PAPER_SCENES", "QUICK_SCENES",
           "ResultStore", "SUITE_CONDITIONS", "Task", "benchmark", "check_folder",
           "condition_label", "get_condition", "make_tasks", "pending", "ray_available", "run",
           "run_task", "scene_seed"]


#: What the progress bar says until the first episode is in.
STARTING = "benchmark: starting workers (loading and compiling kernels, building pose tables)"


def world_label(world: str) -> str:
    """How a table's header names a world spec."""
    if not world:
        return "foss (first-order, frictionless; the policies' own model)"
    name, _, options = world.partition(":")
    return f"{name} ({options.replace(',', ', ').replace('=', ' ')})" if options else name


def kind_label(world: str, condition: str = "") -> str:
    """How a message names a result folder's kind: a world, and a condition when not the
    paper's."""
    label = world_label(world) if world else "foss"
    return f"{label}, condition {condition}" if condition else label


def installed_mujoco() -> str | None:
    """The version of the installed ``mujoco`` package (None: not installed)."""
    try:
        return importlib.metadata.version("mujoco")
    except importlib.metadata.PackageNotFoundError:
        return None


def check_folder(out: str | os.PathLike, world: str, condition: str = "") -> None:
    """Refuse a result folder that holds episodes of another world than ``world`` or another
    condition than ``condition`` (``""``: the paper's scenes), as :func:`.store.run_key`
    tells them apart; for a MuJoCo world, also one whose episodes ran on another mujoco
    release than the installed one (a release can change single searches)."""
    path = Path(out) / EPISODES
    if not path.exists():
        return
    condition = get_condition(condition).key
    kinds: set[tuple[str, str]] = set()
    releases: set[str] = set()  # the mujoco releases the episodes ran on
    for r in ResultStore(out).records():
        kinds.add(run_key(r))
        release = (r.get("world_params") or {}).get("mujoco")
        if release:
            releases.add(str(release))
    others = kinds - {(world, condition)}
    if not others:
        if world.partition(":")[0] == "mujoco":
            _check_mujoco_release(out, releases)
        return
    held = "; ".join(kind_label(w, c) for w, c in sorted(others))
    if any(w != world for w, _ in others):
        what = f"another world ({held}); episodes of {kind_label(world, condition)}"
    else:
        what = (f"another condition ({held}); episodes of "
                f"condition {get_condition(condition).name}")
    raise ValueError(f"{out} holds episodes of {what} go in a folder of their own: give "
                     "another --out")


def _check_mujoco_release(out: str | os.PathLike, seen: set[str]) -> None:
    have = installed_mujoco()
    if have is None or not seen - {have}:
        return
    raise ValueError(f"{out} holds episodes run on mujoco {', '.join(sorted(seen))}, and this "
                     f"environment has mujoco {have}: a MuJoCo release can change single "
                     "searches, so its episodes go in a folder of their own: give another "
                     "--out (or install the release the folder was made with)")


@dataclass
class BenchmarkResult:
    """What :func:`benchmark` computed and wrote."""

    table: dict[tuple[str, int], Cell]
    markdown: str
    computed: int
    wall_time: float
    folder: Path


def benchmark(out: str | os.PathLike, policies: Sequence[str] = DEFAULT_POLICIES,
              counts: Sequence[int] = PAPER_COUNTS, scenes: int = PAPER_SCENES, seed: int = 0,
              perception: str = "exact", fusion: str = "min", max_steps: int = 10,
              success_at: float = 0.9, workers: int | None = None, backend: str = "local",
              address: str | None = None, progress: bool = True,
              command: str = "", noise: str = "", world: str = "",
              condition: str = "",
              on_episode: Callable[[dict], None] | None = None) -> BenchmarkResult:
    """Run (or resume) a benchmark into ``out`` and write its table, CSV and plot.

    Parameters
    ----------
    out : str or os.PathLike
        Result folder: ``episodes.jsonl``, ``summary.csv``, ``table.md``, ``plot.png``.
    policies, counts, scenes, seed
        What to run: every policy on ``scenes`` scenes per occluder count, scenes drawn from
        ``seed``. ``"oracle"`` runs the reference planner that sees the scene.
    perception, fusion, max_steps, success_at
        Passed to :func:`laxray.search.search`.
    workers : int, optional
        Local processes (default: all cores); 1 runs in this process.
    backend : {"local", "ray"}
        Local process pool or Ray tasks (``address`` of an existing cluster, else a local Ray).
    progress : bool
        Show a progress bar with an ETA.
    command : str
        The command line, recorded in ``table.md``.
    noise : {"", "primesense"}
        Sensor model (``--noise``): PrimeSense-like noise on every frame, and perception from
        the noisy frame (:func:`laxray.search.search`); part of each episode's identity.
    world : str
        Where the pushes are executed and judged, as :func:`laxray.sim.world.world_spec`
        writes it: ``""`` (FOSS) or e.g. ``"mujoco:friction=0.3"``. A result folder holds
        the episodes of one world only: a folder with another world's episodes is refused
        (:class:`ValueError`), so FOSS and MuJoCo episodes never mix.
    condition : str
        A name of :data:`CONDITIONS` (``""`` or ``"paper"``: the paper's scenes): how the
        scenes are drawn from the same seeds, with the condition's own sensor model and world
        (:func:`make_tasks` says how they combine with ``noise`` and ``world``). A result
        folder holds one condition's episodes, as one world's.
    on_episode : callable, optional
        Called with each record as it is stored (``laxray suite``'s one progress bar).
    """
    t0 = time.perf_counter()
    cond = get_condition(condition)
    tasks = make_tasks(policies, counts, scenes, seed, perception, fusion, max_steps,
                       success_at, noise, world, cond.key)
    noise, world = noise or cond.noise, world or cond.world
    check_folder(out, world, cond.key)
    store = ResultStore(out)
    todo = pending(tasks, store)
    bar = None
    if progress and todo:
        from tqdm import tqdm

        # the first episodes wait for each worker to load and compile its kernels and build
        # its pose tables (some seconds): say so rather than sit at 0
        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="episode",
                   desc=STARTING, dynamic_ncols=True)

    def tick(rec: dict) -> None:
        if on_episode is not None:
            on_episode(rec)
        if bar is not None:
            if bar.desc != "benchmark":
                bar.set_description_str("benchmark", refresh=False)
            bar.update(1)
            bar.set_postfix_str(f"{rec['policy']} {rec['occluders']} occ.", refresh=False)

    workers = workers or os.cpu_count() or 1
    try:
        computed = run(tasks, store, workers, backend, address, tick)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    recs = select(store.records(), tasks)
    table = cells(recs, policies, counts)
    header = "\n".join([
        f"# Benchmark: {scenes} scenes per occluder count, root seed {seed}",
        "",
        f"- command: `{command}`" if command else "- command: (Python API)",
        f"- perception: {perception}, fusion: {fusion}, success: >= {success_at:.0%} visible "
        f"within {max_steps} pushes, sensor noise: {noise or 'none'}",
        f"- world: {world_label(world)}",
        f"- condition: {condition_label(cond.name)}",
        f"- machine: {platform.node()} ({os.cpu_count()} cores), backend {backend}, "
        f"{workers} workers",
        f"- this invocation computed {computed} of {len(tasks)} episodes in {wall:.0f} s",
    ])
    md = write_reports(Path(out), table, policies, counts, header)
    return BenchmarkResult(table, md, computed, wall, Path(out))
