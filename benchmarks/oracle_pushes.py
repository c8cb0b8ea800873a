"""What the oracle's pushes do that a policy's do not: how many bodies its first push moves.

On the design scenes the oracle often finds the target in one push where the default policy
needs two or more (docs/endgame.md, "Tried on 2026-12-22 (3): pushes all the way"). This
script searches each scene (root seeds ``--seeds``, ``--counts`` occluders, ``--scenes`` each,
a noiseless condition ``--condition``; FOSS, exact perception for the policy) with the oracle
and with the policy ``--policy`` (a JSON object of its keyword arguments with a ``"policy"`` key, as
``reveal_variants.py`` takes them), and prints:

* each one's targets found and mean pushes over the searches both find;
* the scenes the oracle solves in one push and the policy in two or more (or not at all), and,
  over them, how many bodies the oracle's one push moved and how far it pushed (the blade's
  travel), against the policy's first push on the same scenes.

This is an analysis, not a policy: the oracle reads the true scene. Run from the repository
root on design seeds only::

    python benchmarks/oracle_pushes.py --condition paper --seeds 7 13 21 33 --counts 6 8 \
        --scenes 50 --workers 2
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
from collections import Counter

import numpy as np
from design_run import design_arguments, design_header
from tqdm import tqdm

from laxray.bench.conditions import get_condition
from laxray.bench.runner import scene_seed
from laxray.oracle import oracle_search
from laxray.policy import make_policy
from laxray.search import search


def _pair(job: tuple) -> tuple:
    """(oracle found, pushes, first push's bodies moved and travel) and the same for the
    policy, on one scene."""
    condition, kwargs, seed, n, i = job
    scene = get_condition(condition).scene(n, scene_seed(seed, n, i))
    kw = dict(kwargs)
    name = kw.pop("policy", "endgame")
    out = []
    for ep in (oracle_search(scene), search(scene, make_policy(name, **kw))):
        first = ep.records[0] if ep.records else None
        out.append((bool(ep.success), int(ep.steps),
                    len(first.moved) if first else 0,
                    float(first.distance) if first else 0.0))
    return tuple(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    design_arguments(ap, [6, 8])
    ap.add_argument("--policy", default='{"policy": "endgame"}',
                    help="JSON keyword arguments of the policy (default the default policy)")
    args = ap.parse_args(argv)
    design_header(ap, args, noise=False)  # the searches here take no sensor model
    try:
        kwargs = json.loads(args.policy)
    except json.JSONDecodeError as exc:
        ap.error(f"--policy is not a JSON object: {exc}")
    jobs = [(args.condition, kwargs, s, n, i) for s in args.seeds for n in args.counts
            for i in range(args.scenes)]
    if args.workers > 1:
        with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
            res = list(tqdm(pool.imap(_pair, jobs), total=len(jobs), leave=False))
    else:
        res = [_pair(j) for j in tqdm(jobs, leave=False)]
    orc, pol = [r[0] for r in res], [r[1] for r in res]
    both = [k for k in range(len(res)) if orc[k][0] and pol[k][0]]
    print(f"\nscenes: {len(res)}; policy {args.policy}")
    for name, eps in (("oracle", orc), ("policy", pol)):
        print(f"{name}: found {sum(e[0] for e in eps)}; mean pushes where both find "
              f"{np.mean([eps[k][1] for k in both]) if both else float('nan'):.2f}")
    one = [k for k in range(len(res)) if orc[k][0] and orc[k][1] == 1
           and not (pol[k][0] and pol[k][1] == 1)]
    print(f"oracle in one push, the policy in two or more or not at all: {len(one)}")
    if one:
        for name, eps in (("oracle's push", orc), ("policy's first push", pol)):
            moved = Counter(eps[k][2] for k in one)
            print(f"  {name}: bodies moved {dict(sorted(moved.items()))}; travel median "
                  f"{np.median([eps[k][3] for k in one]):.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
