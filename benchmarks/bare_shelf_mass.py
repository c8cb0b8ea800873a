"""Share of exact occupancy's mass on pixels that show the bare shelf, with and without zeroing.

Run from the repository root::

    python benchmarks/bare_shelf_mass.py                  # 100 scenes per count, root seed 17
    python benchmarks/bare_shelf_mass.py --scenes 20 --max-visible 0.6

Scenes are the benchmark's kind (``generate_scene``, the target hidden unless ``--max-visible``)
drawn with :func:`laxray.bench.scene_seed` under a root seed that ``laxray benchmark`` does not
use by default (0). A pixel "shows the bare shelf at its own depth" when the renderer drew the
empty shelf there (segmentation 0) at the empty shelf's depth (float32 rounding): ground truth,
which only this script reads. For each scene, exact occupancy's first-view ``p_t`` with the
bare-shelf zeroing off (the plain sum of the kept poses' masks) and on (the default) gives

* the share of its mass on those pixels (issue 17 asks <= 1 % with the zeroing);
* the share of the true target's amodal pixels that carry mass ("covered": every scene must
  keep its true target covered), and the mass on the true target;
* the time of one occupancy call (median of 5, the pose table cached).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import numpy as np
from speed_search import machine

from laxray import generate_scene, render
from laxray.bench import scene_seed
from laxray.perception.occupancy import ExactOccupancy
from laxray.render import background


def shows_bare_shelf(obs) -> np.ndarray:
    """Pixels drawn as the empty shelf at its own depth (ground truth)."""
    bg = background(obs.camera, obs.shelf)[0]
    return (obs.segmentation == 0) & (np.abs(obs.depth - bg) <= 1e-4 * bg)


def main(argv: list[str] | None = None) -> int:
    """Run the measurement and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=100, help="scenes per count (default 100)")
    ap.add_argument("--counts", type=int, nargs="+", default=[2, 4, 6, 8])
    ap.add_argument("--seed", type=int, default=17, help="root seed (default 17)")
    ap.add_argument("--max-visible", type=float, default=0.0,
                    help="largest visible fraction of the target (default 0: hidden)")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    variants = {"before": ExactOccupancy(bare_shelf=False), "after": ExactOccupancy()}
    rows: dict[str, dict[str, list[float]]] = {k: {} for k in variants}
    warm = render(generate_scene(2, 0)).without_truth()
    for occ in variants.values():
        occ(warm)
    for n in args.counts:
        for i in range(args.scenes):
            scene = generate_scene(n, scene_seed(args.seed, n, i), max_visible=args.max_visible)
            obs = render(scene)
            seen = obs.without_truth()
            bare = shows_bare_shelf(obs)
            amodal = obs.amodal_mask
            for name, occ in variants.items():
                times = []
                for _ in range(5):
                    t = time.perf_counter()
                    p = occ(seen)
                    times.append(time.perf_counter() - t)
                r = rows[name]
                for key, value in (("count", n), ("bare", p[bare].sum()),
                                   ("covered", (p[amodal] > 0).mean()),
                                   ("on_target", p[amodal].sum()),
                                   ("support", (p > 0).sum()),
                                   ("ms", 1000 * float(np.median(times)))):
                    r.setdefault(key, []).append(float(value))
    print(f"\n{args.scenes} scenes per count, root seed {args.seed}, "
          f"max visible {args.max_visible}; exact occupancy of the first view, paper grid\n")
    print("| | occluders | mass on bare shelf: median | max | true target covered: min "
          "| scenes under 95 % covered | mass on the true target: median | pixels with "
          "mass: median | ms per call: median |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in variants:
        r = {k: np.array(v) for k, v in rows[name].items()}
        for n in [*args.counts, None]:
            sel = np.ones(len(r["count"]), bool) if n is None else r["count"] == n
            label = "all" if n is None else n
            print(f"| {name} | {label} | {100 * np.median(r['bare'][sel]):.1f} % "
                  f"| {100 * r['bare'][sel].max():.1f} % | {100 * r['covered'][sel].min():.1f} % "
                  f"| {int((r['covered'][sel] < 0.95).sum())} "
                  f"| {100 * np.median(r['on_target'][sel]):.1f} % "
                  f"| {np.median(r['support'][sel]):.0f} | {np.median(r['ms'][sel]):.2f} |")
    after = np.array(rows["after"]["bare"])
    covered = np.array(rows["after"]["covered"])
    ok = after.max() <= 0.01 and covered.min() > 0
    print(f"\nissue 17: mass on the bare shelf <= 1 % and the true target covered in every "
          f"scene: {'yes' if ok else 'NO'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
