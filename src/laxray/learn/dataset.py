"""Training data for learned occupancy: FOSS images and their exact occupancy labels.

A dataset is a folder of compressed NumPy shards and a ``manifest.json``. Scene ``i`` of a split
is drawn from ``SeedSequence([seed, split code, i])``: 2 to 8 occluders, one of the five cuboid
targets of Section IV-A (aspect 1:2, 1:1, 2:1, 3:1, 4:1, in turn), the target fully hidden from
the default camera in 70 % of the scenes (at any visibility in the others), then ``views``
random camera poses around the default one (the paper's 5): about half of the images show no
part of the target. The ``train`` and ``val`` splits use the paper's occluders; the
``test`` split uses :data:`~laxray.sim.HELD_OUT_OCCLUDERS` (prisms, taller and wider bodies), so
that generalisation is measured on scenes unlike the training ones.

Each image stores what a network may see and the label it should predict:

``depth_mm`` (uint16, millimetres, 0 = no reading), ``target_mask`` (bool, the target's visible
pixels), ``target_size`` (float32 ``(sx, sy, h)`` metres), ``K`` and ``camera_to_world``
(float32), and ``occupancy`` (uint16): for every pixel, how many enumerated target poses
consistent with the image cover it (:class:`~laxray.perception.occupancy.ExactOccupancy`).
By default (``bare_shelf=False``, the labels the shipped network was trained on) that count
is not zeroed on the pixels that show the bare shelf at its own depth, which the exact
``p_t`` is (:func:`~laxray.perception.occupancy.bare_shelf_pixels`): those pixels follow from
the image alone, and :class:`~laxray.perception.learned.LearnedPerception` zeroes them in
the network's output, so the network need not learn them. ``bare_shelf=True`` stores the
zeroed count, divided by its sum the exact ``p_t``. Also ``scene_index``, ``view`` and
``visible_fraction`` (the true one, for analysis only).

Shards are written atomically, one per ``shard_size`` scenes; a rerun of the same command skips
the shards already written and checks them against the manifest's settings.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

ASPECTS = ("1:2", "1:1", "2:1", "3:1", "4:1")
SPLITS = {"train": 0, "val": 1, "test": 2}
#: Share of scenes drawn with the target hidden from the default camera; the random camera
#: poses uncover some of them, and about half of all images end with the target fully hidden.
HIDDEN_SCENES = 0.7
FORMAT = "laxray-occupancy-dataset"
VERSION = 1


@dataclass(frozen=True)
class DatasetSpec:
    """What a dataset holds (recorded in its manifest)."""

    split: str = "train"
    scenes: int = 100
    seed: int = 0
    views: int = 5
    shard_size: int = 16
    min_occluders: int = 2
    max_occluders: int = 8
    bare_shelf: bool = False

    def __post_init__(self) -> None:
        if self.split not in SPLITS:
            raise ValueError(f"unknown split {self.split!r} (use {', '.join(SPLITS)})")
        for name in ("scenes", "views", "shard_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if not 1 <= self.min_occluders <= self.max_occluders <= 20:
            raise ValueError("occluder counts must satisfy 1 <= min <= max <= 20")

    @property
    def shards(self) -> int:
        """Number of shards."""
        return -(-self.scenes // self.shard_size)

    def shard_name(self, k: int) -> str:
        """File name of shard ``k``."""
        return f"{self.split}-{k:05d}.npz"


def scene_samples(spec: DatasetSpec, index: int) -> list[dict[str, Any]]:
    """The ``spec.views`` images of scene ``index`` with their labels."""
    from ..perception.occupancy import ExactOccupancy
    from ..render import render, visible_fraction
    from ..sim import HELD_OUT_OCCLUDERS, PAPER_OCCLUDERS, generate_scene

    ss = np.random.SeedSequence([int(spec.seed), SPLITS[spec.split], int(index)])
    choice_ss, scene_ss, view_ss = ss.spawn(3)
    choice = np.random.default_rng(choice_ss)
    n = int(choice.integers(spec.min_occluders, spec.max_occluders + 1))
    hidden = bool(choice.random() < HIDDEN_SCENES)
    rng = np.random.default_rng(view_ss)
    occluders = HELD_OUT_OCCLUDERS if spec.split == "test" else PAPER_OCCLUDERS
    scene = generate_scene(n, scene_ss, target_aspect=ASPECTS[index % len(ASPECTS)],
                           max_visible=0.0 if hidden else 1.0, occluders=occluders)
    shelf = scene.shelf
    hw = shelf.width / 2
    floor = np.array([[-hw, 0, 0], [hw, 0, 0], [-hw, shelf.depth, 0], [hw, shelf.depth, 0]])
    occ = ExactOccupancy(bare_shelf=spec.bare_shelf)
    out = []
    for view in range(spec.views):
        cam = scene.camera.jittered(rng, keep_in_view=floor)
        obs = render(scene, cam)
        seen = obs.without_truth()
        counts, _ = occ.counts(seen)
        depth = np.where(np.isfinite(obs.depth), np.round(obs.depth * 1000.0), 0)
        out.append({
            "depth_mm": np.clip(depth, 0, 65535).astype(np.uint16),
            "target_mask": obs.target_mask.astype(bool),
            "target_size": np.asarray(obs.target_size, dtype=np.float32),
            "K": cam.K.astype(np.float32),
            "camera_to_world": cam.camera_to_world.astype(np.float32),
            "occupancy": np.clip(np.round(counts), 0, 65535).astype(np.uint16),
            "scene_index": np.int32(index),
            "view": np.int8(view),
            "visible_fraction": np.float32(visible_fraction(scene, cam)),
        })
    return out


def build_shard(spec: DatasetSpec, k: int) -> bytes:
    """The ``.npz`` bytes of shard ``k``."""
    samples = []
    for i in range(k * spec.shard_size, min((k + 1) * spec.shard_size, spec.scenes)):
        samples += scene_samples(spec, i)
    arrays = {key: np.stack([s[key] for s in samples]) for key in samples[0]}
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def _shard_job(args: tuple[DatasetSpec, int]) -> tuple[int, bytes]:
    spec, k = args
    return k, build_shard(spec, k)


def check_existing(folder: Path, spec: DatasetSpec) -> dict[str, Any] | None:
    path = folder / "manifest.json"
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not a readable dataset manifest: {exc}") from None
    if manifest.get("format") != FORMAT:
        raise ValueError(f"{path} is not a laxray occupancy dataset manifest")
    # manifests written before the bare_shelf option hold the old labels
    old = manifest.get("spec")
    old = {"bare_shelf": False, **old} if isinstance(old, dict) else old
    if old != asdict(spec):
        raise ValueError(f"{folder} holds a dataset made with other settings "
                         f"({manifest.get('spec')}); use another folder")
    return manifest


def make_dataset(out: str | os.PathLike, spec: DatasetSpec, workers: int = 1,
                 backend: str = "local", address: str | None = None,
                 progress: Callable[[int], None] | None = None,
                 command: str = "") -> dict[str, Any]:
    """Write (or complete) a dataset in ``out`` and return its manifest.

    Parameters
    ----------
    out : str or os.PathLike
        Folder, created if missing.
    spec : DatasetSpec
        What to generate.
    workers : int
        Local processes (1: in this process).
    backend : {"local", "ray"}
        Process pool or Ray tasks (``address`` of a cluster, else a local Ray).
    progress : callable, optional
        Called with the number of scenes in each shard as it is written.
    command : str
        Recorded in the manifest.
    """
    from ..scene import write_atomic

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    old = check_existing(folder, spec)
    done = {s["file"]: s for s in (old or {}).get("shards", [])}
    todo = [k for k in range(spec.shards) if spec.shard_name(k) not in done
            or not (folder / spec.shard_name(k)).exists()]
    records = dict(done)
    if progress:
        progress(sum(r["scenes"] for name, r in done.items() if (folder / name).exists()))

    def finish(k: int, data: bytes) -> None:
        name = spec.shard_name(k)
        write_atomic(folder / name, data)
        n = min((k + 1) * spec.shard_size, spec.scenes) - k * spec.shard_size
        with np.load(io.BytesIO(data)) as z:
            hidden = int((z["visible_fraction"] == 0).sum())
        records[name] = {"file": name, "scenes": n, "images": n * spec.views,
                         "hidden_images": hidden, "sha256": hashlib.sha256(data).hexdigest()}
        _write_manifest(folder, spec, records, command)
        if progress:
            progress(n)

    if backend == "ray":
        from ..bench.runner import start_ray

        ray = start_ray(address)
        remote = ray.remote(_shard_job)
        refs = [remote.remote((spec, k)) for k in todo]
        try:
            while refs:
                ready, refs = ray.wait(refs, num_returns=1)
                finish(*ray.get(ready[0]))
        except BaseException:  # Ctrl-C or a failed shard: the rest is not wanted now
            for r in refs:
                ray.cancel(r, force=True)
            raise
    elif backend != "local":
        raise ValueError(f"unknown backend {backend!r} (use local or ray)")
    elif workers <= 1 or len(todo) <= 1:
        for k in todo:
            finish(k, build_shard(spec, k))
    else:
        from ..bench.runner import worker_pool

        with worker_pool(workers) as ex:  # Ctrl-C stops the workers at once
            for k, data in ex.map(_shard_job, [(spec, k) for k in todo]):
                finish(k, data)
    return _write_manifest(folder, spec, records, command)


def _write_manifest(folder: Path, spec: DatasetSpec, records: dict[str, dict],
                    command: str) -> dict[str, Any]:
    from ..perception.occupancy import DEFAULT_GRID
    from ..scene import write_atomic

    shards = [records[spec.shard_name(k)] for k in range(spec.shards)
              if spec.shard_name(k) in records]
    manifest = {
        "format": FORMAT, "version": VERSION, "spec": asdict(spec),
        "complete": len(shards) == spec.shards,
        "occluders": "held-out" if spec.split == "test" else "paper",
        "aspects": list(ASPECTS),
        "grid": [DEFAULT_GRID.nx, DEFAULT_GRID.ny, DEFAULT_GRID.nrot],
        "arrays": ["depth_mm", "target_mask", "target_size", "K", "camera_to_world",
                   "occupancy", "scene_index", "view", "visible_fraction"],
        "images": sum(s["images"] for s in shards),
        "hidden_images": sum(s["hidden_images"] for s in shards),
        "shards": shards, "command": command,
    }
    write_atomic(folder / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    return manifest


def load_shard(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every array of one shard."""
    with np.load(path) as z:
        return {k: z[k] for k in z.files}
