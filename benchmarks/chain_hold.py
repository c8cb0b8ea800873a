"""Do chains hold together in the MuJoCo world? Against the seen centre offset of their members.

Every chain push that :func:`laxray.policy.options.push_options` offers on the first frame of
design scenes (REVEAL's insertions and wall margin, the full and the half-length push) is
executed in the MuJoCo world from a fresh reset. For each touching pair of a chain whose
pushing member moved at least half the planned distance, the pair *holds* when the next member
did too; the table gives the share that hold against
:func:`~laxray.policy.options.chain_offset` (what the observation shows: 0 when the push runs
through both seen centres, 1 when the bodies graze). Run from the repository root::

    python benchmarks/chain_hold.py --seeds 7 33 --counts 6 8 --scenes 100
"""

from __future__ import annotations

import argparse

import numpy as np

from laxray.bench.runner import scene_seed
from laxray.motion import blade_path
from laxray.policy.actions import body_views
from laxray.policy.options import chain_offset, push_options
from laxray.sim.generate import generate_scene
from laxray.sim.world import make_world

BINS = (0.0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.1)


def _xs(world) -> dict[int, float]:
    return {b.id: float(b.center[0] if b.center else np.mean([p[0] for p in b.footprint]))
            for b in world.truth().scene.bodies}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[7, 33])
    p.add_argument("--counts", type=int, nargs="+", default=[6, 8])
    p.add_argument("--scenes", type=int, default=100, help="scenes per seed and count")
    p.add_argument("--friction", type=float, default=0.3)
    args = p.parse_args(argv)
    world = make_world("mujoco", friction=args.friction)
    pairs: list[tuple[float, bool]] = []
    pushes = 0
    first: list[bool] = []  # the pushed body moved at least half as far as planned
    for root in args.seeds:
        for n in args.counts:
            for i in range(args.scenes):
                s = scene_seed(root, n, i)
                scene = generate_scene(n, s)
                world.reset(scene, s)
                obs = world.observe()
                views = body_views(obs)
                by = {v.label: v for v in views}
                for a in push_options(obs, views, insertions=(0.75, 0.5, 0.2), wall_margin=0.02):
                    if not a.group:
                        continue
                    pushes += 1
                    chain = [by[a.label]] + [by[g] for g in a.group]
                    world.reset(scene, s)
                    x0 = _xs(world)
                    world.execute(blade_path(a.start, a.direction, a.distance, mid_height=0.025))
                    x1 = _xs(world)
                    sign = 1.0 if a.direction == "right" else -1.0
                    share = [sign * (x1[b.label] - x0[b.label]) / (a.distance - a.approach)
                             for b in chain]
                    first.append(share[0] >= 0.5)
                    for k in range(len(chain) - 1):
                        if share[k] >= 0.5:
                            pairs.append((chain_offset(chain[k], chain[k + 1]),
                                          share[k + 1] >= 0.5))
    world.close()
    print(f"world: mujoco, friction {args.friction:g}; root seeds {args.seeds}; counts "
          f"{args.counts}; {args.scenes} scenes each")
    print(f"chain pushes: {pushes}, the pushed body moved at least half as far as planned in "
          f"{np.mean(first):.1%}; touching pairs whose pushing member moved: {len(pairs)}\n")
    print("| seen centre offset | pairs | next member moved >= half |")
    print("|---|---|---|")
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        held = [h for o, h in pairs if lo <= o < hi]
        share = f"{np.mean(held):.0%}" if held else "-"
        print(f"| {lo:.1f} to {min(hi, 1.0):.1f} | {len(held)} | {share} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
