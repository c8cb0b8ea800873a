"""The ``laxray dataset`` command (registered by :mod:`laxray.cli`)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

DEFAULT_OUT = "laxray-data"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``dataset`` to the ``laxray`` subcommands."""
    from ..bench.command import add_run_options
    from ..cli import _grid_count as _positive_int
    from ..cli import _seed

    p = sub.add_parser(
        "dataset", help="make training data for learned occupancy",
        description="Generate FOSS scenes (2-8 occluders, the five cuboid targets of aspect "
                    "1:2 to 4:1), render each from VIEWS random camera poses (about half of "
                    "the images with the target hidden), and label every image with its exact "
                    "occupancy. Writes compressed shards and OUT/manifest.json; the same "
                    "command gives the same data, and a rerun completes an interrupted one. "
                    "The test split uses other occluders (prisms, taller and wider bodies).")
    p.add_argument("--scenes", type=_positive_int, required=True, metavar="N",
                   help="number of scenes (each gives VIEWS images)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"dataset folder (default {DEFAULT_OUT})")
    p.add_argument("--split", choices=("train", "val", "test"), default="train",
                   help="train and val: the paper's occluders; test: held-out ones")
    p.add_argument("--seed", type=_seed, default=0, help="root seed (default 0)")
    p.add_argument("--views", type=_positive_int, default=5, metavar="N",
                   help="camera poses per scene (default 5, as the paper)")
    p.add_argument("--shard-size", type=_positive_int, default=16, metavar="N",
                   help="scenes per shard file (default 16)")
    add_run_options(p)
    p.set_defaults(func=cmd_dataset)
    return p


def cmd_dataset(args: argparse.Namespace) -> int:
    """Make (or complete) the dataset and say where it went."""
    import os

    from ..bench.command import _check_out, check_run_options
    from ..cli import CLIError
    from .dataset import DatasetSpec, _check_existing, make_dataset

    check_run_options(args)
    folder = Path(args.out)
    _check_out(folder)
    spec = DatasetSpec(args.split, args.scenes, args.seed, args.views, args.shard_size)
    try:
        _check_existing(folder, spec)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=spec.scenes, unit="scene", desc="dataset", dynamic_ncols=True)
    command = "laxray " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["dataset"] else \
        "laxray dataset"
    try:
        manifest = make_dataset(folder, spec, workers=args.workers or os.cpu_count() or 1,
                                backend=args.backend, address=args.address,
                                progress=bar.update if bar else None, command=command)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    except KeyboardInterrupt:
        print(f"laxray: interrupted; the shards written so far are kept in {folder}; run "
              "the same command to complete the dataset", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    print(f"wrote {folder}/: {manifest['images']} images ({manifest['hidden_images']} with the "
          f"target hidden) from {spec.scenes} {spec.split} scenes in "
          f"{len(manifest['shards'])} shards; manifest.json describes them")
    return 0
