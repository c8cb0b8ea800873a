"""The ``laxray train-risk`` command: refit ``reveal``'s learned risk."""

from __future__ import annotations

import argparse

from .common import (
    CLIError,
    add_training_run_options,
    add_training_scene_options,
    check_l2,
    check_model_out,
    positive_int_arg,
    run_training,
)

DEFAULT_OUT = "risk.json"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``train-risk`` to the ``laxray`` subcommands."""
    from ..learn.risk import DEFAULT_COUNTS, DEFAULT_SEEDS, LABELS, RiskSpec

    d = RiskSpec()
    p = sub.add_parser(
        "train-risk", help="fit reveal's risk model on oracle-labelled FOSS searches",
        description="Search FOSS scenes with reveal (ranking by value alone); at every step "
                    "try its TOP best pushes in the simulator and label each lost when the "
                    "oracle, which sees the scene, then finds no way to reveal the target "
                    "within DEPTH pushes. Fits a logistic regression (or, with --hidden, a "
                    "network of one hidden layer) from what the robot sees "
                    "of each push to that label, prints its leave-one-seed-out AUC and writes "
                    "it as JSON, for reveal's risk_model argument. The "
                    "defaults make the shipped model.")
    add_training_scene_options(
        p, DEFAULT_OUT, DEFAULT_SEEDS, DEFAULT_COUNTS, d.conditions, d.scenes,
        "noiseless FOSS ones (paper, aspect-1:2 ... aspect-4:1, held-out-shapes, "
        "camera-jitter; default: %(default)s)")
    p.add_argument("--top", type=positive_int_arg, default=d.top, metavar="N",
                   help="pushes tried per step (default %(default)s)")
    p.add_argument("--depth", type=positive_int_arg, default=d.depth, metavar="N",
                   help="the oracle's longest sequence (default %(default)s)")
    p.add_argument("--l2", type=float, default=1.0, help="weight penalty (default 1)")
    p.add_argument("--hidden", type=int, default=0, metavar="N",
                   help="hidden tanh units: fit a network of one hidden layer instead of a "
                        "logistic regression (default 0: the regression, as shipped)")
    p.add_argument("--learned-poses", action="store_true",
                   help="search with reveal's learned pose weights and its risk features "
                        "weighted by them: a model for Reveal(learned_poses=True) (the "
                        "shipped risk-poses.json)")
    p.add_argument("--solid", action="store_true",
                   help="search with the poses over seen body points ruled out: a model for "
                        "Reveal(solid=True)")
    p.add_argument("--sweep", action="store_true",
                   help="search with the pushes all the way offered too (a row packed against "
                        "its wall), so that they are labelled: a model for Reveal(sweep=True)")
    p.add_argument("--label", choices=LABELS, default=d.label,
                   help="what a tried push is labelled: lost (the risk model, as shipped in "
                        "risk.json) or shown (the push reveals the target: a model for "
                        "reveal's shown_model, as shipped in shown.json; needs no oracle)")
    p.add_argument("--lanes", action="store_true",
                   help="fit on the lanes features too (the ways in to unmoved bodies that a "
                        "push's moved bodies block, and the same for a row ending at its "
                        "wall; an option under trial, not in the "
                        "shipped models)")
    add_training_run_options(p)
    p.set_defaults(func=cmd_train_risk)
    return p


def cmd_train_risk(args: argparse.Namespace) -> int:
    """Label, fit, write, and say how well the model ranks held-out pushes."""
    import os

    from ..learn.risk import RiskSpec, train_risk
    from ..policy.risk import DEFAULT_FEATURES, FEATURES

    out = check_model_out(args.out, "risk.json")
    check_l2(args.l2)
    if args.hidden < 0:
        raise CLIError(f"--hidden must be 0 or more units, got {args.hidden}")
    try:
        spec = RiskSpec(tuple(args.seeds), tuple(args.counts), args.scenes, args.top,
                        args.depth, conditions=tuple(args.conditions),
                        learned_poses=args.learned_poses, solid=args.solid, sweep=args.sweep,
                        label=args.label)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    model = run_training(
        "train-risk", len(spec.jobs()), args.no_progress,
        lambda progress, command: train_risk(
            spec, workers=args.workers or os.cpu_count() or 1, l2=args.l2, progress=progress,
            command=command, hidden=args.hidden,
            features=FEATURES if args.lanes else DEFAULT_FEATURES))
    model.save(out)
    m = model.meta
    held = m["held_out_auc"]
    print(f"wrote {out}: {m['rows']} pushes labelled ({m[args.label]} {args.label}) from "
          f"{len(spec.jobs())} scenes; held-out AUC "
          f"{'n/a (one seed)' if held is None else f'{held:.3f}'}")
    poses = ("learned_poses=True, " if args.learned_poses else "") + \
        ("solid=True, " if args.solid else "") + ("sweep=True, " if args.sweep else "")
    arg = "shown_model" if args.label == "shown" else "risk_model"
    print(f"use it: Reveal({poses}{arg}={str(out)!r}) (laxray.policy.reveal)")
    return 0
