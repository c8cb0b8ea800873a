"""What the policy does not know, and how much each part costs: ENDGAME scored on scenes
that know more of the truth.

``endgame`` scores its last pushes on scenes imagined from the observation
(docs/endgame.md): the seen bodies completed by a drawn depth, the target at a surviving
pose, nothing hidden. Played from the first decision on (``poses`` unbounded) that is a
planner on imagined scenes, as ``foresight`` is. This script keeps everything else and
replaces what the imagined scenes guess by the truth, one part at a time:

* ``imagined``: the policy's own scenes (nothing of the truth);
* ``true shapes``: every body as it truly is, the hidden ones too, and the target at a
  surviving pose that keeps the generator's gap (``MIN_GAP``) from every true body (its pose
  is still unknown);
* ``true target``: the imagined bodies, and the target where it truly stands;
* ``true scene``: the true scene itself, in every sample.

The gap between a row and ``imagined`` is what knowing that part would win this planner.
``--learned-poses`` plays ``posterior`` instead (the same, with the learned pose weights).
Run from the repository root (design seeds only)::

    python benchmarks/what_is_unknown.py --condition paper --seeds 7 13 --counts 6 8 \
        --scenes 50 --workers 2

This is an analysis, not a policy: it reads the true scene (the world's current state) to
build the scenes it scores on.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time

import numpy as np
from design_run import design_arguments, design_header, target_at

from laxray.bench.conditions import get_condition
from laxray.bench.runner import scene_seed
from laxray.policy.endgame import Endgame
from laxray.policy.hypotheses import Imagination
from laxray.robot.sensor import sensor_model
from laxray.search import search
from laxray.sim.world import FossWorld

KNOWS = ("imagined", "true shapes", "true target", "true scene")


class Knowing(Endgame):
    """ENDGAME whose scored scenes know part of the truth (``knows``, one of :data:`KNOWS`)."""

    def __init__(self, world: FossWorld, knows: str, **kw) -> None:
        super().__init__(**kw)
        self.world, self.knows = world, knows

    def imagine(self, obs, views, poses, weights=None, hidden_poses=None):
        if self.knows == "imagined":
            return super().imagine(obs, views, poses, weights, hidden_poses)
        truth = self.world.scene
        target = truth.target
        true_pose = np.array([[target.center[0], target.center[1], target.yaw]])
        rng = np.random.default_rng([self.seed, self._step])
        if self.knows == "true scene":
            return [truth] * self.samples
        if self.knows == "true target":
            return Imagination(obs, views, self.depth_factor).scenes(true_pose, self.samples, rng)
        # true shapes: the true bodies, the target at a surviving pose clear of all of them
        out = []
        p = None if weights is None else np.asarray(weights, float) / np.sum(weights)
        for _ in range(self.samples * 4):
            if len(out) == self.samples or len(poses) == 0:
                break
            s = target_at(truth, poses[rng.integers(len(poses)) if p is None else
                                       rng.choice(len(poses), p=p)])
            if s is not None:  # the generator's gap from every body kept
                out.append(s)
        return out


def run_one(job: tuple) -> tuple:
    condition, knows, root, count, index, kw = job
    cond = get_condition(condition)
    seed = scene_seed(root, count, index)
    scene = cond.scene(count, seed)
    world = FossWorld()
    noise = sensor_model(cond.noise) if cond.noise else None
    ep = search(scene, Knowing(world, knows, **kw), "exact", 10, 0.9, noise=noise,
                noise_seed=seed, world=world, world_seed=seed)
    return knows, count, ep.success, ep.steps


def main(argv: list[str] | None = None) -> int:
    """Run every row on the same scenes and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    design_arguments(ap, [6, 8])
    ap.add_argument("--knows", nargs="+", default=list(KNOWS), choices=KNOWS)
    ap.add_argument("--poses", type=int, default=10**9,
                    help="most surviving poses at which the scenes are used (default: always)")
    ap.add_argument("--learned-poses", action="store_true",
                    help="the pose weights of posterior (Endgame(learned_poses=True))")
    args = ap.parse_args(argv)
    design_header(ap, args)
    kw = {"poses": args.poses}
    if args.learned_poses:
        kw["learned_poses"] = True
    print(f"condition {args.condition}; root seeds {args.seeds}; counts {args.counts}; "
          f"{args.scenes} scenes each; endgame with {kw}\n")
    print("| scenes scored on | found | found at largest count | pushes (found) | s |")
    print("|---|---|---|---|---|")
    for knows in args.knows:
        jobs = [(args.condition, knows, r, n, i, kw) for r in args.seeds for n in args.counts
                for i in range(args.scenes)]
        t0 = time.perf_counter()
        if args.workers > 1:
            with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
                res = pool.map(run_one, jobs, chunksize=1)
        else:
            res = [run_one(j) for j in jobs]
        found = [r for r in res if r[2]]
        top = max(args.counts)
        at_top = [r for r in res if r[1] == top]
        pushes = np.mean([r[3] for r in found]) if found else float("nan")
        print(f"| {knows} | {len(found)} of {len(res)} | "
              f"{100 * sum(r[2] for r in at_top) / max(len(at_top), 1):.1f} % | "
              f"{pushes:.2f} | {time.perf_counter() - t0:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
