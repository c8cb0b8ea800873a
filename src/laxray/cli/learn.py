"""``laxray dataset``, ``train`` and ``evaluate``: training data and the occupancy network."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..bench.runner import caused_by_interrupt
from .common import (
    CLIError,
    add_run_options,
    check_out_folder,
    check_output_file,
    check_run_options,
    command_line,
    plural,
    positive_int_arg,
    seed_arg,
)

DEFAULT_OUT = "laxray-data"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``dataset`` to the ``laxray`` subcommands."""

    p = sub.add_parser(
        "dataset", help="make training data for learned occupancy",
        description="Generate FOSS scenes (2-8 occluders, the five cuboid targets of aspect "
                    "1:2 to 4:1), render each from VIEWS random camera poses (about half of "
                    "the images with the target hidden), and label every image with its exact "
                    "occupancy. Writes compressed shards and OUT/manifest.json; the same "
                    "command gives the same data, and a rerun completes an interrupted one. "
                    "The test split uses other occluders (prisms, taller and wider bodies).")
    p.add_argument("--scenes", type=positive_int_arg, required=True, metavar="N",
                   help="number of scenes (each gives VIEWS images)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"dataset folder (default {DEFAULT_OUT})")
    p.add_argument("--split", choices=("train", "val", "test"), default="train",
                   help="train and val: the paper's occluders; test: held-out ones")
    p.add_argument("--seed", type=seed_arg, default=0, help="root seed (default 0)")
    p.add_argument("--views", type=positive_int_arg, default=5, metavar="N",
                   help="camera poses per scene (default 5, as the paper)")
    p.add_argument("--shard-size", type=positive_int_arg, default=16, metavar="N",
                   help="scenes per shard file (default 16)")
    p.add_argument("--bare-shelf", action="store_true",
                   help="zero the labels on pixels that show the bare shelf at its own depth, "
                        "as exact occupancy does (default: the plain pose counts the shipped "
                        "network was trained on; it zeroes those pixels at inference)")
    add_run_options(p)
    p.set_defaults(func=cmd_dataset)
    return p


def cmd_dataset(args: argparse.Namespace) -> int:
    """Make (or complete) the dataset and say where it went."""
    import os

    from ..learn.dataset import DatasetSpec, check_existing, make_dataset

    check_run_options(args)
    folder = Path(args.out)
    check_out_folder(folder)
    spec = DatasetSpec(args.split, args.scenes, args.seed, args.views, args.shard_size,
                       bare_shelf=args.bare_shelf)
    try:
        check_existing(folder, spec)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=spec.scenes, unit="scene", desc="dataset", dynamic_ncols=True)
    command = command_line("dataset")
    try:
        manifest = make_dataset(folder, spec, workers=args.workers or os.cpu_count() or 1,
                                backend=args.backend, address=args.address,
                                progress=bar.update if bar else None, command=command)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    except (KeyboardInterrupt, SystemError) as exc:  # SystemError: Ctrl-C in a numba kernel
        if not caused_by_interrupt(exc):
            raise
        print(f"laxray: interrupted; the shards written so far are kept in {folder}; run "
              "the same command to complete the dataset", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    print(f"wrote {folder}/: {manifest['images']} images ({manifest['hidden_images']} with the "
          f"target hidden) from {spec.scenes} {spec.split} scenes in "
          f"{plural(len(manifest['shards']), 'shard')}; manifest.json describes them")
    return 0


def _data_folders(data: Path, val: str | None, test: str | None,
                  ) -> tuple[Path, Path, Path | None]:
    """The train, val and (optional) test folders of ``--data`` / ``--val`` / ``--test``."""

    if (data / "manifest.json").exists():
        if val is None:
            raise CLIError(f"{data} is one dataset split; give the validation split with --val "
                           "(or pass a folder holding train/ and val/)")
        return data, Path(val), Path(test) if test else None
    if not (data / "train").is_dir():
        raise CLIError(f"{data} holds neither a dataset (manifest.json) nor train/ and val/ "
                       "folders; make them with laxray dataset --split train|val|test")
    v = Path(val) if val else data / "val"
    t = Path(test) if test else (data / "test" if (data / "test" / "manifest.json").exists()
                                 else None)
    return data / "train", v, t


def add_train_parsers(sub: argparse._SubParsersAction) -> None:
    """Add ``train`` and ``evaluate`` to the ``laxray`` subcommands."""

    p = sub.add_parser(
        "train", help="train the occupancy network on a dataset",
        description="Train the occupancy network (a small U-Net, plain torch) on exact labels "
                    "made by laxray dataset. DATA is a folder holding train/ and val/ (and "
                    "optionally test/) dataset folders, or one split with --val naming the "
                    "validation split. Validates every epoch (IoU, accuracy, IoU at 0.5, soft "
                    "IoU), keeps the best epoch in OUT and a checkpoint in OUT.ckpt (continue "
                    "with --resume), and evaluates the best epoch on the test split at the end. "
                    "Needs torch: pip install 'laxray[learn]'.")
    p.add_argument("--data", required=True, metavar="DIR", help="dataset folder (see above)")
    p.add_argument("--val", default=None, metavar="DIR", help="validation split folder")
    p.add_argument("--test", default=None, metavar="DIR", help="test split folder")
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="weights file to write")
    p.add_argument("--epochs", type=positive_int_arg, default=12, metavar="N",
                   help="passes over the training data (default %(default)s)")
    p.add_argument("--batch-size", type=positive_int_arg, default=16, metavar="N",
                   help="images per step (default %(default)s)")
    p.add_argument("--lr", type=float, default=2e-3, help="peak learning rate (default 2e-3)")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    p.add_argument("--resume", action="store_true", help="continue from OUT.ckpt")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "evaluate", help="measure an occupancy network on a dataset split",
        description="X-RAY's metrics of a network on every image of a dataset split: IoU and "
                    "accuracy of the maps binarised at 0.1 of their peak, IoU at 0.5, soft "
                    "IoU, and the IoU on hidden and on partly visible targets.")
    p.add_argument("--data", required=True, metavar="DIR", help="dataset split folder")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="weights file (default: the ones shipped with laxray)")
    p.set_defaults(func=cmd_evaluate)


