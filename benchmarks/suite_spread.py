"""How far a suite's cells move from one root seed to another: success per cell with its spread.

``laxray suite`` writes ``summary.csv`` (policy, condition, occluders, episodes, successes)
for one root seed. Given the folders of suites run on several root seeds, this prints, for one
policy and each condition, the successes at the largest occluder count on each seed, their
pooled rate with a 95 % Wilson score interval, and the mean over the counts on each seed. A
cell of 100 searches at a true rate of 93 % lands anywhere from about 88 % to 98 %; the
interval says whether a cell below a target is below it beyond what the scenes' draw
explains.

    python benchmarks/suite_spread.py /work/suite-7 /work/suite-41 --policy endgame \
        --target 90

Reads the CSVs only (no searches are run): instant.
"""

from __future__ import annotations

import argparse
import csv
import math
import shlex
import sys
from collections import defaultdict
from pathlib import Path


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate (``z``: 1.96 for 95 %), as fractions."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def read_summary(folder: Path, policy: str) -> dict[tuple[str, int], tuple[int, int]]:
    """``(condition, occluders) -> (successes, episodes)`` of ``policy`` in a suite folder."""
    path = folder / "summary.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no summary.csv (run laxray suite with --out {folder})")
    out = {}
    with path.open() as fh:
        for row in csv.DictReader(fh):
            if row["policy"] == policy and row["occluders"].isdigit():
                out[(row["condition"], int(row["occluders"]))] = (int(row["successes"]),
                                                                 int(row["episodes"]))
    return out


def main(argv: list[str] | None = None) -> int:
    """Print one row per condition."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="suite folders, one per root seed")
    ap.add_argument("--policy", default="endgame")
    ap.add_argument("--target", type=float, default=90.0,
                    help="rate (%%) the largest count is read against")
    args = ap.parse_args(argv)
    try:
        runs = [read_summary(f, args.policy) for f in args.folders]
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not all(runs):
        print(f"error: no rows of policy {args.policy!r} in one of the folders", file=sys.stderr)
        return 2
    conditions: dict[str, set[int]] = defaultdict(set)
    for run in runs:
        for cond, count in run:
            conditions[cond].add(count)
    print("command: python benchmarks/suite_spread.py "
          + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])))
    names = " / ".join(f.name for f in args.folders)
    print(f"\npolicy {args.policy}; folders {names}\n")
    print(f"| condition | at the largest count, per folder | pooled (95 % interval) | "
          f"below {args.target:g} %? | mean over the counts, per folder | pooled mean |")
    print("|---|---|---|---|---|---|")
    for cond, counts in conditions.items():
        top = max(counts)
        cells = [run.get((cond, top)) for run in runs]
        have = [c for c in cells if c]
        s, n = sum(c[0] for c in have), sum(c[1] for c in have)
        lo, hi = wilson(s, n)
        verdict = "yes" if hi * 100 < args.target else ("no" if lo * 100 >= args.target
                                                         else "within the spread")
        per = " / ".join("-" if c is None else f"{c[0]} of {c[1]}" for c in cells)
        means, all_rows = [], []
        for run in runs:
            rows = [run[(cond, k)] for k in sorted(counts) if (cond, k) in run]
            all_rows += rows
            means.append("-" if not rows else
                         f"{100 * sum(r[0] for r in rows) / sum(r[1] for r in rows):.1f} %")
        pooled = 100 * sum(r[0] for r in all_rows) / max(sum(r[1] for r in all_rows), 1)
        print(f"| {cond} ({top} occ.) | {per} | {100 * s / max(n, 1):.1f} % "
              f"({100 * lo:.1f}-{100 * hi:.1f} %) | {verdict} | {' / '.join(means)} "
              f"| {pooled:.1f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
