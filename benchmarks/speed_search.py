"""Speed of perception and of each policy's decision, on 8-occluder 256 x 256 scenes.

Run from the repository root::

    python benchmarks/speed_search.py             # 12 scenes
    python benchmarks/speed_search.py --scenes 30

Exact occupancy is timed on the first observation of each scene (the pose table is built once
per camera and cached, and its build is reported apart). Decision times are the median over
every decision of full searches (at most 10 pushes) with each policy on the same scenes; the
longest decision is printed with each policy's wall time.
Targets from the project's issues: occupancy <= 5 ms; median decision DAR <= 20 ms,
DER-1 <= 50 ms, DER-2 <= 0.3 s, DER-3 <= 2 s, REVEAL <= 1 s, ENDGAME (the default) <= 0.5 s
with its longest decision <= 3 s (issue 16).
"""

from __future__ import annotations

import argparse
import platform
import shlex
import sys
import time

import numpy as np

from laxray import generate_scene, render
from laxray.perception.belief import ExactPerception
from laxray.perception.occupancy import ExactOccupancy, pose_table
from laxray.search import search

TARGETS = {"occupancy": 0.005, "uniform": 0.020, "dar": 0.020, "der-1": 0.050, "der-2": 0.3,
           "der-3": 2.0, "reveal": 1.0, "endgame": 0.5}


def machine() -> str:
    """CPU model and core count."""
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import os

    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=12, help="8-occluder scenes (default 12)")
    ap.add_argument("--seed", type=int, default=2000, help="first scene seed")
    ap.add_argument("--policies", nargs="+", default=["uniform", "dar", "der-1", "der-2",
                                                      "der-3", "reveal"])
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    scenes = [generate_scene(8, args.seed + k) for k in range(args.scenes)]

    # warm-up: compile (or load) kernels, build the pose table
    obs0 = render(scenes[0]).without_truth()
    t0 = time.perf_counter()
    pose_table(obs0.camera, obs0.shelf, obs0.target_size)
    build = time.perf_counter() - t0
    occ = ExactOccupancy()
    perc = ExactPerception()
    perc.update(obs0)
    search(scenes[0], "der-1", max_steps=1)

    times = []
    for s in scenes:
        obs = render(s).without_truth()
        for _ in range(5):
            t = time.perf_counter()
            occ(obs)
            times.append(time.perf_counter() - t)
    rows = [("exact occupancy per observation", np.median(times), TARGETS["occupancy"])]
    upd = []
    for s in scenes:
        obs = render(s).without_truth()
        for _ in range(5):
            t = time.perf_counter()
            perc.update(obs)
            upd.append(time.perf_counter() - t)
    rows.append(("perception update (occupancy + fusion)", np.median(upd), None))
    results = {}
    for pol in args.policies:
        dts, wins, steps = [], 0, []
        t = time.perf_counter()
        for s in scenes:
            ep = search(s, pol)
            dts += ep.decision_times
            wins += ep.success
            steps.append(ep.steps)
        results[pol] = (time.perf_counter() - t, wins, np.mean(steps),
                        float(np.max(dts)) if dts else float("nan"))
        rows.append((f"decision {pol} (median over {len(dts)})",
                     float(np.median(dts)) if dts else float("nan"), TARGETS.get(pol)))
    print(f"pose table build (1792 poses, once per camera): {build * 1e3:.0f} ms")
    print()
    print("| measurement | median | target | result |")
    print("|---|---|---|---|")
    for name, v, target in rows:
        res = "-" if target is None else ("PASS" if v <= target else "FAIL")
        tgt = "-" if target is None else f"<= {target * 1e3:g} ms"
        print(f"| {name} | {v * 1e3:.2f} ms | {tgt} | {res} |")
    print()
    print("| policy | wall time for the scenes | successes | mean pushes | longest decision |")
    print("|---|---|---|---|---|")
    for pol, (wall, wins, steps, longest) in results.items():
        print(f"| {pol} | {wall:.1f} s | {wins}/{len(scenes)} | {steps:.2f} | "
              f"{longest * 1e3:.0f} ms |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
