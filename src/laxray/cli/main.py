"""The ``laxray`` command: its parser and :func:`main`, which turns every failure into one line.

Each command family lives in its own module of this package (:mod:`.scene`, :mod:`.search`,
:mod:`.plan`, :mod:`.bench`, :mod:`.learn`, :mod:`.train_risk`, :mod:`.train_pose`), built on
the argument types and output-file helpers of :mod:`.common`. Every command checks its arguments
and its output folder before doing any work, writes each output through a temporary file in the
same folder and a rename (a failure leaves the old file or none, never half a file), and reports
a bad argument or a bad input as one line ``laxray: error: <message>`` on stderr with exit
status 2, never as a traceback; Ctrl-C ends it with one line and exit status 130.

Run ``laxray --help`` or ``laxray COMMAND --help`` for the options.
"""

from __future__ import annotations

import argparse
import io
import os
import sys

from . import bench, learn, plan, scene, search, suite, train_pose, train_risk
from .common import EXIT_USAGE, CLIError, Parser, UsageError


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``laxray`` command (its errors raise, never exit)."""
    from .. import __version__

    parser = Parser(
        prog="laxray",
        description="LAX-RAY mechanical search on shelves, and FOSS, the First-Order Shelf "
                    "Simulator: generate random shelf scenes, render what the camera sees, "
                    "and push bodies sideways.",
        epilog="Run 'laxray COMMAND --help' for a command's options. Lengths are metres, in "
               "the shelf frame (x right across the shelf, y into it, z up); see docs/.",
    )
    parser.add_argument("--version", action="version", version=f"laxray {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    scene.add_parsers(sub)
    search.add_parsers(sub)
    plan.add_parser(sub)
    bench.add_parser(sub)
    suite.add_parser(sub)
    learn.add_parser(sub)
    learn.add_train_parsers(sub)
    train_risk.add_parser(sub)
    train_pose.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``laxray`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        0 on success, 2 on a bad argument or a bad input (the message is on stderr).
    """
    try:
        return _main(argv)
    except KeyboardInterrupt:  # while the parser is built, or a message is printed
        print("laxray: interrupted", file=sys.stderr)
        return 130


def _main(argv: list[str] | None) -> int:
    from ..learn import TorchMissing
    from ..scene import SceneError

    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        sys.stderr.write(parser.format_usage())
        print("laxray: error: no command given; choose one of scene, render, push, demo, "
              "occupancy, search, show, plan, benchmark, suite, dataset, train, "
              "evaluate, train-risk, train-pose "
              "(laxray --help tells more)", file=sys.stderr)
        return EXIT_USAGE
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        sys.stderr.write(exc.usage)
        print(f"laxray: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    try:
        return args.func(args)
    except (CLIError, SceneError, TorchMissing) as exc:
        print(f"laxray: error: {exc}", file=sys.stderr)
    except ValueError as exc:  # e.g. a push the physics refuses to consider
        print(f"laxray: error: {exc}", file=sys.stderr)
    except KeyboardInterrupt:
        print("laxray: interrupted", file=sys.stderr)
        return 130
    except SystemError as exc:
        # Ctrl-C while a compiled (numba) kernel runs surfaces as a SystemError whose cause is
        # the KeyboardInterrupt
        from ..bench.runner import caused_by_interrupt

        if caused_by_interrupt(exc):
            print("laxray: interrupted", file=sys.stderr)
            return 130
        raise
    except BrokenPipeError:  # e.g. `laxray search ... --json | head`: the reader went away
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes
        except (OSError, ValueError, io.UnsupportedOperation):
            pass
        return 1
    return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
