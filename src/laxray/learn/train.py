"""Training the occupancy network on a ``laxray dataset`` folder, and X-RAY's metrics.

The label of an image is its exact occupancy scaled to peak 1 (``occupancy / occupancy.max()``);
the loss is per-pixel binary cross-entropy on it plus a soft-IoU term (the occupied area is a
small part of the image). Images are mirrored left-right at random: a mirrored shelf seen by
the mirrored camera is as valid a scene, and its label is the mirrored label.

Metrics (:func:`metrics`), per image and then averaged: both maps scaled to peak 1 and
binarised at ``threshold`` (0.1 by default: "the target may be here", the support DER-n's
entropy depends on); ``iou`` of the two binary maps, ``accuracy`` the share of pixels on which
they agree; ``iou50`` the IoU at 0.5; ``soft_iou`` the threshold-free ``sum min / sum max`` of
the two maps. The LAX-RAY paper does not state its threshold; ours is chosen as above and kept.

Every epoch writes a checkpoint (``OUT.ckpt``: weights, optimiser, schedule, history, random
state) atomically; ``resume=True`` continues from it. The weights file ``OUT`` holds the
epoch with the best validation IoU, with the command, data and figures in its metadata.
"""

from __future__ import annotations

import io
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import require_torch
from .model import InputNorm, ModelConfig, build, encode, predict

THRESHOLD = 0.1


class DataError(ValueError):
    """A dataset folder that cannot be trained or evaluated on."""


@dataclass
class Split:
    """The images of one dataset folder, in memory as stored (compact integer types)."""

    depth_mm: np.ndarray
    target_mask: np.ndarray
    target_size: np.ndarray
    occupancy: np.ndarray
    visible_fraction: np.ndarray
    manifest: dict[str, Any]
    folder: str

    def __len__(self) -> int:
        return len(self.depth_mm)

    def batch(self, idx: np.ndarray, flip: np.ndarray | None = None,
              norm: InputNorm | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Network input and peak-1 labels of images ``idx`` (mirrored where ``flip``)."""
        norm = norm or InputNorm()
        depth = self.depth_mm[idx].astype(np.float32) / 1000.0
        mask = self.target_mask[idx]
        occ = self.occupancy[idx].astype(np.float32)
        if flip is not None and flip.any():
            depth[flip] = depth[flip][:, :, ::-1]
            mask = mask.copy()
            mask[flip] = mask[flip][:, :, ::-1]
            occ[flip] = occ[flip][:, :, ::-1]
        peak = occ.reshape(len(idx), -1).max(axis=1)
        label = occ / np.maximum(peak, 1.0)[:, None, None]
        return encode(depth, mask, self.target_size[idx], norm), label


def load_split(folder: str | os.PathLike) -> Split:
    """Every image of a dataset folder written by ``laxray dataset``.

    Raises
    ------
    DataError
        When the folder has no manifest, the manifest is not a dataset's, or a shard is
        missing, damaged or not what the manifest says.
    """
    import hashlib

    from .dataset import FORMAT

    root = Path(folder)
    path = root / "manifest.json"
    if not path.is_file():
        raise DataError(f"{root} is not a dataset folder (no manifest.json; make one with "
                        "laxray dataset)")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DataError(f"{path} is not a readable manifest: {exc}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise DataError(f"{path} is not a laxray occupancy dataset manifest")
    shards = manifest.get("shards") or []
    if not shards:
        raise DataError(f"{root} holds no shards yet")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in (
        "depth_mm", "target_mask", "target_size", "occupancy", "visible_fraction")}
    for rec in shards:
        f = root / rec["file"]
        try:
            data = f.read_bytes()
        except OSError as exc:
            raise DataError(f"cannot read shard {f}: {exc.strerror or exc}") from None
        if hashlib.sha256(data).hexdigest() != rec.get("sha256"):
            raise DataError(f"shard {f} does not match its checksum in the manifest (damaged "
                            "or replaced); rerun the laxray dataset command to rewrite it")
        with np.load(io.BytesIO(data)) as z:
            for k in parts:
                parts[k].append(z[k])
    arrays = {k: np.concatenate(v) for k, v in parts.items()}
    return Split(**arrays, manifest=manifest, folder=str(root))


def metrics(pred: np.ndarray, label: np.ndarray, threshold: float = THRESHOLD,
            ) -> dict[str, np.ndarray]:
    """Per-image X-RAY metrics of predicted and true occupancy maps (any positive scale).

    Parameters
    ----------
    pred, label : numpy.ndarray
        ``(n, h, w)`` non-negative maps; each is scaled to peak 1 here.
    threshold : float
        Binarisation level of the peak-1 maps for ``iou`` and ``accuracy``.

    Returns
    -------
    dict
        ``iou``, ``accuracy``, ``iou50``, ``soft_iou``: arrays of ``n`` values.
    """
    def peak1(a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64)
        m = a.reshape(len(a), -1).max(axis=1)
        return a / np.where(m > 0, m, 1.0)[:, None, None]

    p, y = peak1(pred), peak1(label)

    def iou(t: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = p >= t, y >= t
        inter = (a & b).sum(axis=(1, 2))
        union = (a | b).sum(axis=(1, 2))
        return np.where(union > 0, inter / np.maximum(union, 1), 1.0), (a == b).mean(axis=(1, 2))

    i10, acc = iou(threshold)
    i50, _ = iou(0.5)
    soft = np.minimum(p, y).sum(axis=(1, 2)) / np.maximum(np.maximum(p, y).sum(axis=(1, 2)),
                                                          1e-12)
    return {"iou": i10, "accuracy": acc, "iou50": i50, "soft_iou": soft}


def evaluate(model: Any, split: Split, norm: InputNorm, batch_size: int = 16,
             ) -> dict[str, float]:
    """Mean metrics of ``model`` on every image of ``split`` (and split by visibility)."""
    model.eval()
    per: dict[str, list[np.ndarray]] = {}
    for i in range(0, len(split), batch_size):
        idx = np.arange(i, min(i + batch_size, len(split)))
        x, y = split.batch(idx, norm=norm)
        for k, v in metrics(predict(model, x, batch_size), y).items():
            per.setdefault(k, []).append(v)
    vals = {k: np.concatenate(v) for k, v in per.items()}
    hidden = split.visible_fraction == 0
    out = {k: float(v.mean()) for k, v in vals.items()}
    if hidden.any():
        out["iou_hidden"] = float(vals["iou"][hidden].mean())
    if (~hidden).any():
        out["iou_visible"] = float(vals["iou"][~hidden].mean())
    out["images"] = len(split)
    return out


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings (recorded in the checkpoint and the weights)."""

    epochs: int = 12
    batch_size: int = 16
    lr: float = 2e-3
    weight_decay: float = 1e-4
    seed: int = 0
    widths: tuple[int, ...] = ModelConfig().widths

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1:
            raise ValueError("epochs and batch size must be at least 1")
        if not self.lr > 0:
            raise ValueError(f"learning rate must be positive, got {self.lr}")


def _loss(torch: Any, logits: Any, label: Any) -> Any:
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, label)
    s = torch.sigmoid(logits)
    inter = torch.minimum(s, label).sum(dim=(1, 2))
    union = torch.maximum(s, label).sum(dim=(1, 2)).clamp_min(1e-6)
    return bce + (1 - inter / union).mean()


