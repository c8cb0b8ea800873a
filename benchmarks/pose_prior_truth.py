"""How much the target-pose prior knows: the true pose's weight against the pose set's.

``laxray.policy.pose_prior.pose_weights`` weighs each pose REVEAL's views allow by the chance
that no seen body reaches back to it. On the first frame of each design scene this script
takes the surviving grid pose nearest the true one (floor distance plus 5 cm per radian of
yaw) and prints how often its weight is above the surviving poses' mean, and the geometric
mean of the ratio. Run from the repository root::

    python benchmarks/pose_prior_truth.py --conditions paper held-out-shapes

It reads the true scene only to score the prior, as the truth-prediction diagnostic does, and
renders the noiseless frame (a condition's sensor model is not applied).
"""

from __future__ import annotations

import argparse
import shlex
import sys

import numpy as np
from speed_search import machine

from laxray.bench.conditions import CONDITIONS, get_condition
from laxray.bench.runner import scene_seed
from laxray.perception.belief import ExactPerception
from laxray.policy.actions import body_views
from laxray.policy.pose_prior import pose_weights
from laxray.policy.reveal import Reveal
from laxray.render import render


def ratios(condition: str, seeds: list[int], counts: list[int], scenes: int,
           depth: tuple[float, float], floor: float) -> np.ndarray:
    """``log(w_true / mean w)`` on the first frame of every design scene."""
    cond = get_condition(condition)
    out = []
    for seed in seeds:
        for n in counts:
            for i in range(scenes):
                scene = cond.scene(n, scene_seed(seed, n, i))
                obs = render(scene).without_truth()
                pol = Reveal()
                pol.reset(ExactPerception())
                table, poses = pol.surviving(obs)
                if len(poses) == 0:
                    continue
                w = pose_weights(table.poses[poses], obs.target_size, body_views(obs),
                                 depth, floor)
                t, p = scene.target, table.poses[poses]
                dyaw = np.abs((p[:, 2] - t.yaw + np.pi / 2) % np.pi - np.pi / 2)
                k = int(np.argmin(np.hypot(p[:, 0] - t.center[0], p[:, 1] - t.center[1])
                                  + 0.05 * dyaw))
                out.append(np.log(w[k] / w.mean()))
    return np.array(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--conditions", nargs="+", default=["paper"],
                    choices=sorted(c for c in CONDITIONS if c != "mujoco"))
    ap.add_argument("--seeds", nargs="+", type=int, default=[7, 13])
    ap.add_argument("--counts", nargs="+", type=int, default=[6, 8])
    ap.add_argument("--scenes", type=int, default=25)
    ap.add_argument("--depth", nargs=2, type=float, default=[0.7, 1.3])
    ap.add_argument("--floor", type=float, default=0.1)
    a = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print("command: python benchmarks/pose_prior_truth.py "
          + " ".join(shlex.quote(x) for x in (argv if argv is not None else sys.argv[1:])))
    print(f"root seeds {a.seeds}; counts {a.counts}; {a.scenes} scenes each; "
          f"depth factor {a.depth}; floor {a.floor}\n")
    print("| condition | scenes | true pose above the mean | geometric mean of w_true / mean w |")
    print("|---|---|---|---|")
    for c in a.conditions:
        r = ratios(c, a.seeds, a.counts, a.scenes, (a.depth[0], a.depth[1]), a.floor)
        print(f"| {c} | {len(r)} | {(r > 0).mean():.0%} | {np.exp(r.mean()):.2f} |")


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:
        sys.exit(130)
