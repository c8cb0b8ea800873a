"""Why REVEAL fails in a robustness condition: each failed search replayed and classified.

Run from the repository root (design seeds only; root seed 0 is the reported one)::

    python benchmarks/condition_failures.py --conditions aspect-1:2 held-out-shapes \
        --seeds 7 13 --counts 6 8 --scenes 50

Every scene of the condition (``laxray.bench.conditions``: its generator options and its
sensor model, as :func:`laxray.bench.runner.run_task` builds them; success at 90 % visible
within 10 pushes, exact perception) is searched with ``reveal`` (or ``--policy``). Each failure
is replayed in FOSS and, before the first push and after each, the oracle
(:func:`laxray.sim.planner.plan`, which sees the true scene) looks for at most ``--depth``
pushes that reveal the target (as ``benchmarks/reveal_failures.py`` does). A failure is

* **perception** (conditions with a sensor model only): the same scene, searched from the
  noiseless frame, succeeds;
* **hopeless**: the oracle finds no way even at the start;
* **lost at push k**: the oracle had a way before push ``k`` and none after it, with what
  stopped that push in FOSS (``target``, ``wall``, ``body``, ``distance``);
* **always solvable**: the oracle had a way at every step, so the policy was stuck; split by
  how the search ended: ``no-push`` (the policy found no feasible push), ``ties`` (budget
  spent and no push ever revealed a surviving pose within the horizon: every push tied at
  value 0), ``partly-visible`` (budget spent with some of the target seen at the end) or
  ``budget`` (the rest).

This is an analysis of the policy, not a benchmark: it reads the true scene to judge each state.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections import Counter

from speed_search import machine

from laxray.bench import scene_seed
from laxray.bench.conditions import get_condition
from laxray.policy.base import make_policy
from laxray.policy.reveal import Reveal
from laxray.robot.sensor import sensor_model
from laxray.search import search
from laxray.sim.physics import push
from laxray.sim.planner import plan


class Recording(Reveal):
    """REVEAL that remembers the best value and surviving poses of each decision."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.trace: list[tuple[float, int, int]] = []

    def ranked(self, obs, table, poses, actions, views):
        out = super().ranked(obs, table, poses, actions, views)
        self.trace.append((out[0][0] if out else -1.0, len(poses), len(out)))
        return out


#: Reveal keyword arguments given with ``--set`` (e.g. ``turn_step=false``).
OPTIONS: dict = {}


def parse_option(text: str) -> tuple[str, object]:
    """``key=value`` with value an int, a float, true/false or a string."""
    key, _, value = text.partition("=")
    low = value.lower()
    if low in ("true", "false"):
        return key, low == "true"
    for kind in (int, float):
        try:
            return key, kind(value)
        except ValueError:
            pass
    return key, value


def episode(cond, count: int, seed: int, policy: str, noiseless: bool = False):
    """Search the condition's scene (with its sensor model unless ``noiseless``)."""
    scene = cond.scene(count, seed)
    noise = None if noiseless else sensor_model(cond.noise)
    pol = Recording(**OPTIONS) if policy == "reveal" else make_policy(policy, **OPTIONS)
    ep = search(scene, pol, "exact", 10, 0.9, noise=noise, noise_seed=seed, world_seed=seed)
    return scene, ep, getattr(pol, "trace", [])


def classify(cond, count: int, index: int, root: int, policy: str, depth: int,
             budget: int) -> dict | None:
    """None for a success, else the failure's class and its details."""
    seed = scene_seed(root, count, index)
    scene, ep, trace = episode(cond, count, seed, policy)
    if ep.success:
        return None
    out = {"count": count, "index": index, "root": root, "end": ep.end,
           "visible": ep.records[-1].visible_fraction if ep.records else ep.initial_visible,
           "stops": [r.stopped_by for r in ep.records], "trace": trace, "push": None,
           "stop": None}
    if cond.noise:
        _, clean, _ = episode(cond, count, seed, policy, noiseless=True)
        if clean.success:
            out["kind"] = "perception"
            return out
    ok = [plan(scene, max_depth=depth, budget=budget) is not None]
    s = scene
    for act in ep.actions:
        s, _ = push(s, None, act["direction"], act["distance"], start=tuple(act["start"]))
        ok.append(plan(s, max_depth=depth, budget=budget) is not None)
    out["solvable"] = ok
    if not ok[0]:
        out["kind"] = "hopeless"
        return out
    for k in range(1, len(ok)):
        if ok[k - 1] and not ok[k]:
            out.update(kind="lost", push=k, stop=out["stops"][k - 1])
            return out
    if ep.end == "no-action":
        out["kind"] = "stuck:no-push"
    elif trace and all(v <= 1e-12 for v, _, _ in trace):
        out["kind"] = "stuck:ties"
    elif out["visible"] > 0.0:
        out["kind"] = "stuck:partly-visible"
    else:
        out["kind"] = "stuck:budget"
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the analysis and print its summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditions", nargs="+", default=["held-out-shapes"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 13],
                    help="design root seeds (default 7 13; 0 is the reported one)")
    ap.add_argument("--counts", type=int, nargs="+", default=[6, 8])
    ap.add_argument("--scenes", type=int, default=50, help="scenes per count and seed")
    ap.add_argument("--policy", default="reveal")
    ap.add_argument("--depth", type=int, default=3, help="oracle's longest sequence")
    ap.add_argument("--budget", type=int, default=4000, help="oracle's pushes per state")
    ap.add_argument("--list", action="store_true", help="print every failure")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="options of the policy (Reveal's, or those of --policy), e.g. "
                         "turn_step=false")
    args = ap.parse_args(argv)
    OPTIONS.update(parse_option(t) for t in args.set)
    if 0 in args.seeds:
        ap.error("root seed 0 is the reported one: design on others")
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    for name in args.conditions:
        cond = get_condition(name)
        t0 = time.perf_counter()
        fails, n = [], 0
        per_count = Counter()
        for root in args.seeds:
            for c in args.counts:
                for i in range(args.scenes):
                    n += 1
                    f = classify(cond, c, i, root, args.policy, args.depth, args.budget)
                    if f is None:
                        per_count[c] += 1
                    else:
                        fails.append(f)
        dt = time.perf_counter() - t0
        per = args.scenes * len(args.seeds)
        rates = ", ".join(f"{c}: {100 * per_count[c] / per:.1f} %" for c in args.counts)
        print(f"\n## {cond.name}: {n - len(fails)}/{n} found ({rates}); {dt:.0f} s")
        kinds = Counter(f["kind"] for f in fails)
        print("classes: " + (", ".join(f"{k}: {v}" for k, v in kinds.most_common()) or "-"))
        lost = [f for f in fails if f["kind"] == "lost"]
        if lost:
            print("lost at push: " + ", ".join(
                f"{k}: {v}" for k, v in sorted(Counter(f["push"] for f in lost).items())))
            print("that push stopped by: " + ", ".join(
                f"{k}: {v}" for k, v in Counter(f["stop"] for f in lost).most_common()))
        if args.list:
            for f in fails:
                vals = " ".join(f"{v:.2f}/{p}" for v, p, _ in f["trace"])
                print(f"  seed {f['root']} {f['count']} {f['index']:3d} {f['end']:9s} "
                      f"{f['kind']:20s} {f['push'] or '-'} {f['stop'] or '-'} "
                      f"vis {f['visible']:.2f} stops {','.join(f['stops'])} | {vals}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
