"""reveal with other parameters, on design scenes, in FOSS or in the MuJoCo world.

How reveal's parameters are chosen (docs/results.md): on root seeds the benchmark does not
report, each variant searches the same scenes, and the script prints its success, its success
at the largest occluder count, its mean pushes over successful searches, the share of
searches in which the world moved the target by 1 cm or more, and its pushes that moved
nothing (with, in brackets, how many of those came right after a push of the same body the
same way that moved nothing either: a repeat of a push that failed). Run from the repository root::

    python benchmarks/reveal_variants.py --world mujoco --seeds 13 21 --counts 6 8 --scenes 25 \
        --variant '{}' --variant '{"insertions": [0.75, 0.5, 0.2]}'

``--condition`` draws the scenes of a named condition (``laxray.bench.conditions``: its
generator options and, for ``primesense`` and ``hard``, its sensor model; not ``mujoco``, which
is ``--world mujoco``). Each ``--variant`` is a JSON object of
:class:`laxray.policy.reveal.Reveal` keyword arguments (``{}``: the defaults); a ``"policy"``
key names another policy built the same way (e.g. ``{"policy": "foresight", "samples": 16}``),
and a ``"sensor"`` key changes fields of the condition's sensor model
(:class:`laxray.robot.sensor.SensorNoise`) for that variant, to see which part of the sensor a
policy's failures come from (e.g. ``{"sensor": {"edge_dropout": 0}}``; only with a condition
that has one, ``primesense`` or ``hard``). ``--workers N`` searches the scenes in N processes:
the same episodes and figures, in about 1/N of the time. ``--episodes FILE`` appends every
search (variant, root seed, occluders, scene, found, pushes, how it ended) to a JSON-lines file,
to see which scenes two variants differ on. ``--only SEED:COUNT:SCENE ...`` searches those
scenes alone (e.g. the failures of another run's episodes file), in place of every scene of
``--seeds``, ``--counts`` and ``--scenes``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import shlex
import sys
import time
from dataclasses import replace

import numpy as np
from speed_search import machine

from laxray.bench.conditions import CONDITIONS, get_condition
from laxray.bench.runner import scene_seed
from laxray.policy import make_policy
from laxray.robot.sensor import sensor_model
from laxray.search import search
from laxray.sim.world import make_world


def _episode(job: tuple) -> tuple[bool, int, float, int, int, str]:
    """One design search: (found, pushes, largest target shift, pushes that moved nothing,
    those of them that repeat the push before, which moved nothing either, how it ended)."""
    kwargs, name, world, friction, condition, noise, seed, n, i = job
    cond = get_condition(condition)
    s = scene_seed(seed, n, i)
    w = make_world(world, **({"friction": friction} if world == "mujoco" else {}))
    try:
        ep = search(cond.scene(n, s), make_policy(name, **kwargs), world=w, world_seed=s,
                    noise=noise, noise_seed=s)
    finally:
        w.close()
    shift = max([r.physics.get("target_shift", 0.0) for r in ep.records] or [0.0])
    null = [not r.moved for r in ep.records]
    same = [(a["label"], a["direction"]) for a in ep.actions]
    repeats = sum(null[k] and null[k - 1] and same[k] == same[k - 1] for k in range(1, len(null)))
    return bool(ep.success), int(ep.steps), float(shift), sum(null), int(repeats), ep.end


def run(variant: dict, world: str, friction: float, seeds: list[int], counts: list[int],
        scenes: int, condition: str = "paper", workers: int = 1,
        episodes: str | None = None,
        only: list[tuple[int, int, int]] | None = None) -> dict:
    """Search every design scene with ``Reveal(**variant)`` (or the policy the variant names);
    the figures of one row. ``workers`` > 1 searches the scenes in that many processes (the
    same episodes). ``episodes``: a JSON-lines file each search is appended to (the variant,
    root seed, occluders, scene index, found, pushes, end), to compare variants scene by
    scene. ``only``: ``(root seed, occluders, scene index)`` of the scenes to search, in place
    of every one of ``seeds``, ``counts`` and ``scenes``."""
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in variant.items()}
    name = kwargs.pop("policy", "reveal")
    cond = get_condition(condition)
    noise = sensor_model(cond.noise)
    sensor = kwargs.pop("sensor", None)
    if sensor:
        if noise is None:
            raise SystemExit(f"reveal_variants: condition {condition} has no sensor model to "
                             "change ('sensor' needs primesense or hard)")
        noise = replace(noise, **sensor)
    picked = only if only is not None else [(seed, n, i) for seed in seeds for n in counts
                                            for i in range(scenes)]
    jobs = [(kwargs, name, world, friction, condition, noise, seed, n, i)
            for seed, n, i in picked]
    t0 = time.perf_counter()
    if workers > 1:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            out = pool.map(_episode, jobs, chunksize=1)
    else:
        out = [_episode(job) for job in jobs]
    found = [o[0] for o in out]
    if episodes:
        with open(episodes, "a") as f:
            for o, job in zip(out, jobs, strict=True):
                f.write(json.dumps({"variant": variant, "condition": condition, "world": world,
                                    "seed": job[6], "occluders": job[7], "scene": job[8],
                                    "found": o[0], "pushes": o[1], "end": o[5]}) + "\n")
    top = max(job[7] for job in jobs) if jobs else 0
    big = [o[0] for o, job in zip(out, jobs, strict=True) if job[7] == top]
    pushes = [o[1] for o in out if o[0]]
    moved = [o[2] >= 0.01 for o in out]
    return {"found": int(np.sum(found)), "of": len(found),
            "largest": float(np.mean(big)) if big else float("nan"),
            "pushes": float(np.mean(pushes)) if pushes else float("nan"),
            "target_moved": float(np.mean(moved)), "null": int(sum(o[3] for o in out)),
            "repeats": int(sum(o[4] for o in out)), "seconds": time.perf_counter() - t0}


def _scene_arg(text: str) -> tuple[int, int, int]:
    """``SEED:COUNT:SCENE`` as three ints (argparse type)."""
    try:
        seed, count, index = (int(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected SEED:COUNT:SCENE (three integers), got {text!r}") from None
    return seed, count, index


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--world", choices=("foss", "mujoco"), default="mujoco")
    p.add_argument("--friction", type=float, default=0.3, help="MuJoCo sliding friction")
    p.add_argument("--seeds", type=int, nargs="+", default=[13, 21])
    p.add_argument("--counts", type=int, nargs="+", default=[6, 8])
    p.add_argument("--scenes", type=int, default=25, help="scenes per seed and count")
    p.add_argument("--condition", default="paper",
                   choices=[c for c in CONDITIONS if c != "mujoco"],
                   help="the scenes (and sensor) of a named condition (default paper)")
    p.add_argument("--variant", action="append", default=None, metavar="JSON",
                   help="Reveal keyword arguments (repeat for several; default: {})")
    p.add_argument("--workers", type=int, default=1,
                   help="processes searching the scenes (default 1; the same episodes)")
    p.add_argument("--episodes", metavar="FILE",
                   help="append every search to this JSON-lines file (scene by scene)")
    p.add_argument("--only", nargs="+", metavar="SEED:COUNT:SCENE", type=_scene_arg,
                   help="search these scenes alone (root seed, occluders, scene index)")
    args = p.parse_args(argv)
    variants = [json.loads(v) for v in (args.variant or ["{}"])]
    print(f"machine: {machine()}")
    print("command: python benchmarks/reveal_variants.py "
          + shlex.join(sys.argv[1:] if argv is None else argv))
    world = args.world + (f" (friction {args.friction:g})" if args.world == "mujoco" else "")
    if 0 in args.seeds or any(seed == 0 for seed, _, _ in args.only or []):
        p.error("root seed 0 is the reported one: choose parameters on other seeds")
    if args.only:
        print(f"world: {world}; condition {args.condition}; {len(args.only)} scenes: "
              + " ".join(f"{a}:{b}:{c}" for a, b, c in args.only) + "\n")
    else:
        print(f"world: {world}; condition {args.condition}; root seeds {args.seeds}; "
              f"counts {args.counts}; "
              f"{args.scenes} scenes each\n")
    most = max(n for _, n, _ in args.only) if args.only else max(args.counts)
    print(f"| variant | found | found at {most} occ. | pushes | target moved "
          ">= 1 cm | moved nothing (repeats) | s |")
    print("|---|---|---|---|---|---|---|")
    for v in variants:
        r = run(v, args.world, args.friction, args.seeds, args.counts, args.scenes,
                args.condition, workers=max(1, args.workers), episodes=args.episodes,
                only=args.only)
        print(f"| `{json.dumps(v)}` | {r['found']} of {r['of']} | {r['largest']:.1%} | "
              f"{r['pushes']:.2f} | {r['target_moved']:.1%} | {r['null']} ({r['repeats']}) | "
              f"{r['seconds']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
