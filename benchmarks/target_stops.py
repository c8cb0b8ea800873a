"""How often a push runs into the hidden target, and whether the search is lost by it.

    python benchmarks/target_stops.py --condition held-out-shapes --seeds 601 602 603 604 \
        --counts 8 --scenes 50 --workers 2

Each scene of the condition is searched with the policy (FOSS, 10 pushes, success at 90 %
visible). Every push's record says what stopped it (the world's outcome, for the record: the
policy is never told). For each search that failed after a push stopped by the target, the
pushes are replayed in FOSS up to that first stop and the oracle (``laxray.sim.planner.plan``,
at most 3 pushes, 4,000 simulated per state) is asked whether a way to reveal the target
was still open after it. A search whose first stop closed every way was lost by that push;
one with a way left was lost later, with the stop's evidence (the target stands where the
pushed body stopped) unused. The script reads the true scene: it is an analysis, not a policy.
Design seeds only (root seed 0 is refused).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

from design_run import design_arguments, design_header

from laxray.bench import scene_seed
from laxray.bench.conditions import get_condition
from laxray.policy.base import make_policy
from laxray.search import search
from laxray.sim.physics import STOP_TARGET, push
from laxray.sim.planner import plan


def one(task: tuple[str, str, int, int, int]) -> dict:
    """Search one scene; for a failure after a target stop, whether a way stayed open."""
    condition, policy, root, count, index = task
    seed = scene_seed(root, count, index)
    scene = get_condition(condition).scene(count, seed)
    ep = search(scene, make_policy(policy), "exact", 10, 0.9, world_seed=seed)
    stops = [r.stopped_by for r in ep.records]
    first = next((k for k, s in enumerate(stops) if s == STOP_TARGET), None)
    way = None
    if not ep.success and first is not None:
        s = scene
        for act in ep.actions[: first + 1]:
            s, _ = push(s, None, act["direction"], act["distance"], start=tuple(act["start"]))
        way = plan(s, max_depth=3, budget=4000) is not None
    return {"found": ep.success, "steps": ep.steps, "first": first, "last": len(stops) - 1,
            "way": way}


def _mean(rows: list[dict]) -> float:
    return sum(o["steps"] for o in rows) / len(rows) if rows else float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    design_arguments(ap, [8])
    ap.add_argument("--policy", default="endgame")
    args = ap.parse_args(argv)
    design_header(ap, args, noise=False)
    tasks = [(args.condition, args.policy, r, c, i) for r in args.seeds for c in args.counts
             for i in range(args.scenes)]
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        out = list(pool.map(one, tasks, chunksize=4))
    early = [o for o in out if o["first"] is not None and o["first"] < o["last"]]
    failed = [o for o in out if not o["found"]]
    after = [o for o in failed if o["first"] is not None]
    early_found = [o for o in early if o["found"]]
    rest_found = [o for o in out if o["found"] and o not in early]
    print(f"condition {args.condition}; policy {args.policy}; root seeds {args.seeds}; "
          f"counts {args.counts}; {args.scenes} scenes each\n")
    print("| | searches |")
    print("|---|---|")
    print(f"| searched | {len(out)} |")
    print(f"| found | {len(out) - len(failed)} |")
    print(f"| with a push stopped by the target before their last push | {len(early)} |")
    print(f"| of those, failed | {sum(not o['found'] for o in early)} |")
    print(f"| failed after a push stopped by the target | {len(after)} |")
    print(f"| of those, a way still open after that first stop | "
          f"{sum(bool(o['way']) for o in after)} |")
    print(f"\nPushes of the searches found: {_mean(early_found):.2f} with a target stop "
          f"before the last push, {_mean(rest_found):.2f} without.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
