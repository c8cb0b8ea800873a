"""What the floor below the seen points says: poses ruled out, and whether the truth ever is.

Run from the repository root (not on root seed 0, the reported one)::

    python benchmarks/solid_poses.py --conditions paper held-out-shapes primesense \
        --seeds 801 --counts 8 --scenes 30

For each scene's first frame (with the condition's sensor model, as the benchmark makes it),
``reveal``'s surviving poses are counted with and without ``solid``
(:func:`laxray.policy.solid.inside_seen`: no target over a seen body point), and the true
target pose is tested against the same points (it should never be over one). Then each seen
body is taken out of the true scene and the frame rendered again: at the pixels it leaves,
what the columns of the other bodies say is there (:class:`laxray.policy.solid.Columns`, the
``solid_fill`` prediction) is compared with what the camera then sees (noiseless conditions
only). This is an analysis, not a benchmark: it reads the true scene.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
import time

import numpy as np
from speed_search import machine

from laxray import render
from laxray.bench import scene_seed
from laxray.bench.conditions import get_condition
from laxray.perception.belief import ExactPerception
from laxray.perception.frame import robot_view
from laxray.policy.actions import body_views
from laxray.policy.reveal import Reveal
from laxray.policy.solid import Columns, floor_points, inside_seen
from laxray.robot.sensor import sensor_model


def first_frame(cond, scene, seed: int):
    """The first frame the policy gets (the sensor's, as ``laxray.search`` makes it)."""
    obs = render(scene)
    if not cond.noise:
        return obs.without_truth()
    noise = sensor_model(cond.noise)
    rng = np.random.default_rng([int(seed), 7])
    return robot_view(noise.apply_to_observation(obs, rng), noise.effective_sigma)


def column_errors(scene, obs) -> np.ndarray:
    """True depth less the column depth at every column pixel a removed body leaves."""
    views = body_views(obs)
    cols = Columns(obs, views)
    out = []
    for v in views:
        fill = cols.fill({v.label}).ravel()[v.pixels]
        rest = dataclasses.replace(scene, bodies=tuple(b for b in scene.bodies
                                                       if b.id != v.label))
        truth = render(rest).depth.ravel()[v.pixels]
        ok = np.isfinite(fill)
        out.append(truth[ok] - fill[ok])
    return np.concatenate(out) if out else np.zeros(0)


def main(argv: list[str] | None = None) -> int:
    """Run the analysis and print a table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditions", nargs="+", default=["paper", "held-out-shapes"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[801])
    ap.add_argument("--counts", type=int, nargs="+", default=[8])
    ap.add_argument("--scenes", type=int, default=30, help="scenes per seed and count")
    ap.add_argument("--margin", type=float, default=0.005, help="solid_margin, metres")
    ap.add_argument("--support", type=int, default=1, help="solid_support (default 1)")
    args = ap.parse_args(argv)
    if 0 in args.seeds:
        ap.error("root seed 0 is the reported one: analyse others")
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    print("\n| condition | scenes | poses alive at the first view | of them over a seen body "
          "point | true pose over one | column pixels | deeper than the column by > 5 mm / "
          "> 1 cm | most | s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.conditions:
        cond = get_condition(name)
        t0 = time.perf_counter()
        n = alive = ruled = truth = 0
        errs = []
        for root in args.seeds:
            for c in args.counts:
                for i in range(args.scenes):
                    seed = scene_seed(root, c, i)
                    scene = cond.scene(c, seed)
                    obs = first_frame(cond, scene, seed)
                    pol = Reveal()
                    pol.reset(ExactPerception(allow_missing=bool(cond.noise)))
                    table, poses = pol.surviving(obs)
                    pts = floor_points(body_views(obs), support=args.support)
                    size = obs.target_size
                    ruled += int(inside_seen(table.poses, poses, size, pts, args.margin).sum())
                    alive += len(poses)
                    t = scene.target
                    pose = np.array([[t.center[0], t.center[1], t.yaw]])
                    truth += int(inside_seen(pose, np.arange(1), size, pts, args.margin)[0])
                    n += 1
                    if not cond.noise:
                        errs.append(column_errors(scene, obs))
        e = np.concatenate(errs) if errs else np.zeros(0)
        cols = (f"{len(e):,} | {100 * (e > 0.005).mean():.2f} / {100 * (e > 0.01).mean():.2f} %"
                f" | {1000 * e.max():.0f} mm") if len(e) else "- | - | -"
        share = 100 * ruled / alive if alive else 0.0
        print(f"| {name} | {n} | {alive:,} | {ruled:,} ({share:.0f} %) | {truth} | {cols} | "
              f"{time.perf_counter() - t0:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
