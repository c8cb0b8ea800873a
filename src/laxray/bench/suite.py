"""The robustness suite: the benchmark for a set of policies over a set of conditions.

Each condition's episodes go to a folder of their own under the suite's folder (``OUT/paper``,
``OUT/held-out-shapes``, ``OUT/aspect-1-2``, ...), each a complete benchmark folder with its
own Table I, resumable as any. The suite's table is built from those folders' records: per
policy and condition the mean success over the occluder counts (the paper's average row) and
the success at the largest count (8 by default), the oracle's row bounding the others. See
``docs/robustness.md``.
"""

from __future__ import annotations

import csv
import io
import os
import platform
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import write_atomic
from . import benchmark, check_folder
from .conditions import SUITE_CONDITIONS, condition_slug, get_condition
from .report import Cell, cells, select
from .runner import (
    DEFAULT_POLICIES,
    PAPER_COUNTS,
    PAPER_SCENES,
    Interrupted,
    make_tasks,
    pending,
)
from .store import ResultStore

#: What the progress bar says until the first episode is in.
STARTING = "suite: starting workers (loading and compiling kernels, building pose tables)"


@dataclass(frozen=True)
class SuiteCell:
    """One policy in one condition.

    Attributes
    ----------
    policy, condition : str
        Which.
    per_count : dict of int to Cell
        Table I's cells of this policy in this condition, by occluder count.
    """

    policy: str
    condition: str
    per_count: dict[int, Cell]

    @property
    def episodes(self) -> int:
        """Episodes over every count."""
        return sum(c.episodes for c in self.per_count.values())

    @property
    def mean_success(self) -> float:
        """Mean of the per-count success rates (Table I's average row); NaN without episodes."""
        rates = [c.success_rate for c in self.per_count.values() if c.episodes]
        return float(np.mean(rates)) if rates else float("nan")

    def success_at(self, count: int) -> float:
        """Success rate with ``count`` occluders (NaN without episodes)."""
        return self.per_count[count].success_rate


@dataclass
class SuiteResult:
    """What :func:`suite` computed and wrote."""

    table: dict[tuple[str, str], SuiteCell]
    markdown: str
    computed: int
    wall_time: float
    folder: Path


def condition_folder(out: str | os.PathLike, condition: str) -> Path:
    """Where the suite in ``out`` keeps ``condition``'s episodes: ``out/<slug>``."""
    return Path(out) / condition_slug(condition)


def robustness_table(records: dict[str, Iterable[dict[str, Any]]], policies: Sequence[str],
                     counts: Sequence[int]) -> dict[tuple[str, str], SuiteCell]:
    """One :class:`SuiteCell` per policy and condition, from each condition's records.

    Parameters
    ----------
    records : dict of str to iterable of dict
        Episode records by condition name (only those of the wanted tasks, as
        :func:`laxray.bench.report.select` picks them).
    policies, counts
        The rows, and the occluder counts each cell averages over.
    """
    out = {}
    for cond, recs in records.items():
        table = cells(list(recs), policies, counts)
        for p in policies:
            out[(p, cond)] = SuiteCell(p, cond, {c: table[(p, c)] for c in counts})
    return out


def _label(p: str) -> str:
    return "oracle (sees the scene)" if p == "oracle" else p


def _pct(v: float) -> str:
    return "-" if v != v else f"{100 * v:.1f} %"


def markdown(table: dict[tuple[str, str], SuiteCell], policies: Sequence[str],
             conditions: Sequence[str], counts: Sequence[int]) -> str:
    """The two robustness tables (policy x condition): mean success over the counts, and the
    success at the largest count; then what each condition is."""
    top = max(counts)
    head = "| policy | " + " | ".join(conditions) + " |"
    rule = "|---" * (len(conditions) + 1) + "|"
    lines = [f"Mean success over {', '.join(map(str, counts))} occluders:", "", head, rule]
    lines += ["| " + " | ".join([_label(p)] + [_pct(table[(p, c)].mean_success)
                                               for c in conditions]) + " |" for p in policies]
    lines += ["", f"Success with {top} occluders:", "", head, rule]
    lines += ["| " + " | ".join([_label(p)] + [_pct(table[(p, c)].success_at(top))
                                               for c in conditions]) + " |" for p in policies]
    eps = {c: table[(policies[0], c)].per_count[top].episodes for c in conditions}
    lines += ["", "Episodes per policy, condition and count: "
              + ", ".join(f"{c}: {n}" for c, n in eps.items()) + ".", "",
              "Conditions:", ""]
    lines += [f"- `{c}`: {get_condition(c).description}" for c in conditions]
    return "\n".join(lines) + "\n"


