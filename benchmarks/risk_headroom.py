"""How much a perfect risk model could add to REVEAL: its failures, searched again with the
oracle vetting each push.

Run from the repository root::

    python benchmarks/risk_headroom.py                          # root seed 0: ~5 min
    python benchmarks/risk_headroom.py --seed 7 --counts 6 8 --scenes 100

Every scene of the benchmark's protocol (root seed ``--seed``, ``--counts`` occluders,
``--scenes`` per count, success at 90 % visible within 10 pushes, exact perception) is searched
with ``reveal``. Each failure is then searched again with REVEAL's own ranking (value less the
learned risk), except that at every step where the oracle (:func:`laxray.oracle.plan`, which
sees the true scene, at most ``--depth`` pushes) still finds a way, the first of the ``--top``
best-ranked pushes after which the oracle still finds one is taken: what a risk model that
never misjudged a lost push would choose among the pushes REVEAL considers. The count of
failures that this turns into successes bounds what a better risk model could gain.

This is an analysis, not a policy: it reads the true scene, which no policy does.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from reveal_failures import protocol_arguments
from speed_search import machine
from tqdm import tqdm

from laxray.bench import scene_seed
from laxray.oracle import plan
from laxray.perception.belief import ExactPerception
from laxray.policy.reveal import Reveal
from laxray.render import render, visible_fraction
from laxray.search import search
from laxray.sim import generate_scene
from laxray.sim.physics import push


def vetted(job: tuple[int, int, int, int, int, int]) -> dict | None:
    """For a failure of ``reveal``: whether the oracle-vetted search succeeds."""
    root, count, index, top, depth, budget = job
    scene = generate_scene(count, scene_seed(root, count, index))
    if search(scene, Reveal()).success:
        return None

    def alive(s) -> bool:  # plan() answers [] for a target already revealed
        return plan(s, max_depth=depth, budget=budget) is not None

    policy = Reveal()
    policy.reset(ExactPerception())
    vetoes = 0
    for step in range(10):
        obs = render(scene).without_truth()
        views, actions = policy.feasible(obs)
        order = policy.order(obs, *policy.surviving(obs), actions, views) if actions else []
        if not order:
            return {"count": count, "index": index, "success": False, "vetoes": vetoes}
        choice = order[0]
        if alive(scene):
            for k, a in enumerate(order[:top]):
                after, _ = push(scene, None, a.direction, a.distance, start=a.start)
                if alive(after):
                    choice, vetoes = a, vetoes + (k > 0)
                    break
        policy.remember(choice, views)
        scene, _ = push(scene, None, choice.direction, choice.distance, start=choice.start)
        if visible_fraction(scene) >= 0.9:
            return {"count": count, "index": index, "success": True, "vetoes": vetoes,
                    "steps": step + 1}
    return {"count": count, "index": index, "success": False, "vetoes": vetoes}


def main(argv: list[str] | None = None) -> int:
    """Run the analysis and print its summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    protocol_arguments(ap, budget=3000)
    ap.add_argument("--top", type=int, default=6, help="pushes vetted per step (default 6)")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    jobs = [(args.seed, c, i, args.top, args.depth, args.budget) for c in args.counts
            for i in range(args.scenes)]
    t0 = time.perf_counter()
    out = []
    with ProcessPoolExecutor(args.workers) as ex:
        for r in tqdm(ex.map(vetted, jobs, chunksize=2), total=len(jobs), unit="episode"):
            if r is not None:
                out.append(r)
    print(f"{len(jobs)} episodes in {time.perf_counter() - t0:.0f} s; {len(out)} failures")
    print()
    print("| occluders | failures | found when the oracle vets the top pushes |")
    print("|---|---|---|")
    for c in args.counts:
        f = [r for r in out if r["count"] == c]
        print(f"| {c} | {len(f)} | {sum(r['success'] for r in f)} |")
    print(f"| all | {len(out)} | {sum(r['success'] for r in out)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