def _format_metrics(m: dict) -> str:
    return (f"IoU {m['iou']:.3f} (hidden targets {m.get('iou_hidden', float('nan')):.3f}, "
            f"partly visible {m.get('iou_visible', float('nan')):.3f}), accuracy "
            f"{m['accuracy']:.3f}, IoU@0.5 {m['iou50']:.3f}, soft IoU {m['soft_iou']:.3f} "
            f"over {m['images']} images")


def cmd_train(args: argparse.Namespace) -> int:
    """Train, print a line per epoch and the final figures."""
    from ..learn import TorchMissing, require_torch
    from ..learn.train import DataError, TrainConfig, train

    try:
        require_torch()
    except TorchMissing as exc:
        raise CLIError(str(exc)) from None
    out = check_output_file(args.out)
    if out.suffix != ".pt":
        raise CLIError(f"--out {out}: give a file name ending in .pt")
    train_dir, val_dir, test_dir = _data_folders(Path(args.data), args.val, args.test)
    try:
        config = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
                             seed=args.seed)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    command = command_line("train")
    try:
        meta = train(train_dir, val_dir, out, config, resume=args.resume,
                     progress=not args.no_progress, command=command,
                     log=lambda line: print(line, flush=True), test_dir=test_dir)
    except DataError as exc:
        raise CLIError(str(exc)) from None
    except (KeyboardInterrupt, SystemError) as exc:  # SystemError: Ctrl-C in a numba kernel
        if not caused_by_interrupt(exc):
            raise
        print(f"laxray: interrupted; continue with the same command and --resume (the "
              f"checkpoint is {out}.ckpt)", file=sys.stderr)
        return 130
    print(f"wrote {out}: best epoch {meta['epoch']} of {meta['epochs_done']}, "
          f"{meta['wall_seconds'] / 60:.1f} min of training")
    print(f"validation: {_format_metrics(meta['val'])}")
    if "test" in meta:
        print(f"test: {_format_metrics(meta['test'])}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Print the metrics of a network on a split."""
    from ..learn import TorchMissing
    from ..learn.train import DataError, evaluate, load_split

    try:
        from ..perception.learned import LearnedOccupancy

        occ = LearnedOccupancy(args.weights)
        split = load_split(args.data)
    except (TorchMissing, DataError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    m = evaluate(occ.model, split, occ.norm)
    print(f"{occ.weights} on {args.data} ({split.manifest['spec']['split']} split): "
          f"{_format_metrics(m)}")
    return 0
