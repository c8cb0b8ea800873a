"""The ``laxray train-pose`` command: refit ``reveal``'s learned pose weights."""

from __future__ import annotations

import argparse
import math

from .common import (
    CLIError,
    add_training_run_options,
    add_training_scene_options,
    check_l2,
    check_model_out,
    run_training,
)

DEFAULT_OUT = "pose.json"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``train-pose`` to the ``laxray`` subcommands."""
    from ..learn.pose import DEFAULT_COUNTS, DEFAULT_SEEDS, PoseSpec

    d = PoseSpec()
    p = sub.add_parser(
        "train-pose", help="fit reveal's learned pose weights on FOSS searches",
        description="Search FOSS scenes with reveal; at every decision take the surviving "
                    "target poses' features (how the view hides each pose) and mark the "
                    "poses at the true target. Fits a conditional logit over each frame's "
                    "poses, prints its log gain over equal weights (in sample and "
                    "leave-one-seed-out) and writes it as JSON, for reveal's pose_model "
                    "argument. The defaults make the shipped model.")
    add_training_scene_options(
        p, DEFAULT_OUT, DEFAULT_SEEDS, DEFAULT_COUNTS, d.conditions, d.scenes,
        "FOSS ones (a sensor model's frames are the noisy ones) (default: %(default)s)")
    p.add_argument("--l2", type=float, default=1e-3, help="weight penalty (default 0.001)")
    p.add_argument("--place", action="store_true",
                   help="read where on the shelf each pose stands too (its depth and side): "
                        "the shipped pose-place.json, which endgame-poses uses")
    add_training_run_options(p)
    p.set_defaults(func=cmd_train_pose)
    return p


def cmd_train_pose(args: argparse.Namespace) -> int:
    """Search, fit, write, and say how much the model tells over equal weights."""
    import os

    from ..learn.pose import PoseSpec, train_pose

    out = check_model_out(args.out, "pose.json")
    check_l2(args.l2)
    try:
        spec = PoseSpec(tuple(args.seeds), tuple(args.counts), args.scenes,
                        conditions=tuple(args.conditions), place=args.place)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    model = run_training(
        "train-pose", len(spec.jobs()), args.no_progress,
        lambda progress, command: train_pose(
            spec, workers=args.workers or os.cpu_count() or 1, l2=args.l2, progress=progress,
            command=command))
    model.save(out)
    m = model.meta
    held = m["held_out_log_gain"]
    print(f"wrote {out}: {m['frames']} frames ({m['poses']} poses) from {len(spec.jobs())} "
          f"scenes; log gain over equal weights {m['log_gain']:.3f} in sample, "
          f"{'n/a (one seed)' if math.isnan(held) else f'{held:.3f}'} held out")
    print(f"use it: Reveal(learned_poses=True, pose_model={str(out)!r}) (laxray.policy.reveal)")
    return 0
