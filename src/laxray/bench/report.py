"""Table I from stored episodes: success rate, mean and standard deviation of pushes.

Steps are counted over the *successful* episodes (the pushes it took to reveal the target), as
the paper's Table I reads; success is over all episodes of the cell. The average row is the
mean of the per-count success rates, and the mean of the per-count mean steps.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import write_atomic
from .runner import Task
from .store import episode_key


@dataclass(frozen=True)
class Cell:
    """Results of one policy at one occluder count."""

    policy: str
    occluders: int
    episodes: int
    successes: int
    mean_steps: float
    std_steps: float
    median_decision: float
    no_action: int

    @property
    def success_rate(self) -> float:
        """Share of successful episodes."""
        return self.successes / self.episodes if self.episodes else float("nan")


def select(records: Iterable[dict[str, Any]], tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """The stored records of exactly these tasks (first record of a key wins)."""
    want = {t.key for t in tasks}
    out: dict[str, dict[str, Any]] = {}
    for r in records:
        k = episode_key(r)
        if k in want and k not in out:
            out[k] = r
    return list(out.values())


def cells(records: Sequence[dict[str, Any]], policies: Sequence[str],
          counts: Sequence[int]) -> dict[tuple[str, int], Cell]:
    """One :class:`Cell` per policy and count."""
    out = {}
    for p in policies:
        for c in counts:
            rs = [r for r in records if r["policy"] == p and r["occluders"] == c]
            steps = np.array([r["steps"] for r in rs if r["success"]], dtype=float)
            dts = [d for r in rs for d in r.get("decision_times", [])]
            out[(p, c)] = Cell(p, c, len(rs), sum(bool(r["success"]) for r in rs),
                               float(steps.mean()) if len(steps) else float("nan"),
                               float(steps.std()) if len(steps) else float("nan"),
                               float(np.median(dts)) if dts else float("nan"),
                               sum(r.get("end") == "no-action" for r in rs))
    return out


def _label(p: str) -> str:
    return "oracle (sees the scene)" if p == "oracle" else p


def _mean_text(values: list[float], scale: float, fmt: str, unit: str) -> str:
    """The mean of the finite ``values`` (cells with episodes), or ``-`` when there is none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return f"{scale * float(v.mean()):{fmt}}{unit}" if len(v) else "-"


def markdown(table: dict[tuple[str, int], Cell], policies: Sequence[str],
             counts: Sequence[int]) -> str:
    """Table I's layout: per count, success and mean +- std pushes; then the averages."""
    head = "| occluders | " + " | ".join(_label(p) for p in policies) + " |"
    lines = [head, "|---" * (len(policies) + 1) + "|"]
    for c in counts:
        row = [f"{c}"]
        for p in policies:
            cell = table[(p, c)]
            row.append(f"{100 * cell.success_rate:.1f} % ({cell.mean_steps:.2f} +- "
                       f"{cell.std_steps:.2f})" if cell.episodes else "-")
        lines.append("| " + " | ".join(row) + " |")
    succ = ["mean success"] + [
        _mean_text([table[(p, c)].success_rate for c in counts], 100, ".1f", " %")
        for p in policies]
    steps = ["mean steps"] + [
        _mean_text([table[(p, c)].mean_steps for c in counts], 1, ".2f", "") for p in policies]
    lines += ["| " + " | ".join(succ) + " |", "| " + " | ".join(steps) + " |"]
    eps = {c: table[(policies[0], c)].episodes for c in counts}
    note = ("Cells: success rate (mean +- standard deviation of pushes over successful "
            f"episodes); episodes per cell: {', '.join(f'{c}: {n}' for c, n in eps.items())}.")
    return "\n".join(lines) + "\n\n" + note + "\n"


def summary_csv(table: dict[tuple[str, int], Cell]) -> str:
    """One CSV row per policy and count."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["policy", "occluders", "episodes", "successes", "success_rate", "mean_steps",
                "std_steps", "median_decision_s", "no_action"])
    for cell in table.values():
        w.writerow([cell.policy, cell.occluders, cell.episodes, cell.successes,
                    f"{cell.success_rate:.4f}", f"{cell.mean_steps:.4f}",
                    f"{cell.std_steps:.4f}", f"{cell.median_decision:.6f}", cell.no_action])
    return buf.getvalue()


def plot(table: dict[tuple[str, int], Cell], policies: Sequence[str], counts: Sequence[int],
         path: str | Path) -> Path:
    """Success and mean pushes against occluders, one line per policy (PNG, atomic)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), dpi=100)
    FigureCanvasAgg(fig)
    a1, a2 = fig.subplots(1, 2)
    for p in policies:
        style = {"linestyle": "--", "color": "black"} if p == "oracle" else {}
        a1.plot(counts, [100 * table[(p, c)].success_rate for c in counts], marker="o",
                label=_label(p), **style)
        a2.plot(counts, [table[(p, c)].mean_steps for c in counts], marker="o",
                label=_label(p), **style)
    a1.set(xlabel="occluders", ylabel="success (%)", title="success within the push budget",
           xticks=list(counts))
    a2.set(xlabel="occluders", ylabel="pushes (successful episodes)", title="mean pushes",
           xticks=list(counts))
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return write_atomic(path, buf.getvalue())


def write_reports(folder: Path, table: dict[tuple[str, int], Cell], policies: Sequence[str],
                  counts: Sequence[int], header: str = "") -> str:
    """Write ``summary.csv``, ``table.md`` and ``plot.png``; return the markdown table."""
    md = markdown(table, policies, counts)
    write_atomic(folder / "summary.csv", summary_csv(table))
    write_atomic(folder / "table.md", (header + "\n\n" if header else "") + md)
    plot(table, policies, counts, folder / "plot.png")
    return md
