"""The arguments and the header of the analyses run on design scenes (never root seed 0)."""

from __future__ import annotations

import argparse
import shlex
import sys

from speed_search import machine


def design_arguments(ap: argparse.ArgumentParser, counts: list[int]) -> None:
    """``--condition``, ``--seeds``, ``--counts`` (default ``counts``), ``--scenes``,
    ``--workers``."""
    ap.add_argument("--condition", default="paper")
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 13])
    ap.add_argument("--counts", type=int, nargs="+", default=counts)
    ap.add_argument("--scenes", type=int, default=50)
    ap.add_argument("--workers", type=int, default=1)


def design_header(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse the benchmark's root seed 0, then print the machine and the command."""
    if 0 in args.seeds:
        ap.error("root seed 0 is the reported one: analyse on design seeds")
    print(f"machine: {machine()}")
    print("command: python " + " ".join(shlex.quote(a) for a in sys.argv))
