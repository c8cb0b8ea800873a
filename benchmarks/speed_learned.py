"""CPU inference speed of the occupancy network: milliseconds per 256 x 256 image in batches.

Run from the repository root (needs torch: ``pip install -e '.[learn]'``)::

    python benchmarks/speed_learned.py                 # the shipped weights, batch 16
    python benchmarks/speed_learned.py --weights model.pt --batch 16 --repeats 30

Times the whole of :meth:`LearnedOccupancy.distributions` (input encoding, the network, the
cut and normalisation) on rendered FOSS observations; the median over ``repeats`` batches is
reported per image. Target from the project's issues: <= 15 ms per image in a batch of 16.
Also reports a single image (batch 1), which is what one step of a search costs.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import numpy as np
from speed_search import machine

TARGET_MS = 15.0


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    from laxray import generate_scene, render
    from laxray.perception.learned import LearnedOccupancy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", default=None, help="weights file (default: the shipped one)")
    ap.add_argument("--batch", type=int, default=16, help="images per batch (default 16)")
    ap.add_argument("--repeats", type=int, default=20, help="timed batches (default 20)")
    args = ap.parse_args(argv)
    occ = LearnedOccupancy(args.weights, batch_size=args.batch)
    print(f"machine: {machine()}, torch {occ.torch.__version__} with "
          f"{occ.torch.get_num_threads()} threads")
    print(f"command: python {shlex.join(sys.argv)}")
    print(f"weights: {occ.weights}")
    obs = [render(generate_scene(6, 3000 + k)).without_truth() for k in range(args.batch)]
    depth = np.stack([o.depth for o in obs])
    mask = np.stack([o.target_mask for o in obs])
    size = obs[0].target_size
    h, w = depth.shape[1:]
    occ.distributions(depth, mask, size)  # warm-up
    rows = []
    for n in (args.batch, 1):
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            occ.distributions(depth[:n], mask[:n], size)
            times.append(time.perf_counter() - t)
        rows.append((n, 1000 * float(np.median(times)) / n))
    print(f"\n| batch | ms per {w} x {h} image (median of {args.repeats}) | target |")
    print("|---|---|---|")
    ok = True
    for n, ms in rows:
        if n == args.batch:
            verdict = "PASS" if ms <= TARGET_MS else "FAIL"
            ok = ok and ms <= TARGET_MS
            print(f"| {n} | {ms:.1f} | <= {TARGET_MS:.0f} ms: {verdict} |")
        else:
            print(f"| {n} | {ms:.1f} | (one search step) |")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
