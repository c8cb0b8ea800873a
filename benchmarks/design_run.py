"""What the analyses run on design scenes (never root seed 0) share: their arguments, their
header, and scenes with the target moved."""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace

import numpy as np
from speed_search import machine

from laxray.bench.conditions import get_condition
from laxray.scene import Scene
from laxray.sim.generate import MIN_GAP


def design_arguments(ap: argparse.ArgumentParser, counts: list[int]) -> None:
    """``--condition``, ``--seeds``, ``--counts`` (default ``counts``), ``--scenes``,
    ``--workers``."""
    ap.add_argument("--condition", default="paper")
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 13])
    ap.add_argument("--counts", type=int, nargs="+", default=counts)
    ap.add_argument("--scenes", type=int, default=50)
    ap.add_argument("--workers", type=int, default=1)


def design_header(ap: argparse.ArgumentParser, args: argparse.Namespace,
                  noise: bool = True) -> None:
    """Refuse the benchmark's root seed 0, an unknown condition, one in another world than
    FOSS and (without ``noise``) one with a sensor model; then print the machine and the
    command."""
    if 0 in args.seeds:
        ap.error("root seed 0 is the reported one: analyse on design seeds")
    try:
        cond = get_condition(args.condition)
    except ValueError as e:
        ap.error(str(e))
    if cond.world:
        ap.error(f"condition {cond.name!r} is judged in another world; this analysis runs "
                 "in FOSS only")
    if cond.noise and not noise:
        ap.error(f"condition {cond.name!r} has a sensor model; this analysis takes noiseless "
                 "conditions only")
    print(f"machine: {machine()}")
    print("command: python " + " ".join(shlex.quote(a) for a in sys.argv))


def target_at(truth: Scene, pose: np.ndarray) -> Scene | None:
    """``truth`` with its target moved to ``pose`` ``(x, y, yaw)``; None where the target
    would come nearer a body than the generator lets two bodies be (:data:`MIN_GAP`)."""
    target = truth.target
    moved = replace(target, center=(float(pose[0]), float(pose[1])), yaw=float(pose[2]))
    if any(moved.shape.gap(b.shape) < MIN_GAP for b in truth.bodies if b.id != target.id):
        return None
    bodies = tuple(moved if b.id == target.id else b for b in truth.bodies)
    return Scene(truth.shelf, truth.camera, bodies, truth.target_id)