def _fit_norm(split: Split) -> InputNorm:
    d = split.depth_mm[: min(len(split), 512)]
    v = d[d > 0].astype(np.float64) / 1000.0
    return InputNorm(float(v.mean()), float(max(v.std(), 1e-3)))


def train(train_dir: str | os.PathLike, val_dir: str | os.PathLike, out: str | os.PathLike,
          config: TrainConfig = TrainConfig(), resume: bool = False,
          log: Callable[[str], None] = print, progress: bool = True,
          command: str = "", test_dir: str | os.PathLike | None = None) -> dict[str, Any]:
    """Train the occupancy network, checkpointing every epoch; returns the weights' metadata.

    Parameters
    ----------
    train_dir, val_dir : str or os.PathLike
        Dataset folders (``laxray dataset --split train`` and ``--split val``).
    out : str or os.PathLike
        Weights file to write; the checkpoint is ``out`` + ``.ckpt``.
    config : TrainConfig
        Optimisation settings; on resume they must match the checkpoint's.
    resume : bool
        Continue from the checkpoint (an existing checkpoint without it is an error).
    log : callable
        Receives one line per epoch.
    progress : bool
        A progress bar over each epoch's batches.
    command : str
        Recorded in the weights' metadata.
    test_dir : str or os.PathLike, optional
        A test split (read before training starts), on which the best epoch is measured at
        the end (``meta["test"]``).
    """
    torch = require_torch()
    from ..scene import write_atomic
    from .model import save

    out = Path(out)
    ckpt_path = out.with_name(out.name + ".ckpt")
    if ckpt_path.exists() and not resume:
        raise DataError(f"{ckpt_path} exists (an earlier run); pass --resume to continue it, "
                        "or remove it to start over")
    if resume and not ckpt_path.exists():
        raise DataError(f"nothing to resume: {ckpt_path} does not exist")
    tr, va = load_split(train_dir), load_split(val_dir)
    te = load_split(test_dir) if test_dir is not None else None
    torch.set_num_threads(os.cpu_count() or 1)
    torch.manual_seed(config.seed)
    model = build(ModelConfig(tuple(config.widths)))
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    steps_per_epoch = math.ceil(len(tr) / config.batch_size)
    total = config.epochs * steps_per_epoch
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=config.lr, total_steps=total,
                                                pct_start=0.1)
    norm = _fit_norm(tr)
    history: list[dict[str, Any]] = []
    start_epoch, elapsed, best = 0, 0.0, -1.0
    rng = np.random.default_rng(config.seed)
    if resume:
        try:  # plain data and tensors only: reading a checkpoint never runs code from it
            ck = torch.load(ckpt_path, map_location="cpu", weights_only=True)
        except Exception as exc:  # torch raises many kinds for a damaged file
            raise DataError(f"{ckpt_path} is not a readable checkpoint ({type(exc).__name__}); "
                            "remove it to start over") from None
        if ck["config"] != _config_dict(config):
            raise DataError(f"{ckpt_path} was made with other settings ({ck['config']}); "
                            "resume with the same ones")
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        history, start_epoch, elapsed = ck["history"], ck["epoch"], ck["elapsed"]
        best = max((h["val"]["iou"] for h in history), default=-1.0)
        norm = InputNorm(**ck["norm"])
        rng.bit_generator.state = ck["rng"]
        torch.set_rng_state(ck["torch_rng"])
        log(f"resumed from {ckpt_path} after epoch {start_epoch}")
    data_meta = {"train": _data_meta(tr), "val": _data_meta(va)}
    for epoch in range(start_epoch, config.epochs):
        t0 = time.perf_counter()
        model.train()
        order = rng.permutation(len(tr))
        flips = rng.random(len(tr)) < 0.5
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=steps_per_epoch, desc=f"epoch {epoch + 1}/{config.epochs}",
                       unit="batch", dynamic_ncols=True, leave=False)
        losses = []
        for s in range(steps_per_epoch):
            idx = order[s * config.batch_size:(s + 1) * config.batch_size]
            x, y = tr.batch(np.sort(idx), flips[np.sort(idx)], norm)
            loss = _loss(torch, model(torch.from_numpy(x)), torch.from_numpy(y))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            losses.append(float(loss.detach()))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4f}")
        if bar is not None:
            bar.close()
        val = evaluate(model, va, norm, config.batch_size)
        dt = time.perf_counter() - t0
        elapsed += dt
        history.append({"epoch": epoch + 1, "train_loss": float(np.mean(losses)), "val": val,
                        "seconds": dt})
        meta = {"command": command, "data": data_meta, "train": _config_dict(config),
                "history": history, "epochs_done": epoch + 1, "wall_seconds": elapsed,
                "threads": torch.get_num_threads()}
        if val["iou"] > best:
            best = val["iou"]
            save(out, model, norm, {**meta, "epoch": epoch + 1, "val": val})
        buf = io.BytesIO()
        torch.save({"config": _config_dict(config), "model": model.state_dict(),
                    "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                    "history": history, "epoch": epoch + 1, "elapsed": elapsed,
                    "norm": {"depth_mean": norm.depth_mean, "depth_std": norm.depth_std},
                    "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state()}, buf)
        write_atomic(ckpt_path, buf.getvalue())
        log(f"epoch {epoch + 1}/{config.epochs}: train loss {np.mean(losses):.4f}, "
            f"val IoU {val['iou']:.3f} (hidden {val.get('iou_hidden', float('nan')):.3f}), "
            f"accuracy {val['accuracy']:.3f}, IoU@0.5 {val['iou50']:.3f}, soft IoU "
            f"{val['soft_iou']:.3f}; {dt:.0f} s")
    from .model import load

    # the best epoch's weights, with the whole run's history and time in their metadata
    best_model, best_norm, meta = load(out)
    meta.update({"history": history, "epochs_done": len(history), "wall_seconds": elapsed})
    if te is not None:
        meta["test"] = evaluate(best_model, te, best_norm, config.batch_size)
    save(out, best_model, best_norm, meta)
    return meta


def _config_dict(config: TrainConfig) -> dict[str, Any]:
    return {"epochs": config.epochs, "batch_size": config.batch_size, "lr": config.lr,
            "weight_decay": config.weight_decay, "seed": config.seed,
            "widths": list(config.widths)}


def _data_meta(split: Split) -> dict[str, Any]:
    m = split.manifest
    return {"folder": split.folder, "images": len(split), "split": m["spec"]["split"],
            "scenes": sum(s["scenes"] for s in m["shards"]), "seed": m["spec"]["seed"],
            "hidden_images": int((split.visible_fraction == 0).sum())}
