"""The shipped occupancy network against exact labels, with and without bare-shelf zeroing.

Run from the repository root (needs torch: ``pip install -e '.[learn]'``)::

    python benchmarks/learned_bare_shelf.py                 # 40 val and 40 test scenes
    python benchmarks/learned_bare_shelf.py --scenes 100 --seed 23

The images are made as ``laxray dataset`` makes them (:func:`laxray.learn.dataset.scene_samples`,
five camera poses per scene, depth stored in whole millimetres) under a root seed that the
shipped network's data did not use (0), for the ``val`` split (the paper's occluders) and the
``test`` split (held-out occluders). Each image has two exact labels: the plain pose counts the
network was trained on (``bare_shelf=False``, the old labels) and the pose counts zeroed on the
pixels that show the bare shelf at its own depth (the new exact occupancy). The network's map is
scored against both, as it is and with the same zeroing applied to it at inference (from the
stored image alone: its millimetre depth, camera and target mask), with X-RAY's metrics as
``laxray evaluate`` computes them (:func:`laxray.learn.train.metrics`: IoU of the peak-1 maps
binarised at 0.1, accuracy, IoU at 0.5, soft IoU).
"""

from __future__ import annotations

import argparse
import shlex
import sys

import numpy as np
from speed_search import machine

from laxray import Camera, Shelf
from laxray.learn.dataset import DatasetSpec, scene_samples
from laxray.learn.model import encode, predict
from laxray.learn.train import metrics
from laxray.perception.learned import BARE_TOL, LearnedOccupancy
from laxray.perception.occupancy import bare_shelf_pixels


def images(split: str, scenes: int, seed: int) -> dict[str, np.ndarray]:
    """The images of ``scenes`` scenes with old and new labels and the image's bare pixels."""
    old, new = (DatasetSpec(split, scenes, seed, bare_shelf=b) for b in (False, True))
    out: dict[str, list[np.ndarray]] = {}
    for i in range(scenes):
        for a, b in zip(scene_samples(old, i), scene_samples(new, i), strict=True):
            K = a["K"].astype(float)  # noqa: N806
            cam = Camera(a["depth_mm"].shape[1], a["depth_mm"].shape[0], K[0, 0], K[1, 1],
                         K[0, 2], K[1, 2], a["camera_to_world"].astype(float))
            depth = np.where(a["depth_mm"] > 0, a["depth_mm"] / 1000.0, np.nan)
            bare = bare_shelf_pixels(depth, cam, Shelf(), BARE_TOL, a["target_mask"])
            for key, value in (("depth", a["depth_mm"] / 1000.0), ("mask", a["target_mask"]),
                               ("size", a["target_size"]), ("old", a["occupancy"]),
                               ("new", b["occupancy"]), ("bare", bare),
                               ("hidden", a["visible_fraction"] == 0)):
                out.setdefault(key, []).append(np.asarray(value))
    return {k: np.stack(v) for k, v in out.items()}


def mean(a: np.ndarray) -> float:
    """Mean, NaN when empty (a split without hidden or visible images)."""
    return float(a.mean()) if len(a) else float("nan")


def main(argv: list[str] | None = None) -> int:
    """Run the measurement and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=40, help="scenes per split (default 40)")
    ap.add_argument("--seed", type=int, default=17, help="root seed (default 17)")
    ap.add_argument("--weights", default=None, help="weights file (default: the shipped one)")
    args = ap.parse_args(argv)
    net = LearnedOccupancy(args.weights)
    print(f"machine: {machine()}, torch {net.torch.__version__}")
    print(f"command: python {shlex.join(sys.argv)}")
    print(f"weights: {net.weights}")
    print("\n| split | labels | network output | images | IoU | hidden | partly visible "
          "| accuracy | IoU@0.5 | soft IoU |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for split in ("val", "test"):
        d = images(split, args.scenes, args.seed)
        raw = np.concatenate([
            predict(net.model, encode(d["depth"][i:i + 50].astype(np.float32),
                                      d["mask"][i:i + 50], d["size"][i:i + 50], net.norm),
                    net.batch_size)
            for i in range(0, len(d["depth"]), 50)]).astype(np.float64)
        zeroed = np.where(d["bare"], 0.0, raw)
        for labels in ("old", "new"):
            for name, pred in (("as is", raw), ("bare shelf zeroed", zeroed)):
                m = metrics(pred, d[labels].astype(np.float64))
                h = d["hidden"]
                print(f"| {split} | {labels} | {name} | {len(raw)} | {m['iou'].mean():.3f} "
                      f"| {mean(m['iou'][h]):.3f} | {mean(m['iou'][~h]):.3f} "
                      f"| {m['accuracy'].mean():.3f} | {m['iou50'].mean():.3f} "
                      f"| {m['soft_iou'].mean():.3f} |")
        share = (d["old"] * d["bare"]).sum(axis=(1, 2)) / d["old"].sum(axis=(1, 2))
        print(f"| {split} | old labels' share of mass on the bare shelf: median "
              f"{100 * np.median(share):.1f} %, max {100 * share.max():.1f} % | | | | | | | | |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
