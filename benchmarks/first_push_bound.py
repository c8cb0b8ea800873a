"""What the first view allows: how often can any first push keep a way to the target open,
when every body is known and only the target's pose is not?

Most searches that the default policy loses are lost at the first or second push, made with
hundreds of target poses alive (docs/endgame.md, "What the policy does not know"). This
script asks how much better a first push could be, given what the first view leaves open.
For each scene (root seeds ``--seeds``, ``--counts`` occluders, ``--scenes`` each, condition
``--condition``; FOSS, exact perception) it takes the first view, the default policy's first
push and the ``--top`` pushes of REVEAL's order, and tries each push

* on the true scene: does a way stay open after it (the target revealed by the push, or the
  oracle, :func:`laxray.oracle.plan` with at most ``--depth`` pushes and ``--budget``
  simulated pushes, finds one)?
* on ``--poses`` scenes with the *true bodies* and the target moved to another pose that the
  first view leaves open (a surviving pose of the policy's table, clear of every true body,
  at which the camera sees none of the target): in what share of them does a way stay open?
  Those poses are drawn uniformly (the generator draws the target uniformly; how hard a pose
  is to hide weighs it as well, which this ignores);
* on the same number of scenes *imagined* from the view alone (as ``endgame`` imagines them,
  :func:`laxray.policy.hypotheses.decision_scenes`): the share an observation-only policy
  could compute.

It prints, over the scenes:

* ``default keeps``: the default's first push leaves a way open in the true scene;
* ``vetted``: some push of the candidates does (what an oracle vetting the first push gets);
* ``bound``: the mean over scenes of the best candidate's share over the open poses with
  the true bodies: the most a policy that knew every body, but not the target's pose, could
  expect to keep open with its first push, among these candidates;
* ``default's share``: the default's first push's share there;
* ``by true shares`` and ``by imagined shares``: a way kept open in the true scene when the
  first push is the candidate of highest share, with the true bodies or imagined ones.

This is an analysis, not a policy: it reads the true scene. Run from the repository root on
design seeds only::

    python benchmarks/first_push_bound.py --condition paper --seeds 7 13 --counts 8 \
        --scenes 50 --workers 2
"""

from __future__ import annotations

import argparse
import multiprocessing
import time

import numpy as np
from design_run import design_arguments, design_header, target_at
from tqdm import tqdm

from laxray.bench.conditions import get_condition
from laxray.bench.runner import scene_seed
from laxray.perception.belief import ExactPerception
from laxray.policy.endgame import Endgame
from laxray.policy.hypotheses import decision_scenes
from laxray.render import render, target_pixels, visible_fraction
from laxray.scene import Scene
from laxray.sim.generate import LAYOUTS_PER_TARGET, PAPER_OCCLUDERS, occluder_layout
from laxray.sim.physics import Blade, push
from laxray.sim.planner import plan


def hidden_chance(truth: Scene, target, count: int, spec, layouts: int,
                  rng: np.random.Generator) -> float:
    """Share of the generator's occluder layouts (``count`` bodies of ``spec``, placed as
    :func:`laxray.sim.generate.generate_scene` places them) that complete around ``target``
    and hide it from the camera."""
    margin = Blade().thickness  # generate_scene's, with its default blade
    hid = 0
    for _ in range(layouts):
        bodies = occluder_layout(rng, truth.shelf, margin, spec, target, count)
        if bodies is not None:
            hid += target_pixels(Scene(truth.shelf, truth.camera, bodies, target.id))[0] == 0
    return hid / layouts


def pose_weight(h: float, layouts: int) -> float:
    """The generator's weight of a target pose hidden with chance ``h``: it keeps a pose for
    ``LAYOUTS_PER_TARGET`` (``n``) layouts, so a pose is drawn as a scene's with chance
    ``1 - (1 - h)^n`` and a given hiding layout around it is the one kept with that over
    ``h``."""
    h = max(h, 0.5 / layouts)
    return (1.0 - (1.0 - h) ** LAYOUTS_PER_TARGET) / h


def open_poses(truth: Scene, poses: np.ndarray, n: int, rng: np.random.Generator
               ) -> list[Scene]:
    """Up to ``n`` scenes: the true bodies, the target at a drawn pose of ``poses`` that
    keeps the generator's gap from every true body (:func:`target_at`) and that the camera
    does not see."""
    out: list[Scene] = []
    for i in rng.permutation(len(poses)):
        if len(out) == n:
            break
        s = target_at(truth, poses[i])
        if s is not None and target_pixels(s)[0] == 0:
            out.append(s)
    return out


