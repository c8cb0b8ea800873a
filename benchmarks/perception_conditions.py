"""The learned occupancy's IoU against exact occupancy, per benchmark condition.

Run from the repository root::

    python benchmarks/perception_conditions.py                    # 20 scenes per condition
    python benchmarks/perception_conditions.py --scenes 100 --conditions paper hard

For each condition (:mod:`laxray.bench.conditions`; default every one but ``mujoco``), scene
``i`` has ``(2, 4, 6, 8)[i % 4]`` occluders and the generator seed
``laxray.bench.scene_seed(ROOT, count, i)`` with ``ROOT = 1000`` (a root seed the benchmark
does not use by default), drawn with the condition's generator options. Its first frame (the
world's own: FOSS's renderer, or MuJoCo's for ``mujoco``) gives the label, the exact
occupancy of the noiseless frame (pose enumeration, as ``laxray dataset`` labels its images);
the network (the shipped weights, or ``--weights``) sees what the condition's robot sees: the
noiseless frame, or for ``primesense`` and ``hard`` the frame through the PrimeSense-like
sensor model with its segmentation and target mask recomputed from the noisy depth and colour
(as the search does). Metrics are ``laxray.learn.train.metrics`` (as ``laxray evaluate``):
IoU of the peak-1 maps binarised at 0.1 (and at 0.5), soft IoU, per-pixel accuracy, averaged
over the condition's scenes. The last column is exact perception's IoU from the same frame
the network sees (pose enumeration with the label's settings, the bare shelf not zeroed: about
1 for a noiseless frame, the label's own): what the frame still tells without a network.
Needs torch.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import numpy as np

from laxray.bench import scene_seed
from laxray.bench.conditions import CONDITIONS, SUITE_CONDITIONS, get_condition
from laxray.learn.train import metrics
from laxray.perception.belief import ExactPerception
from laxray.perception.frame import robot_view
from laxray.perception.learned import LearnedOccupancy
from laxray.perception.occupancy import ExactOccupancy
from laxray.robot.sensor import PRIMESENSE
from laxray.sim.world import make_world, parse_world_spec

ROOT = 1000
COUNTS = (2, 4, 6, 8)


def condition_metrics(name: str, scenes: int, net: LearnedOccupancy,
                      fill: bool = True) -> dict[str, float]:
    """Mean metrics of the network against exact occupancy over ``scenes`` scenes of
    condition ``name`` (``fill=False``: a noisy frame's missing readings left unfilled)."""
    cond = get_condition(name)
    world_name, options = parse_world_spec(cond.world)
    world = make_world(world_name, **options)
    exact = ExactOccupancy()
    # the label's own kind (bare-shelf pixels not zeroed, as laxray dataset labels its images)
    robot_exact = ExactPerception(ExactOccupancy(bare_shelf=False), allow_missing=True)
    per: dict[str, list[float]] = {}
    t0 = time.perf_counter()
    try:
        for i in range(scenes):
            count = COUNTS[i % len(COUNTS)]
            seed = scene_seed(ROOT, count, i)
            world.reset(cond.scene(count, seed), seed=seed)
            obs = world.observe()
            seen = obs.without_truth()
            table = exact.table(seen)
            label = table.occupancy(exact.consistency(seen, table).keep)
            if cond.noise:
                rng = np.random.default_rng([seed, 7])
                seen = robot_view(PRIMESENSE.apply_to_observation(obs, rng),
                                  PRIMESENSE.effective_sigma, fill=fill)
            pred = net.maps(seen.depth[None], seen.target_mask[None], seen.target_size)
            truth = np.asarray(label, dtype=float)[None]
            for k, v in metrics(pred, truth).items():
                per.setdefault(k, []).append(float(v[0]))
            # exact perception from the same frame: what the frame itself still tells
            p = np.asarray(robot_exact.update(seen).p, dtype=float)[None]
            per.setdefault("exact_iou", []).append(float(metrics(p, truth)["iou"][0]))
    finally:
        world.close()
    out = {k: float(np.mean(v)) for k, v in per.items()}
    out["seconds"] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=20, help="scenes per condition (default 20)")
    ap.add_argument("--conditions", nargs="+", default=list(SUITE_CONDITIONS),
                    choices=list(CONDITIONS), metavar="NAME",
                    help="conditions (default: every one but mujoco)")
    ap.add_argument("--weights", default=None, help="network weights (default: the shipped)")
    ap.add_argument("--no-fill", action="store_true",
                    help="leave a noisy frame's missing readings unfilled (as before "
                         "laxray.perception.fill)")
    args = ap.parse_args(argv)
    net = LearnedOccupancy(args.weights)
    print(f"command: python benchmarks/perception_conditions.py "
          f"{shlex.join(sys.argv[1:] if argv is None else argv)}".rstrip())
    print(f"weights: {net.weights.name}; {args.scenes} scenes per condition, root seed {ROOT}, "
          f"occluders {'/'.join(map(str, COUNTS))} in turn\n")
    print("| condition | IoU | IoU@0.5 | soft IoU | accuracy | exact's IoU | seconds |")
    print("|---|---|---|---|---|---|---|")
    for name in args.conditions:
        m = condition_metrics(name, args.scenes, net, fill=not args.no_fill)
        print(f"| {name} | {m['iou']:.3f} | {m['iou50']:.3f} | {m['soft_iou']:.3f} | "
              f"{m['accuracy']:.3f} | {m['exact_iou']:.3f} | {m['seconds']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
