"""Where REVEAL's failed searches are lost: the push after which the oracle finds no way.

Run from the repository root::

    python benchmarks/reveal_failures.py                         # root seed 0: ~1.5 min
    python benchmarks/reveal_failures.py --seed 7 --counts 6 8 --scenes 100

Every scene of the benchmark's protocol (root seed ``--seed``, ``--counts`` occluders,
``--scenes`` per count, success at 90 % visible within 10 pushes, exact perception) is searched
with ``reveal``. For each failure the episode is replayed in FOSS and, before the first push and
after each push, the oracle (:func:`laxray.oracle.plan`, which sees the true scene) looks for
a sequence of at most ``--depth`` pushes that reveals the target. A failure is

* **hopeless** when the oracle finds no such sequence even at the start,
* **lost at push k** when the oracle found one before push ``k`` and none after it (the first
  such push; a later push may open a way again), reported with what stopped that push in
  FOSS (``target``: the pushed bodies or the blade ran into the hidden target), or
* **always solvable** when the oracle finds one at every step: the policy had a way and did
  not take it.

This is an analysis of the policy, not a benchmark of it: it reads the true scene to judge each
state, which no policy does.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

from speed_search import machine
from tqdm import tqdm

from laxray.bench import scene_seed
from laxray.oracle import plan
from laxray.policy.reveal import Reveal
from laxray.search import search
from laxray.sim import generate_scene
from laxray.sim.physics import push


def run_one(job: tuple[int, int, int, int, int]) -> dict | None:
    """Search one scene; for a failure, the oracle's verdict before and after every push."""
    root, count, index, depth, budget = job
    scene = generate_scene(count, scene_seed(root, count, index))
    ep = search(scene, Reveal())
    if ep.success:
        return None
    solvable = [plan(scene, max_depth=depth, budget=budget) is not None]
    for act in ep.actions:
        scene, _ = push(scene, None, act["direction"], act["distance"],
                        start=tuple(act["start"]))
        solvable.append(plan(scene, max_depth=depth, budget=budget) is not None)
    return {"count": count, "index": index, "end": ep.end, "solvable": solvable,
            "stops": [r.stopped_by for r in ep.records],
            "visible": ep.records[-1].visible_fraction if ep.records else 0.0}


def verdict(failure: dict) -> tuple[str, int | None, str | None]:
    """``("hopeless" | "lost" | "always", push number or None, its stop reason or None)``."""
    ok = failure["solvable"]
    if not ok[0]:
        return "hopeless", None, None
    for k in range(1, len(ok)):
        if ok[k - 1] and not ok[k]:
            return "lost", k, failure["stops"][k - 1]
    return "always", None, None


def protocol_arguments(ap: argparse.ArgumentParser, budget: int) -> None:
    """The scenes (root seed, counts, scenes per count), the oracle's limits and the workers."""
    ap.add_argument("--scenes", type=int, default=200, help="scenes per count (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="root seed (default 0, the benchmark's)")
    ap.add_argument("--counts", type=int, nargs="+", default=[2, 4, 6, 8])
    ap.add_argument("--depth", type=int, default=3, help="oracle's longest sequence (default 3)")
    ap.add_argument("--budget", type=int, default=budget,
                    help=f"oracle's simulated pushes per state (default {budget})")
    ap.add_argument("--workers", type=int, default=2)


def main(argv: list[str] | None = None) -> int:
    """Run the analysis and print its summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    protocol_arguments(ap, budget=4000)
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    jobs = [(args.seed, c, i, args.depth, args.budget) for c in args.counts
            for i in range(args.scenes)]
    t0 = time.perf_counter()
    failures = []
    with ProcessPoolExecutor(args.workers) as ex:
        for r in tqdm(ex.map(run_one, jobs, chunksize=2), total=len(jobs), unit="episode"):
            if r is not None:
                failures.append(r)
    print(f"{len(jobs)} episodes in {time.perf_counter() - t0:.0f} s; "
          f"{len(failures)} failures")
    print()
    kinds = Counter()
    lost_at = Counter()
    lost_by = Counter()
    for f in failures:
        kind, k, stop = verdict(f)
        kinds[kind] += 1
        if kind == "lost":
            lost_at[k] += 1
            lost_by[stop] += 1
    print("| failures | hopeless at the start | lost at a push | always solvable |")
    print("|---|---|---|---|")
    print(f"| {len(failures)} | {kinds['hopeless']} | {kinds['lost']} | {kinds['always']} |")
    print()
    print("lost at push: " + ", ".join(f"{k}: {n}" for k, n in sorted(lost_at.items())))
    print("that push stopped by: " + ", ".join(f"{s}: {n}" for s, n in lost_by.most_common()))
    print()
    print("per failure (occluders, scene, end, verdict, push, stop, final visible share):")
    for f in sorted(failures, key=lambda f: (f["count"], f["index"])):
        kind, k, stop = verdict(f)
        print(f"  {f['count']} {f['index']:3d} {f['end']:9s} {kind:8s} {k or '-'} "
              f"{stop or '-'} {f['visible']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
