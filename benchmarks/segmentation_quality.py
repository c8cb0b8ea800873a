"""Quality and speed of depth-discontinuity segmentation and colour target detection.

Run from the repository root::

    python benchmarks/segmentation_quality.py               # 50 scenes per occluder count
    python benchmarks/segmentation_quality.py --scenes 200

Scenes come from the paper's distribution (2, 4, 6, 8 occluders; the target may be visible),
rendered at 256 x 256. Each scene is segmented from depth alone in five conditions: the
default camera; a jittered camera (the paper's random camera positions); a jittered camera
with depth noise of 1 mm at 1 m growing as depth squared (``noise=0.001``); 2 % of the
readings dropped (NaN); and the jittered camera seen through laxray's PrimeSense-like sensor
model (:data:`laxray.robot.sensor.PRIMESENSE`: quadratic noise, quantisation, shadows, dropouts;
segmented with ``noise=PRIMESENSE.effective_sigma`` and the noisy colour image, after filling
missing readings from their colour-matched neighbours as ``robot_view`` does
(:func:`laxray.perception.fill.fill_missing`; ``--no-fill`` to skip); drawn from its own random
stream, so the other columns do not depend on it), where pixels left without a reading count
against the IoU.
The score is the mean IoU over visible bodies (at least 20 pixels) of the best-matching
region (:func:`laxray.perception.segment.segmentation_iou`), averaged over scenes. Target
detection is the IoU of :func:`~laxray.perception.segment.detect_target` with the true
visible target mask, over the scenes where at least 20 target pixels are visible (also on
the PrimeSense model's noisy colour image).
The project's aim: mean IoU >= 0.9.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import numpy as np
from speed_search import machine

from laxray import generate_scene, render
from laxray.perception.fill import fill_missing
from laxray.perception.segment import detect_target, segment_depth, segmentation_iou
from laxray.render import background
from laxray.robot.sensor import PRIMESENSE

CONDITIONS = ("default camera", "jittered camera", "jittered + noise", "2 % dropped",
              "PrimeSense model")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=50, help="scenes per count (default 50)")
    ap.add_argument("--seed", type=int, default=90000, help="first scene seed")
    ap.add_argument("--depth-only", action="store_true",
                    help="segment the PrimeSense frames from depth alone (as before colour)")
    ap.add_argument("--no-fill", action="store_true",
                    help="leave the PrimeSense frames' missing readings unfilled (as before)")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"command: python {shlex.join(sys.argv)}")
    rng = np.random.default_rng(args.seed)
    sensor_rng = np.random.default_rng([args.seed, 1])
    counts = (2, 4, 6, 8)
    scores = {(c, k): [] for c in counts for k in CONDITIONS}
    det: list[float] = []
    det_noisy: list[float] = []
    read_only: list[float] = []
    false_pos = hidden = 0
    times: list[float] = []
    times_rgb: list[float] = []
    with_rgb: list[float] = []
    n_missing = n_filled = n_close = n_far_body = 0
    seed = args.seed
    for c in counts:
        for _ in range(args.scenes):
            seed += 1
            scene = generate_scene(c, seed, max_visible=1.0)
            obs = render(scene)
            t0 = time.perf_counter()
            lab = segment_depth(obs.depth, obs.camera, obs.shelf)
            times.append(time.perf_counter() - t0)
            scores[(c, CONDITIONS[0])].append(segmentation_iou(lab, obs.segmentation)[0])
            t0 = time.perf_counter()
            lab = segment_depth(obs.depth, obs.camera, obs.shelf, rgb=obs.rgb)
            times_rgb.append(time.perf_counter() - t0)
            with_rgb.append(segmentation_iou(lab, obs.segmentation)[0])

            jit = render(scene, scene.camera.jittered(rng))
            lab = segment_depth(jit.depth, jit.camera, jit.shelf)
            scores[(c, CONDITIONS[1])].append(segmentation_iou(lab, jit.segmentation)[0])

            z = jit.depth.astype(np.float64)
            noisy = z + rng.normal(0.0, 0.001, z.shape) * z**2
            lab = segment_depth(noisy, jit.camera, jit.shelf, noise=0.001)
            scores[(c, CONDITIONS[2])].append(segmentation_iou(lab, jit.segmentation)[0])

            holes = obs.depth.astype(np.float64)
            holes[rng.random(holes.shape) < 0.02] = np.nan
            lab = segment_depth(holes, obs.camera, obs.shelf)
            scores[(c, CONDITIONS[3])].append(segmentation_iou(lab, obs.segmentation)[0])

            depth_n, rgb_n = PRIMESENSE.apply(jit.depth, jit.rgb, sensor_rng, jit.camera)
            depth_s = depth_n
            if not args.no_fill:
                depth_s, done = fill_missing(depth_n, rgb_n,
                                             shelf_depth=background(jit.camera, jit.shelf)[0])
                n_missing += int((~np.isfinite(depth_n)).sum())
                n_filled += int(done.sum())
                rel = (depth_s[done] - jit.depth[done]) / jit.depth[done]
                n_close += int((np.abs(rel) <= 0.02).sum())
                n_far_body += int(((rel > 0.02) & (jit.segmentation[done] > 0)).sum())
            lab = segment_depth(depth_s, jit.camera, jit.shelf, noise=PRIMESENSE.effective_sigma,
                                rgb=None if args.depth_only else rgb_n)
            scores[(c, CONDITIONS[4])].append(segmentation_iou(lab, jit.segmentation)[0])
            # the same, judged only where the sensor gave a reading (holes are nobody's)
            truth_read = np.where(np.isfinite(depth_n), jit.segmentation, 0)
            read_only.append(segmentation_iou(np.where(np.isfinite(depth_n), lab, 0),
                                              truth_read)[0])
            if jit.target_mask.sum() >= 20:
                m = detect_target(rgb_n)
                det_noisy.append(float((m & jit.target_mask).sum() / (m | jit.target_mask).sum()))

            mask, truth = detect_target(obs.rgb), obs.target_mask
            if truth.sum() >= 20:
                det.append(float((mask & truth).sum() / (mask | truth).sum()))
            elif truth.sum() == 0:
                hidden += 1
                false_pos += bool(mask.any())

    print()
    print("mean IoU of depth segmentation over visible bodies (mean over scenes; worst scene)")
    print()
    print("| occluders | " + " | ".join(CONDITIONS) + " |")
    print("|---" * (len(CONDITIONS) + 1) + "|")
    for c in (*counts, "all"):
        row = []
        for k in CONDITIONS:
            v = [x for cc in counts for x in scores[(cc, k)] if c == "all" or cc == c]
            row.append(f"{np.nanmean(v):.3f} ({np.nanmin(v):.2f})")
        print(f"| {c} | " + " | ".join(row) + " |")
    print()
    allv = [x for cc in counts for x in scores[(cc, CONDITIONS[0])]]
    ok = np.nanmean(allv) >= 0.9
    print(f"aim mean IoU >= 0.9 (default camera): {np.nanmean(allv):.3f} "
          f"{'PASS' if ok else 'FAIL'}")
    print(f"PrimeSense model, IoU over the pixels with a reading only: "
          f"{np.nanmean(read_only):.3f} (worst {np.nanmin(read_only):.2f})")
    if n_missing:
        print(f"PrimeSense model, missing readings filled: {n_filled} of {n_missing} "
              f"({100 * n_filled / n_missing:.1f} %), {100 * n_close / max(n_filled, 1):.1f} % "
              f"of them within 2 % of the true depth, {n_far_body} set more than 2 % behind "
              f"a body's true surface")
    print(f"default camera, depth and colour (rgb=): {np.nanmean(with_rgb):.3f} "
          f"(worst {np.nanmin(with_rgb):.2f})")
    print(f"segment_depth time, 256 x 256, median: {1000 * np.median(times[1:]):.2f} ms; "
          f"with rgb= {1000 * np.median(times_rgb[1:]):.2f} ms")
    print(f"target detection IoU (target >= 20 px visible, {len(det)} scenes): mean "
          f"{np.mean(det):.3f}, worst {np.min(det):.3f}; false detections on {false_pos} of "
          f"{hidden} scenes with the target hidden")
    print(f"target detection IoU on the PrimeSense model's colour image ({len(det_noisy)} "
          f"scenes): mean {np.mean(det_noisy):.3f}, worst {np.min(det_noisy):.3f}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
