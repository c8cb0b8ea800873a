"""The ``laxray suite`` command: the benchmark over the named conditions, one robustness table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..bench.conditions import CONDITIONS, SUITE_CONDITIONS
from ..bench.runner import DEFAULT_POLICIES, PAPER_COUNTS, PAPER_SCENES, QUICK_SCENES
from .common import (
    CLIError,
    add_perception_options,
    add_run_options,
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
)

DEFAULT_OUT = "laxray-suite"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``suite`` to the ``laxray`` subcommands."""
    p = sub.add_parser(
        "suite", help="the benchmark in every condition: one robustness table",
        description="Run the benchmark for a set of policies in a set of named conditions "
                    "(docs/robustness.md), each condition's episodes in a folder of its own "
                    "under OUT (OUT/paper, OUT/held-out-shapes, OUT/aspect-1-2, ...), "
                    "resumable as laxray benchmark; then write one robustness table, "
                    "policy x condition (mean success over the counts, and success at the "
                    "largest count), as OUT/table.md, OUT/summary.csv and OUT/plot.png, and "
                    "print it.")
    p.add_argument("--policies", type=bench_policy_arg, nargs="+",
                   default=list(DEFAULT_POLICIES), metavar="NAME",
                   help=f"policies (default: {' '.join(DEFAULT_POLICIES)})")
    p.add_argument("--conditions", type=condition_arg, nargs="+",
                   default=list(SUITE_CONDITIONS), metavar="NAME",
                   help=f"conditions (known: {', '.join(CONDITIONS)}; default: all but "
                        "mujoco, which needs pip install 'laxray[mujoco]' and its own time)")
    p.add_argument("--counts", type=bench_count_arg, nargs="+", default=list(PAPER_COUNTS),
                   metavar="N", help="occluder counts, 1-20 (default 2 4 6 8)")
    p.add_argument("--scenes", type=positive_int_arg, default=None, metavar="N",
                   help=f"scenes per count and condition (default {PAPER_SCENES}; "
                        f"{QUICK_SCENES} with --quick)")
    p.add_argument("--quick", action="store_true",
                   help=f"{QUICK_SCENES} scenes per count and condition")
    p.add_argument("--seed", type=seed_arg, default=0,
                   help="root seed of the scenes (default 0; the same seeds in every "
                        "condition)")
    add_perception_options(p)
    p.add_argument("--fusion", choices=("min", "poses"), default="min",
                   help="history fusion (default: the paper's min)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"suite folder (default {DEFAULT_OUT})")
    add_run_options(p)
    p.set_defaults(func=cmd_suite)
    return p


def cmd_suite(args: argparse.Namespace) -> int:
    """Run the suite and print its robustness table."""
    from ..bench import EpisodeFailed, Interrupted, get_condition
    from ..bench.suite import suite

    check_run_options(args)
    scenes = scene_count(args)
    conditions = list(dict.fromkeys(args.conditions))
    for name in conditions:  # MuJoCo and its renderer, before any work
        world = get_condition(name).world
        if world:
            make_cli_world(world).close()
    folder = Path(args.out)
    check_out_folder(folder)
    perception = checked_perception(args, args.fusion)
    policies = list(dict.fromkeys(args.policies))
    counts = list(dict.fromkeys(args.counts))
    command = command_line("suite")
    try:
        res = suite(folder, policies, conditions, counts, scenes, args.seed, perception,
                    args.fusion, workers=args.workers, backend=args.backend,
                    address=args.address, progress=not args.no_progress, command=command)
    except Interrupted as exc:
        kept = plural(exc.args[0] if exc.args else 0, "new episode")
        print(f"laxray: interrupted; {kept} kept under {folder}/; run the same command to "
              "resume", file=sys.stderr)
        return 130
    except ValueError as exc:  # a condition folder holding another kind of episodes
        raise CLIError(str(exc)) from None
    except EpisodeFailed as exc:
        print(f"laxray: error: {exc}\n{plural(exc.computed, 'new episode')} of its condition "
              f"kept under {folder}/; run the same command to resume", file=sys.stderr)
        return 1
    print(res.markdown)
    print(f"computed {plural(res.computed, 'episode')} in {res.wall_time:.0f} s; results in "
          f"{folder}/ (table.md, summary.csv, plot.png, and one benchmark folder per "
          "condition)")
    return 0
