"""Whether a change to the code left the searches as they were, and what it did to their time.

Runs the benchmark's own episodes (:func:`laxray.bench.runner.run_task`, FOSS, the paper's
protocol) one after the other in this process and prints, per policy, a fingerprint of every
push chosen and every visible fraction after it, with the wall time and the decision times.
Run it from two checkouts (``PYTHONPATH=<other checkout>/src``) by turns: the same fingerprint
means the same searches, and the times compare on the same machine in the same sitting::

    python benchmarks/same_plans.py                         # root seed 7, 8 occluders, 20 scenes
    python benchmarks/same_plans.py --seed 13 --counts 6 8 --scenes 30
    python benchmarks/same_plans.py --only 41:8:18 41:8:94  # these scenes alone (seed:count:index)

The kernels are loaded before the first search, so no decision time includes it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shlex
import sys
import time

import numpy as np
from speed_search import machine

from laxray.bench.runner import make_tasks, run_task

try:
    from laxray.bench.runner import warm_kernels
except ImportError:  # a checkout from before 2026-12-23 (to compare with)
    def warm_kernels() -> None:
        """A one-push search and a short plan on a small scene (what the library's does)."""
        from laxray import generate_scene
        from laxray.search import search
        from laxray.sim.planner import plan

        scene = generate_scene(4, 0)
        search(scene, "endgame", max_steps=1)
        plan(scene, budget=200)


def _scene(text: str) -> tuple[int, int, int]:
    try:
        seed, count, index = (int(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected SEED:COUNT:INDEX, got {text!r}") from None
    return seed, count, index


def main(argv: list[str] | None = None) -> int:
    """Run the searches and print their table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=7, help="root seed (default 7, a design seed)")
    ap.add_argument("--counts", type=int, nargs="+", default=[8], help="occluder counts")
    ap.add_argument("--scenes", type=int, default=20, help="scenes per count (default 20)")
    ap.add_argument("--policies", nargs="+", default=["endgame", "oracle"])
    ap.add_argument("--only", nargs="+", type=_scene, metavar="SEED:COUNT:INDEX",
                    help="search these scenes alone")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    warm_kernels()
    print()
    print("| policy | found | fingerprint | wall time | median decision | longest decision |")
    print("|---|---|---|---|---|---|")
    for policy in args.policies:
        if args.only:
            tasks = [t for s, c, i in args.only
                     for t in make_tasks([policy], [c], i + 1, s) if t.index == i]
        else:
            tasks = make_tasks([policy], args.counts, args.scenes, args.seed)
        digest = hashlib.sha256()
        found, times = 0, []
        t0 = time.perf_counter()
        for task in tasks:
            rec = run_task(task)
            found += rec["success"]
            digest.update(json.dumps([rec["actions"], rec["visible"]]).encode())
            times += [(d, f"{task.root_seed}:{task.occluders}:{task.index} push {k + 1}")
                      for k, d in enumerate(rec["decision_times"])]
        wall = time.perf_counter() - t0
        longest = max(times) if times else (float("nan"), "-")
        median = float(np.median([d for d, _ in times])) if times else float("nan")
        print(f"| {policy} | {found} of {len(tasks)} | {digest.hexdigest()[:16]} | {wall:.1f} s "
              f"| {median * 1e3:.0f} ms | {longest[0]:.2f} s ({longest[1]}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