def one(job: tuple) -> dict:
    condition, root, count, index, top, n_poses, depth, budget, layouts, clearance = job
    seed = scene_seed(root, count, index)
    cond = get_condition(condition)
    truth = cond.scene(count, seed)
    spec = cond.generator_options().get("occluders") or PAPER_OCCLUDERS
    cache: dict[tuple, bool] = {}

    def kept(s: Scene, a, tag: int) -> bool:
        after, _ = push(s, None, a.direction, a.distance, start=a.start)
        if visible_fraction(after) >= 0.9:
            return True
        key = (tag, tuple(b.position for b in after.bodies))
        if key not in cache:
            cache[key] = plan(after, 0.9, max_depth=depth, budget=budget) is not None
        return cache[key]

    obs = render(truth).without_truth()
    policy = Endgame()
    perc = ExactPerception()
    policy.reset(perc)
    views, actions = policy.feasible(obs)
    # the default's first push (Policy.decide without remembering it), then REVEAL's order
    choice = policy.choose(obs, perc.update(obs), actions, views) if actions else None
    table, alive = policy.surviving(obs)
    order = policy.order(obs, table, alive, policy.unlooped(obs, actions), views)
    head = order[:top]
    if choice is not None and choice not in head:
        head = [choice, *head[: top - 1]]
    if choice is None or not head:
        return {"count": count, "index": index, "empty": True}
    rng = np.random.default_rng([seed, 17])
    others = open_poses(truth, table.poses[alive], n_poses, rng)
    imagined = decision_scenes(obs, views, table.poses[alive], n_poses, 0, 0,
                               policy.depth_factor, clearance=clearance)
    hrng = np.random.default_rng([seed, 29])
    h = np.array([hidden_chance(truth, s.target, count, spec, layouts, hrng) for s in others])
    w = np.array([pose_weight(x, layouts) for x in h])
    true_kept = np.array([kept(truth, a, -1) for a in head])
    keep = np.array([[kept(s, a, j) for j, s in enumerate(others)] for a in head], float)
    share = keep @ w / w.sum() if others else np.full(len(head), np.nan)
    flat = keep.mean(axis=1) if others else np.full(len(head), np.nan)
    imag = np.array([np.mean([kept(s, a, 1000 + j) for j, s in enumerate(imagined)])
                     if imagined else np.nan for a in head])
    mine = head.index(choice)
    return {"count": count, "index": index, "empty": False, "poses": len(alive),
            "open": len(others), "true": true_kept, "share": share, "flat": flat,
            "imag": imag, "h": h, "h_true": hidden_chance(truth, truth.target, count, spec,
                                                          layouts, hrng),
            "mine": mine}


def main(argv: list[str] | None = None) -> int:
    """Run the analysis and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    design_arguments(ap, [8])
    ap.add_argument("--top", type=int, default=12, help="candidate pushes (default 12)")
    ap.add_argument("--poses", type=int, default=16, help="open poses tried (default 16)")
    ap.add_argument("--depth", type=int, default=3, help="oracle's pushes (default 3)")
    ap.add_argument("--budget", type=int, default=3000, help="oracle's budget (default 3000)")
    ap.add_argument("--layouts", type=int, default=100,
                    help="occluder layouts drawn per pose for its weight (default 100)")
    ap.add_argument("--clearance", type=float, default=None,
                    help="least gap between the imagined target and bodies (default: none)")
    args = ap.parse_args(argv)
    design_header(ap, args, noise=False)
    jobs = [(args.condition, r, n, i, args.top, args.poses, args.depth, args.budget,
             args.layouts, args.clearance)
            for r in args.seeds for n in args.counts for i in range(args.scenes)]
    t0 = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        res = list(tqdm(pool.imap(one, jobs, chunksize=1), total=len(jobs), unit="scene"))
    print(f"{len(jobs)} scenes in {time.perf_counter() - t0:.0f} s\n")
    print("| occluders | scenes | default keeps | vetted | bound | default's share | "
          "bound, poses alike | default's, alike | by true shares | by imagined shares |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for c in args.counts:
        rs = [r for r in res if r["count"] == c and not r["empty"] and r["open"] > 0]
        if not rs:
            continue
        dk = np.mean([r["true"][r["mine"]] for r in rs])
        vet = np.mean([r["true"].any() for r in rs])
        bound = np.mean([np.nanmax(r["share"]) for r in rs])
        dshare = np.mean([r["share"][r["mine"]] for r in rs])
        flat = np.mean([np.nanmax(r["flat"]) for r in rs])
        dflat = np.mean([r["flat"][r["mine"]] for r in rs])
        by_true = np.mean([r["true"][int(np.nanargmax(r["share"]))] for r in rs])
        by_imag = np.mean([r["true"][int(np.nanargmax(np.nan_to_num(r["imag"], nan=-1)))]
                           for r in rs])
        print(f"| {c} | {len(rs)} | {100 * dk:.1f} % | {100 * vet:.1f} % | "
              f"{100 * bound:.1f} % | {100 * dshare:.1f} % | {100 * flat:.1f} % | "
              f"{100 * dflat:.1f} % | {100 * by_true:.1f} % | "
              f"{100 * by_imag:.1f} % |")
    rs = [r for r in res if not r["empty"] and r["open"] > 0]
    below = np.mean([np.mean(r["h"] > r["h_true"]) for r in rs])
    print(f"\nthe true pose is harder to hide than the open poses drawn in {100 * below:.0f} % "
          f"of pairs (median hidden chance: true {np.median([r['h_true'] for r in rs]):.2f}, "
          f"open {np.median(np.concatenate([r['h'] for r in rs])):.2f})")
    skipped = [r for r in res if r["empty"] or r.get("open", 1) == 0]
    if skipped:
        print(f"\n{len(skipped)} scenes left out (no push, or no open pose found)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
