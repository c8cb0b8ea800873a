"""What the bare-shelf zeroing costs: occupancy and decision time with it off and on, same states.

Run from the repository root::

    python benchmarks/bare_shelf_speed.py                 # 12 scenes, 3 rounds
    python benchmarks/bare_shelf_speed.py --policies dar der-2 --rounds 5

``benchmarks/speed_search.py`` times whole searches, whose decisions differ once the zeroing
changes a choice, and a machine shared with other work makes two runs minutes apart differ
by more than the zeroing costs. Here both variants decide on the same states: the first
observation of each 8-occluder scene (the speed benchmark's, seeds 2000 onward), one call
each, alternating off and on, ``--rounds`` times. Reported: the median per variant and the
median over states of the on / off ratio.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import numpy as np
from speed_search import machine

from laxray import generate_scene, render
from laxray.perception.belief import ExactPerception
from laxray.perception.occupancy import ExactOccupancy
from laxray.policy import make_policy


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=12, help="8-occluder scenes (default 12)")
    ap.add_argument("--seed", type=int, default=2000, help="first scene seed")
    ap.add_argument("--rounds", type=int, default=3, help="alternations per state (default 3)")
    ap.add_argument("--policies", nargs="+", default=["dar", "der-1", "der-2", "der-3"])
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    variants = {"off": ExactPerception(ExactOccupancy(bare_shelf=False)),
                "on": ExactPerception(ExactOccupancy())}
    observations = [render(generate_scene(8, args.seed + k)).without_truth()
                    for k in range(args.scenes)]
    beliefs = {k: [p.update(o) for o in observations] for k, p in variants.items()}

    def occupancy(name: str, i: int) -> float:
        t = time.perf_counter()
        variants[name].occupancy(observations[i])
        return time.perf_counter() - t

    def decision(policy: str, name: str, i: int) -> float:
        pol = make_policy(policy)
        pol.reset(variants[name])
        t = time.perf_counter()
        pol.decide(observations[i], beliefs[name][i])
        return time.perf_counter() - t

    jobs = [("exact occupancy per observation", occupancy, 50)]
    jobs += [(f"decision {p}", lambda n, i, p=p: decision(p, n, i), 1) for p in args.policies]
    for name in variants:  # warm-up: compile, build the pose table
        occupancy(name, 0)
        for p in args.policies:
            decision(p, name, 0)
    print(f"\n{args.scenes} states, {args.rounds} rounds, off and on alternating\n")
    print("| measurement | zeroing off: median | on: median | on / off (median over states) |")
    print("|---|---|---|---|")
    for label, fn, repeat in jobs:
        times: dict[str, list[list[float]]] = {k: [[] for _ in observations] for k in variants}
        for _ in range(args.rounds):
            for i in range(len(observations)):
                for name in variants:
                    times[name][i] += [fn(name, i) for _ in range(repeat)]
        med = {k: np.array([np.median(t) for t in v]) for k, v in times.items()}
        ratio = float(np.median(med["on"] / med["off"]))
        print(f"| {label} | {1e3 * np.median(med['off']):.2f} ms | "
              f"{1e3 * np.median(med['on']):.2f} ms | {ratio:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
