"""Ablations of the REVEAL policy on the benchmark's scenes: which idea gives what.

Run from the repository root::

    python benchmarks/ablation_reveal.py                  # 200 scenes per count: ~20 min
    python benchmarks/ablation_reveal.py --scenes 50 --variants default "horizon 1"
    python benchmarks/ablation_reveal.py --seeds 7 13 21 33 --counts 6 8 --scenes 100

Every variant runs on the scenes of ``laxray benchmark`` (root seed 0 by default: scene ``i``
with ``c`` occluders is ``laxray.bench.scene_seed(seed, c, i)``; ``--seeds`` pools several
root seeds, as the design scenes were), with the benchmark's protocol
(2, 4, 6, 8 occluders; success at 90 % visible within 10 pushes; exact perception). The
``default`` row is the policy ``laxray benchmark`` runs as ``reveal``, so it reproduces that
column of the benchmark's table.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from speed_search import machine
from tqdm import tqdm

from laxray.bench import scene_seed
from laxray.policy.reveal import Reveal
from laxray.search import search
from laxray.sim import generate_scene

#: Variant name -> keyword arguments of :class:`Reveal` (changes from its defaults).
VARIANTS: dict[str, dict] = {
    "default": {},
    "no learned risk (rank by value)": {"risk": 0.0},
    "risk weight 1": {"risk": 1.0},
    "risk weight 4": {"risk": 4.0},
    "horizon 1 (no lookahead)": {"horizon": 1},
    "horizon 3": {"horizon": 3, "beam": 4},
    "discount 1 (no preference for sooner)": {"discount": 1.0},
    "no chain pushes": {"chains": False},
    "no shallow blade": {"insertions": (0.5,)},
    "no wall margin (push against the wall)": {"wall_margin": 0.0},
    "paper's pushes only": {"chains": False, "insertions": (0.5,), "wall_margin": 0.0},
    "no pose memory (current view only)": {"memory": False},
    "+ pushes at half length too": {"fractions": (1.0, 0.5)},
    "+ pushes all the way (sweep)": {"sweep": True},
    "+ collision-aware reveal": {"collisions": True},
}
COUNTS = (2, 4, 6, 8)


def run_one(job: tuple[str, int, int, int]) -> tuple[str, int, bool, int, list[float]]:
    """One episode of one variant."""
    name, count, index, root = job
    scene = generate_scene(count, scene_seed(root, count, index))
    ep = search(scene, Reveal(**VARIANTS[name]))
    return name, count, bool(ep.success), int(ep.steps), ep.decision_times


def main(argv: list[str] | None = None) -> int:
    """Run the variants and print their table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=200, help="scenes per count (default 200)")
    ap.add_argument("--seeds", "--seed", type=int, nargs="+", default=[0], metavar="SEED",
                    help="root seeds, pooled (default 0, the benchmark's)")
    ap.add_argument("--counts", type=int, nargs="+", default=list(COUNTS), metavar="N",
                    help="occluder counts (default 2 4 6 8)")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS),
                    metavar="NAME", help="variants to run (default: all)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    jobs = [(v, c, i, root) for root in args.seeds for i in range(args.scenes)
            for c in args.counts for v in args.variants]
    t0 = time.perf_counter()
    results = []
    with ProcessPoolExecutor(args.workers) as ex:
        for r in tqdm(ex.map(run_one, jobs, chunksize=4), total=len(jobs), unit="episode"):
            results.append(r)
    print(f"{len(jobs)} episodes in {time.perf_counter() - t0:.0f} s")
    print()
    print("| variant | mean success | " + " | ".join(str(c) for c in args.counts)
          + " | mean steps | median decision |")
    print("|---|---|" + "---|" * len(args.counts) + "---|---|")
    for v in args.variants:
        rows = [r for r in results if r[0] == v]
        rates, steps = [], []
        for c in args.counts:
            cell = [r for r in rows if r[1] == c]
            rates.append(100 * np.mean([r[2] for r in cell]))
            steps.append(np.mean([r[3] for r in cell if r[2]]))
        dts = [d for r in rows for d in r[4]]
        cells = " | ".join(f"{x:.1f} %" for x in rates)
        print(f"| {v} | {np.mean(rates):.1f} % | {cells} | {np.mean(steps):.2f} | "
              f"{1000 * np.median(dts):.0f} ms |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
