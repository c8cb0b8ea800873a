"""The ``laxray benchmark`` command."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..bench.conditions import PAPER, condition_slug, get_condition
from ..bench.runner import DEFAULT_POLICIES, PAPER_COUNTS, PAPER_SCENES, QUICK_SCENES
from ..sim.world import WORLDS, world_spec
from .common import (
    CLIError,
    add_perception_options,
    add_run_options,
    add_world_options,
    bench_count_arg,
    bench_policy_arg,
    check_out_folder,
    check_run_options,
    checked_perception,
    command_line,
    condition_arg,
    make_cli_world,
    plural,
    positive_int_arg,
    scene_count,
    seed_arg,
    world_options,
)

DEFAULT_OUT = "laxray-bench"


def default_out(world: str, condition: str = "") -> str:
    """The default result folder of a world spec and a condition: ``laxray-bench`` for FOSS
    and the paper's scenes, ``laxray-bench-mujoco-friction-0.3`` and the like for another
    world, ``laxray-bench-held-out-shapes`` and the like for a condition (its name with ``:``
    as ``-``; ``laxray-bench-condition-mujoco`` for a condition named as a world, whose plain
    name is that world's folder), followed by the world for a world given on top of the
    condition's own."""
    cond = get_condition(condition)
    out = DEFAULT_OUT
    if cond.name != PAPER:
        slug = condition_slug(cond.name)
        out += f"-condition-{slug}" if cond.name in WORLDS else f"-{slug}"
    if world and world != cond.world:
        out += "-" + world.replace(":", "-").replace(",", "-").replace("=", "-") \
            .replace("_", "-")
    return out


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``benchmark`` to the ``laxray`` subcommands."""
    p = sub.add_parser(
        "benchmark", help="reproduce the paper's Table I (resumable, parallel)",
        description="Run every policy on the same seeded scenes (the paper's protocol by "
                    "default: 2, 4, 6, 8 occluders, 200 scenes each, success when 90 %% of "
                    "the target is visible within 10 pushes) and print Table I. Episodes are "
                    "appended to OUT/episodes.jsonl as they finish: an interrupted run keeps "
                    "them, and the same command computes only what is missing. Also writes "
                    "OUT/summary.csv, OUT/table.md and OUT/plot.png.")
    p.add_argument("--counts", type=bench_count_arg, nargs="+", default=list(PAPER_COUNTS),
                   metavar="N", help="occluder counts, 1-20 (default 2 4 6 8)")
    p.add_argument("--scenes", type=positive_int_arg, default=None, metavar="N",
                   help=f"scenes per count (default {PAPER_SCENES}; {QUICK_SCENES} with "
                        "--quick)")
    p.add_argument("--quick", action="store_true",
                   help=f"{QUICK_SCENES} scenes per count: a few minutes on 2 cores")
    p.add_argument("--policies", type=bench_policy_arg, nargs="+",
                   default=list(DEFAULT_POLICIES), metavar="NAME",
                   help="policies to compare (default: the paper's uniform dar der-1 der-2 "
                        "der-3, then reveal, endgame-poses, the best policy here (also called "
                        "default), and oracle, the reference planner that sees the true scene)")
    p.add_argument("--seed", type=seed_arg, default=0, help="root seed of the scenes (default 0)")
    add_perception_options(p)
    p.add_argument("--noise", action="store_true",
                   help="PrimeSense-like sensor noise on every frame, perception from the "
                        "noisy frame (docs/sensor.md); stored apart from noiseless episodes; "
                        "with a condition that has this noise already (primesense, hard) it "
                        "changes nothing")
    p.add_argument("--fusion", choices=("min", "poses"), default="min",
                   help="history fusion (default: the paper's min)")
    add_world_options(p)
    p.set_defaults(world=None)  # to tell an explicit --world foss from none (--condition)
    p.add_argument("--condition", type=condition_arg, default=PAPER, metavar="NAME",
                   help="how the scenes are drawn, the sensor and the world "
                        "(docs/robustness.md): paper (the default), aspect-1:2, aspect-2:1, "
                        "aspect-3:1, aspect-4:1, held-out-shapes, camera-jitter, primesense, "
                        "mujoco, hard; stored apart from every other condition")
    p.add_argument("--out", default=None, metavar="DIR",
                   help=f"result folder (default {DEFAULT_OUT}, {DEFAULT_OUT}-mujoco... for "
                        f"another world, {DEFAULT_OUT}-<condition> for a condition: a folder "
                        "holds one world's and one condition's episodes)")
    add_run_options(p)
    p.set_defaults(func=cmd_benchmark)
    return p


def cmd_benchmark(args: argparse.Namespace) -> int:
    """Run the benchmark and print its table."""
    from ..bench import EpisodeFailed, Interrupted, benchmark

    check_run_options(args)
    scenes = scene_count(args)
    cond = get_condition(args.condition)
    if cond.world and (args.world is not None or args.friction is not None
                       or args.friction_range is not None):
        raise CLIError(f"--condition {cond.name} runs in its own world ({cond.world}); "
                       "--world, --friction and --friction-range are for the other conditions")
    if args.world is None:
        args.world = "foss"
    name, options = world_options(args)
    world = world_spec(name, **options)
    run_world = world or cond.world
    if run_world:
        make_cli_world(run_world).close()  # MuJoCo and its renderer, first
    folder = Path(args.out or default_out(world, cond.name))
    check_out_folder(folder)
    perception = checked_perception(args, args.fusion)
    policies = list(dict.fromkeys(args.policies))
    counts = list(dict.fromkeys(args.counts))
    command = command_line("benchmark")
    try:
        res = benchmark(folder, policies, counts, scenes, args.seed, perception,
                        args.fusion, workers=args.workers, backend=args.backend,
                        address=args.address, progress=not args.no_progress, command=command,
                        noise="primesense" if args.noise else "", world=world,
                        condition=cond.name)
    except Interrupted as exc:
        kept = plural(exc.args[0] if exc.args else 0, "new episode")
        print(f"laxray: interrupted; {kept} kept in {folder / 'episodes.jsonl'}; run the same "
              "command to resume", file=sys.stderr)
        return 130
    except ValueError as exc:  # a folder holding another world's or condition's episodes
        raise CLIError(str(exc)) from None
    except EpisodeFailed as exc:
        print(f"laxray: error: {exc}\n{plural(exc.computed, 'new episode')} kept in "
              f"{folder / 'episodes.jsonl'}; run the same command to resume", file=sys.stderr)
        return 1
    print(res.markdown)
    print(f"computed {plural(res.computed, 'episode')} in {res.wall_time:.0f} s; results in "
          f"{folder}/ (episodes.jsonl, summary.csv, table.md, plot.png)")
    return 0
