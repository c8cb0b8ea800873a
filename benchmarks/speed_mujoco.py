"""Speed of the MuJoCo world: one push (with settling) plus the next frame, on one core.

Run from the repository root (needs MuJoCo: ``pip install -e '.[mujoco]'``; headless machines
render through EGL, ``MUJOCO_GL=egl``, the default the world sets)::

    python benchmarks/speed_mujoco.py              # 12 scenes, every feasible push
    python benchmarks/speed_mujoco.py --scenes 4   # quicker
    python benchmarks/speed_mujoco.py --cores 0    # do not pin the process to one core

The pushes are the ones a policy would choose from: every feasible push of a seen occluder,
left and right (:func:`laxray.policy.actions.candidates` on the scene's first frame), up to
0.3 m long, on 8-occluder scenes (even seeds the paper's occluders, odd seeds the held-out set
with prisms). Each sample starts from a fresh :meth:`MujocoWorld.reset` (not timed) and times
``execute(path)`` (the blade's whole path, the push simulated, the bodies let come to rest) and
the ``observe()`` after it. The process is pinned to one core (``os.sched_setaffinity``) before
MuJoCo or the GL driver start any thread, so a software GL (Mesa llvmpipe) renders on that core
too. Target from the project's issues: median <= 100 ms.
"""

from __future__ import annotations

import argparse
import collections
import os
import shlex
import sys
import time

import numpy as np
from speed_search import machine

TARGET_MS = 100.0


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures; exit status 1 when the target is missed."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=12, help="8-occluder scenes (default 12)")
    ap.add_argument("--seed", type=int, default=0, help="first scene seed (default 0)")
    ap.add_argument("--cores", type=int, default=1,
                    help="pin to this many cores (default 1; 0: leave the affinity alone)")
    args = ap.parse_args(argv)
    if args.cores > 0 and hasattr(os, "sched_setaffinity"):
        usable = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, set(usable[:args.cores]))
        os.environ.setdefault("LP_NUM_THREADS", str(args.cores))  # Mesa llvmpipe's threads

    from laxray.motion import blade_path
    from laxray.policy.actions import candidates
    from laxray.render import render
    from laxray.sim.generate import HELD_OUT_OCCLUDERS, generate_scene
    from laxray.sim.mujoco import MujocoWorld

    world = MujocoWorld()
    import mujoco

    pinned = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(f"machine: {machine()}, mujoco {mujoco.__version__}, MUJOCO_GL="
          f"{os.environ.get('MUJOCO_GL')}, running on cores {pinned}")
    print(f"command: python {shlex.join(sys.argv)}")
    p = world.params
    print(f"world: timestep {p.timestep * 1e3:.1f} ms, blade speed {p.speed} m/s, accel "
          f"{p.accel} m/s^2, force limit {p.force_limit} N, sleep {p.sleep}")
    total, sim, frame, lengths = [], [], [], []
    ended: collections.Counter[str] = collections.Counter()
    for k in range(args.scenes):
        seed = args.seed + k
        scene = generate_scene(8, seed=seed, occluders=HELD_OUT_OCCLUDERS if seed % 2 else None)
        for a in candidates(render(scene)):
            path = blade_path(a.start, a.direction, a.distance, mid_height=0.025)
            world.reset(scene, seed=seed)
            t0 = time.perf_counter()
            out = world.execute(path)
            t1 = time.perf_counter()
            world.observe()
            t2 = time.perf_counter()
            total.append(t2 - t0)
            sim.append(t1 - t0)
            frame.append(t2 - t1)
            lengths.append(a.distance)
            ended[out.stopped_by] += 1
    world.close()
    if not total:
        print("no feasible push in these scenes")
        return 1
    ms = 1e3 * np.array(total)
    print(f"pushes: {len(ms)} over {args.scenes} scenes, {min(lengths):.3f} to "
          f"{max(lengths):.3f} m (median {np.median(lengths):.3f} m); ended "
          + ", ".join(f"{k} {v}" for k, v in sorted(ended.items())))
    print("\n| measurement | median ms | p90 ms | target |")
    print("|---|---|---|---|")
    verdict = "PASS" if np.median(ms) <= TARGET_MS else "FAIL"
    print(f"| push + settle + next frame | {np.median(ms):.1f} | {np.percentile(ms, 90):.1f} | "
          f"<= {TARGET_MS:.0f} ms: {verdict} |")
    print(f"| push + settle (execute) | {1e3 * np.median(sim):.1f} | "
          f"{1e3 * np.percentile(sim, 90):.1f} | |")
    print(f"| frame (observe) | {1e3 * np.median(frame):.1f} | "
          f"{1e3 * np.percentile(frame, 90):.1f} | |")
    long = ms[np.array(lengths) >= 0.25]
    if long.size:
        print(f"| pushes of 0.25 m or more ({long.size}) | {np.median(long):.1f} | "
              f"{np.percentile(long, 90):.1f} | |")
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    raise SystemExit(main())
