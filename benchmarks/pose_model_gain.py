"""How much the learned pose weights tell about where the target is, per condition.

For every decision of ``reveal``'s searches on the given scenes (``laxray.learn.pose``: the
frames the pose model is fitted on, here on scenes it was not fitted on), the log of the
probability the weights give the poses at the true target, over the share of the surviving
poses those are (0: no better than equal weights; 1: e times better). Printed for the shipped
pose model (or ``--model``, a file ``laxray train-pose`` wrote) and for the hand-built prior
``laxray.policy.pose_prior.pose_weights`` (the feature ``prior`` alone, with weight 1 on its
log), and the share of frames in which the poses at the true target weigh more than the
surviving poses do on the mean. ``--place`` takes the shipped model that also reads where each
pose stands (``weights/pose-place.json``, which ``endgame-poses`` uses).

    python benchmarks/pose_model_gain.py --conditions paper held-out-shapes aspect-4:1 \
        camera-jitter --seeds 7 13 --scenes 25 --workers 2
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import numpy as np
from speed_search import machine

from laxray.learn.pose import PoseSpec, log_gain, pose_data
from laxray.policy.pose_model import FEATURES, PoseModel, shipped_pose_model


def columns(model: PoseModel, frames: list) -> list:
    """The frames (of every feature, ``ALL_FEATURES``) with the columns ``model`` reads:
    :data:`FEATURES` are the first of them."""
    k = len(model.features)
    return [(x[:, :k], m) for x, m in frames]


def above_mean(model: PoseModel, frames: list) -> float:
    """Share of frames whose poses at the true target weigh more than the mean pose."""
    out = []
    for x, m in columns(model, frames):
        w = model.relative_weights(x)
        out.append(w[m].mean() > w.mean())
    return float(np.mean(out))


def main(argv: list[str] | None = None) -> int:
    """Print one row per condition."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditions", nargs="+", default=["paper", "held-out-shapes"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 13])
    ap.add_argument("--counts", type=int, nargs="+", default=[2, 4, 6, 8])
    ap.add_argument("--scenes", type=int, default=25)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--model", metavar="FILE.json",
                    help="a pose model written by laxray train-pose (default: the shipped one)")
    ap.add_argument("--place", action="store_true",
                    help="the shipped model that also reads where each pose stands "
                         "(weights/pose-place.json)")
    args = ap.parse_args(argv)
    try:
        model = (PoseModel.load(args.model) if args.model
                 else shipped_pose_model(place=args.place))
    except (OSError, ValueError) as e:
        ap.error(f"--model: {e}")
    n = len(FEATURES)
    prior = PoseModel(np.zeros(n), np.ones(n), np.eye(n)[0], FEATURES)
    print(f"machine: {machine()}")
    print("command: python benchmarks/pose_model_gain.py " + shlex.join(sys.argv[1:]))
    print(f"scenes: root seeds {args.seeds}, counts {args.counts}, {args.scenes} each; "
          f"every decision of reveal's searches (FOSS); model "
          f"{args.model or ('shipped, place' if args.place else 'shipped')}\n")
    print("| condition | frames | learned: log gain | above the mean | prior: log gain "
          "| above the mean | s |")
    print("|---|---|---|---|---|---|---|")
    for cond in args.conditions:
        t0 = time.perf_counter()
        spec = PoseSpec(tuple(args.seeds), tuple(args.counts), args.scenes,
                        conditions=(cond,), place=True)
        frames, _ = pose_data(spec, args.workers)
        frames = [(x, m) for x, m in frames if m.any()]
        print(f"| {cond} | {len(frames)} | {log_gain(model, columns(model, frames)):.3f} | "
              f"{above_mean(model, frames):.0%} | {log_gain(prior, columns(prior, frames)):.3f} | "
              f"{above_mean(prior, frames):.0%} | {time.perf_counter() - t0:.0f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
