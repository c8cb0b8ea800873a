"""How much REVEAL would gain from knowing what its pushes show: its predictions made exact.

Run from the repository root (design seeds only; root seed 0 is the reported one)::

    python benchmarks/truth_prediction.py --conditions held-out-shapes paper --seeds 7 13 \
        --counts 6 8 --scenes 50

REVEAL predicts the frame after a push by moving the seen pixels and letting the vacated ones
show the empty shelf (``laxray.policy.actions.predict``). Here, in the variant ``truth``, the
frames of the pushes it scores at the root and at the lookahead's next level are instead the
true outcomes: the push run in FOSS on the true scene and rendered, every hidden body where it
is (``--root-only``: at the root only, the lookahead's next level predicted from the true
outcome as REVEAL predicts). Belief, push set, value and risk are REVEAL's own. Both variants
search the same scenes (noiseless frames, exact perception, FOSS), and the script prints what
each finds.

This is an analysis, not a policy: the ``truth`` variant reads the true scene.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

from condition_failures import parse_option
from speed_search import machine

from laxray.bench import scene_seed
from laxray.bench.conditions import get_condition
from laxray.policy.reveal import Reveal
from laxray.render import render
from laxray.search import search
from laxray.sim.physics import push


class TruthReveal(Reveal):
    """REVEAL whose root and second-level predictions are the true FOSS outcomes."""

    def __init__(self, scene, root_only: bool = False, **kw) -> None:
        self._scene0 = scene
        self.root_only = root_only
        super().__init__(**kw)

    def reset(self, perception=None) -> None:
        super().reset(perception)
        self._current = self._scene0
        self._truth: dict[int, object] = {}
        self._frames: list = []  # keeps the predicted frames alive while their ids are keys

    def feasible(self, obs):
        self._truth = {id(obs): self._current}
        self._frames = [obs]
        return super().feasible(obs)

    def remember(self, action, views) -> None:
        super().remember(action, views)
        self._current, _ = push(self._current, None, action.direction, action.distance,
                                start=tuple(action.start))

    def predicted(self, obs, a, by_label, background=None, outcomes=False):
        scene = self._truth.get(id(obs))
        if scene is None:  # deeper in the lookahead: REVEAL's own prediction
            return super().predicted(obs, a, by_label, background, outcomes)
        after, _ = push(scene, None, a.direction, a.distance, start=tuple(a.start))
        pred = render(after).without_truth()
        if not self.root_only:
            self._truth[id(pred)] = after
            self._frames.append(pred)
        return pred


def main(argv: list[str] | None = None) -> int:
    """Run both variants on every condition and print a table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditions", nargs="+", default=["held-out-shapes"],
                    help="noiseless conditions (their scenes; FOSS)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 13],
                    help="design root seeds (default 7 13; 0 is the reported one)")
    ap.add_argument("--counts", type=int, nargs="+", default=[6, 8])
    ap.add_argument("--scenes", type=int, default=50, help="scenes per count and seed")
    ap.add_argument("--root-only", action="store_true",
                    help="exact outcomes for the root's pushes only")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="Reveal options for both variants, e.g. risk=0")
    args = ap.parse_args(argv)
    if 0 in args.seeds:
        ap.error("root seed 0 is the reported one: design on others")
    options = dict(parse_option(t) for t in args.set)
    conds = [get_condition(n) for n in args.conditions]
    for c in conds:
        if c.noise or c.world:
            ap.error(f"condition {c.name} is not a noiseless FOSS one")
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    print(f"root seeds {args.seeds}; counts {args.counts}; {args.scenes} scenes each; "
          f"options {options or '{}'}; exact outcomes "
          f"{'at the root' if args.root_only else 'at two levels'}\n")
    print("| condition | variant | found | found at the largest count | s |")
    print("|---|---|---|---|---|")
    for cond in conds:
        for variant in ("reveal", "truth"):
            t0 = time.perf_counter()
            found = big = n = n_big = 0
            for root in args.seeds:
                for count in args.counts:
                    for i in range(args.scenes):
                        seed = scene_seed(root, count, i)
                        scene = cond.scene(count, seed)
                        pol = (Reveal(**options) if variant == "reveal"
                               else TruthReveal(scene, args.root_only, **options))
                        ep = search(scene, pol, "exact", 10, 0.9, world_seed=seed)
                        n += 1
                        found += ep.success
                        if count == max(args.counts):
                            n_big += 1
                            big += ep.success
            print(f"| {cond.name} | {variant} | {found} of {n} | {big} of {n_big} | "
                  f"{time.perf_counter() - t0:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
