"""How much better the default policy's choices could be among the pushes it already ranks:
each scene searched as the policy searches it, and again with the oracle picking among its
best-ranked pushes.

Run from the repository root::

    python benchmarks/choice_headroom.py                       # design seeds 7 and 13: ~5 min
    python benchmarks/choice_headroom.py --condition held-out-shapes --top 6

Every scene (FOSS, condition ``--condition``, root seeds ``--seeds``, ``--counts``
occluders, ``--scenes`` per count, success at 90 % visible within 10 pushes, exact perception)
is searched twice with the default policy (``endgame``). The first search takes the policy's
own choices. In the second, at every step the policy's own choice and the ``--top`` first
pushes of its order (``Endgame.last_offered``: REVEAL's order over the pushes it offers
there, the endgame's widened ones included) are each tried in FOSS on the true scene, and
the one after which the oracle (:func:`laxray.oracle.plan`, at most ``--depth`` pushes) needs
the fewest further pushes is taken (the policy's own choice on ties). What that second
search finds, and in how many pushes, bounds what any better judgement among those pushes
could gain: a policy that knew where the target is. The gap between the two is what the
observation leaves unknown, not what the policy fails to offer.

This is an analysis, not a policy: the second search reads the true scene, which no policy
does.
"""

from __future__ import annotations

import argparse
import math
import shlex
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from speed_search import machine
from tqdm import tqdm

from laxray.bench import scene_seed
from laxray.bench.conditions import get_condition
from laxray.oracle import plan
from laxray.perception.belief import ExactPerception
from laxray.policy.endgame import Endgame
from laxray.render import render, visible_fraction
from laxray.sim.physics import push

SUCCESS = 0.9


def to_go(scene, depth: int, budget: int) -> float:
    """Pushes the oracle still needs from ``scene`` (inf when it finds no way)."""
    if visible_fraction(scene) >= SUCCESS:
        return 0
    steps = plan(scene, SUCCESS, max_depth=depth, budget=budget)
    return math.inf if steps is None else len(steps)


def searched(job: tuple[str, int, int, int, int, int, int]) -> dict:
    """One search of one scene; ``top`` 0 takes the policy's own choices."""
    condition, seed, count, index, top, depth, budget = job
    scene = get_condition(condition).scene(count, scene_seed(seed, count, index))
    policy = Endgame()
    policy.reset(ExactPerception())
    steps = 0
    while steps < 10 and visible_fraction(scene) < SUCCESS:
        obs = render(scene).without_truth()
        views, actions = policy.feasible(obs)
        choice = policy.choose(obs, None, actions, views) if actions else None
        if choice is None:
            break
        if top > 0:
            best = math.inf
            for a in [choice] + policy.last_offered[:top]:
                after, _ = push(scene, None, a.direction, a.distance, start=a.start)
                cost = to_go(after, depth, budget)
                if cost < best:
                    best, pick = cost, a
            choice = pick if best < math.inf else choice
        policy.remember(choice, views)
        scene, _ = push(scene, None, choice.direction, choice.distance, start=choice.start)
        steps += 1
    return {"count": count, "top": top, "found": visible_fraction(scene) >= SUCCESS,
            "pushes": steps}


def main(argv: list[str] | None = None) -> int:
    """Run the analysis and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--condition", default="paper", help="named condition (default paper)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 13],
                    help="root seeds (default 7 13, design seeds)")
    ap.add_argument("--counts", type=int, nargs="+", default=[6, 8])
    ap.add_argument("--scenes", type=int, default=50, help="scenes per seed and count")
    ap.add_argument("--top", type=int, default=6,
                    help="pushes of the policy's order the oracle picks among (default 6)")
    ap.add_argument("--depth", type=int, default=3, help="oracle's longest sequence (default 3)")
    ap.add_argument("--budget", type=int, default=3000,
                    help="oracle's simulated pushes per state (default 3000)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    if args.top < 1 or args.scenes < 1:
        ap.error("--top and --scenes must be at least 1")
    try:
        get_condition(args.condition)
    except ValueError as exc:
        ap.error(str(exc))
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    jobs = [(args.condition, s, c, i, top, args.depth, args.budget)
            for top in (0, args.top) for s in args.seeds for c in args.counts
            for i in range(args.scenes)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        out = list(tqdm(ex.map(searched, jobs, chunksize=2), total=len(jobs), unit="search"))
    print(f"{len(jobs)} searches in {time.perf_counter() - t0:.0f} s")
    print()
    print("| occluders | choice | found | pushes (found, mean) |")
    print("|---|---|---|---|")
    for c in [*args.counts, None]:
        label = "all" if c is None else c
        for top, name in ((0, "the policy's"),
                          (args.top, f"the oracle's among its top {args.top}")):
            rows = [r for r in out if r["top"] == top and (c is None or r["count"] == c)]
            found = [r["pushes"] for r in rows if r["found"]]
            mean = f"{statistics.fmean(found):.2f}" if found else "-"
            print(f"| {label} | {name} | {len(found)} of {len(rows)} | {mean} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