def summary_csv(table: dict[tuple[str, str], SuiteCell], counts: Sequence[int]) -> str:
    """One CSV row per policy, condition and count, and one per policy and condition with
    ``occluders`` = ``mean`` (the mean of the per-count success rates)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["policy", "condition", "occluders", "episodes", "successes", "success_rate"])
    for (p, cond), cell in table.items():
        for c in counts:
            pc = cell.per_count[c]
            w.writerow([p, cond, c, pc.episodes, pc.successes, f"{pc.success_rate:.4f}"])
        w.writerow([p, cond, "mean", cell.episodes,
                    sum(pc.successes for pc in cell.per_count.values()),
                    f"{cell.mean_success:.4f}"])
    return buf.getvalue()


def plot(table: dict[tuple[str, str], SuiteCell], policies: Sequence[str],
         conditions: Sequence[str], counts: Sequence[int], path: str | Path) -> Path:
    """Grouped bars, one group per condition and one bar per policy: mean success, and the
    success at the largest count (PNG, written atomically)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    top = max(counts)
    fig = Figure(figsize=(max(8.0, 1.3 * len(conditions) + 3), 7), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1)
    x = np.arange(len(conditions))
    width = 0.8 / max(1, len(policies))
    for ax, title, value in (
            (axes[0], f"mean success over {', '.join(map(str, counts))} occluders",
             lambda cell: cell.mean_success),
            (axes[1], f"success with {top} occluders", lambda cell: cell.success_at(top))):
        for k, p in enumerate(policies):
            style = {"color": "white", "edgecolor": "black", "hatch": "//"} \
                if p == "oracle" else {}
            ax.bar(x + (k - (len(policies) - 1) / 2) * width,
                   [100 * value(table[(p, c)]) for c in conditions], width, label=_label(p),
                   **style)
        ax.set(ylabel="success (%)", title=title, ylim=(0, 105), xticks=list(x))
        ax.set_xticklabels(conditions, rotation=20, ha="right", fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=7, ncol=min(len(policies), 4), loc="lower left")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return write_atomic(path, buf.getvalue())


def suite(out: str | os.PathLike, policies: Sequence[str] = DEFAULT_POLICIES,
          conditions: Sequence[str] = SUITE_CONDITIONS, counts: Sequence[int] = PAPER_COUNTS,
          scenes: int = PAPER_SCENES, seed: int = 0, perception: str = "exact",
          fusion: str = "min", max_steps: int = 10, success_at: float = 0.9,
          workers: int | None = None, backend: str = "local", address: str | None = None,
          progress: bool = True, command: str = "",
          on_episode: Callable[[dict], None] | None = None) -> SuiteResult:
    """Run (or resume) the benchmark of ``policies`` in every condition, then write the
    robustness table.

    Parameters
    ----------
    out : str or os.PathLike
        Suite folder: one benchmark folder per condition (:func:`condition_folder`), and the
        suite's ``table.md``, ``summary.csv`` and ``plot.png``.
    policies, conditions, counts, scenes, seed
        What to run: every policy in every condition (names of
        :data:`laxray.bench.conditions.CONDITIONS`; default all but ``mujoco``) on ``scenes``
        scenes per occluder count, the same scene seeds in every condition.
    perception, fusion, max_steps, success_at, workers, backend, address
        As :func:`laxray.bench.benchmark`.
    progress : bool
        One progress bar over every condition's episodes.
    command : str
        The command line, recorded in each ``table.md``.
    on_episode : callable, optional
        Called with each record as it is stored.

    Raises
    ------
    ValueError
        For an unknown condition, or a condition folder that holds another kind of episodes
        (checked for every condition before any episode runs).
    """
    t0 = time.perf_counter()
    conds = [get_condition(c).name for c in conditions]
    conds = list(dict.fromkeys(conds))
    plan = []
    for name in conds:  # every folder checked before any work
        cond = get_condition(name)
        folder = condition_folder(out, name)
        check_folder(folder, cond.world, cond.key)
        tasks = make_tasks(policies, counts, scenes, seed, perception, fusion, max_steps,
                           success_at, condition=name)
        plan.append((name, folder, tasks))
    total = sum(len(t) for _, _, t in plan)
    todo = sum(len(pending(t, ResultStore(f))) if (f / "episodes.jsonl").exists() else len(t)
               for _, f, t in plan)
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=total - todo, unit="episode", desc=STARTING,
                   dynamic_ncols=True)
    current = {"name": ""}

    def tick(rec: dict) -> None:
        if on_episode is not None:
            on_episode(rec)
        if bar is not None:
            bar.set_description_str(f"suite: {current['name']}", refresh=False)
            bar.update(1)
            bar.set_postfix_str(f"{rec['policy']} {rec['occluders']} occ.", refresh=False)

    computed = 0
    try:
        for name, folder, _ in plan:
            current["name"] = name
            res = benchmark(folder, policies, counts, scenes, seed, perception, fusion,
                            max_steps, success_at, workers=workers, backend=backend,
                            address=address, progress=False, command=command,
                            condition=name, on_episode=tick)
            computed += res.computed
    except Interrupted as exc:  # say how many this invocation kept, over every condition
        raise Interrupted(computed + (exc.args[0] if exc.args else 0)) from None
    finally:
        if bar is not None:
            bar.close()
    records = {name: select(ResultStore(folder).records(), tasks)
               for name, folder, tasks in plan}
    table = robustness_table(records, policies, counts)
    wall = time.perf_counter() - t0
    workers = workers or os.cpu_count() or 1
    md = markdown(table, policies, conds, counts)
    header = "\n".join([
        f"# Robustness suite: {scenes} scenes per occluder count and condition, root seed "
        f"{seed}",
        "",
        f"- command: `{command}`" if command else "- command: (Python API)",
        f"- perception: {perception}, fusion: {fusion}, success: >= {success_at:.0%} visible "
        f"within {max_steps} pushes",
        f"- machine: {platform.node()} ({os.cpu_count()} cores), backend {backend}, "
        f"{workers} workers",
        f"- this invocation computed {computed} of {total} episodes in {wall:.0f} s",
        "- each condition's Table I: "
        + ", ".join(f"{folder.name}/table.md" for _, folder, _ in plan),
    ])
    out = Path(out)
    write_atomic(out / "summary.csv", summary_csv(table, counts))
    write_atomic(out / "table.md", header + "\n\n" + md)
    plot(table, policies, conds, counts, out / "plot.png")
    return SuiteResult(table, md, computed, wall, out)
