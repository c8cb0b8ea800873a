"""The occupancy network: a small fully-convolutional U-Net in plain torch, and its weights file.

Input, per image (see :func:`encode`): depth in metres (normalised; 0 where there is no
reading), a validity channel, the target's visible mask, the target size ``(sx, sy, h)`` as
three constant channels, and two pixel-coordinate channels (where a pixel is in the image says
which part of the shelf floor it sees). The network reads the image subsampled by 2, computes
its features from a quarter of the resolution down (a small CPU budget), is conditioned on the
target size a second time at its bottleneck, and returns one logit per input pixel:
``sigmoid(logit)`` estimates the occupancy scaled to peak 1 (the exact label divided by its
maximum); divided by its sum it is the distribution ``p_t``.

The weights file is a plain ``torch.save`` of a dict of tensors, numbers, strings and lists
(``format``, ``version``, ``config``, ``norm``, ``state_dict``, ``meta``), so that it loads with
``torch.load(..., weights_only=True)``: loading never runs code from the file.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import require_torch

FORMAT = "laxray-occupancy-net"
VERSION = 1
#: Input channels: depth, valid, mask, sx, sy, h, u, v.
IN_CHANNELS = 8
#: Metres per unit of the size channels.
SIZE_SCALE = 0.1


class WeightsError(ValueError):
    """A weights file that cannot be used (unreadable, corrupt, or for another network)."""


@dataclass(frozen=True)
class ModelConfig:
    """Architecture of :class:`OccupancyNet`.

    Parameters
    ----------
    widths : tuple of int
        Channels at 1/4, 1/8, 1/16, 1/32 and 1/64 of the input resolution.
    """

    widths: tuple[int, ...] = (16, 32, 48, 64, 96)

    def __post_init__(self) -> None:
        if len(self.widths) < 2 or any(int(w) < 1 for w in self.widths):
            raise ValueError(f"widths must be at least two positive integers, got {self.widths}")


@dataclass(frozen=True)
class InputNorm:
    """How depth is scaled before it enters the network (recorded with the weights)."""

    depth_mean: float = 0.75
    depth_std: float = 0.25


def encode(depth: np.ndarray, mask: np.ndarray, target_size: np.ndarray,
           norm: InputNorm = InputNorm()) -> np.ndarray:
    """Network input for a batch of images.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(n, h, w)`` metres; NaN or 0 where there is no reading.
    mask : numpy.ndarray
        ``(n, h, w)`` bool, the target's visible pixels.
    target_size : numpy.ndarray
        ``(n, 3)`` or ``(3,)``, metres.
    norm : InputNorm
        Depth scaling.

    Returns
    -------
    numpy.ndarray
        ``(n, 8, h, w)`` float32.
    """
    depth = np.asarray(depth, dtype=np.float32)
    if depth.ndim == 2:
        depth = depth[None]
    n, h, w = depth.shape
    mask = np.asarray(mask, dtype=bool).reshape(n, h, w)
    size = np.broadcast_to(np.asarray(target_size, dtype=np.float32).reshape(-1, 3), (n, 3))
    valid = np.isfinite(depth) & (depth > 0)
    x = np.empty((n, IN_CHANNELS, h, w), dtype=np.float32)
    x[:, 0] = np.where(valid, (np.where(valid, depth, 0) - norm.depth_mean) / norm.depth_std, 0)
    x[:, 1] = valid
    x[:, 2] = mask
    x[:, 3:6] = (size / SIZE_SCALE)[:, :, None, None]
    x[:, 6] = np.linspace(-1, 1, w, dtype=np.float32)[None, :]
    x[:, 7] = np.linspace(-1, 1, h, dtype=np.float32)[:, None]
    return x


def build(config: ModelConfig = ModelConfig()) -> Any:
    """A freshly initialised :class:`OccupancyNet` (needs torch)."""
    torch = require_torch()
    nn = torch.nn
    F = torch.nn.functional  # noqa: N806 - torch's own name

    def conv(cin: int, cout: int, stride: int = 1) -> list[Any]:
        return [nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                nn.ReLU(inplace=True)]

    class OccupancyNet(nn.Module):
        """U-Net on the image subsampled by 2: stride-2 encoder stages from 1/4 of the input
        resolution down, bilinear upsampling with skips back to 1/4, one light stage at 1/2 that
        sees the subsampled input again, and one logit a pixel, upsampled to the input size."""

        def __init__(self, cfg: ModelConfig) -> None:
            super().__init__()
            w = [int(v) for v in cfg.widths]
            self.config = cfg
            self.down = nn.ModuleList([
                nn.Sequential(*conv(IN_CHANNELS if i == 0 else w[i - 1], w[i], 2),
                              *conv(w[i], w[i])) for i in range(len(w))])
            # the target size again at the bottleneck, where the receptive field is widest
            self.film = nn.Linear(3, 2 * w[-1])
            self.up = nn.ModuleList([
                nn.Sequential(*conv(w[i + 1] + w[i], w[i]), *conv(w[i], w[i]))
                for i in reversed(range(len(w) - 1))])
            fine = max(w[0] // 2, 1)
            self.fine = nn.Sequential(*conv(w[0] + IN_CHANNELS, fine))
            self.head = nn.Conv2d(fine, 1, 1)
            # start from "almost nowhere" (the occupied share of an image is a few per cent),
            # not from sigmoid(0) = 0.5 everywhere
            nn.init.constant_(self.head.bias, -4.0)

        def forward(self, x: Any) -> Any:
            h, wd = x.shape[-2:]
            half = x[:, :, ::2, ::2]
            skips = []
            y = half
            for stage in self.down:
                y = stage(y)
                skips.append(y)
            gamma, beta = self.film(x[:, 3:6, 0, 0]).chunk(2, dim=1)
            y = y * (1 + gamma[:, :, None, None]) + beta[:, :, None, None]
            for stage, skip in zip(self.up, reversed(skips[:-1]), strict=True):
                y = F.interpolate(y, size=skip.shape[-2:], mode="bilinear", align_corners=False)
                y = stage(torch.cat([y, skip], dim=1))
            y = F.interpolate(y, size=half.shape[-2:], mode="bilinear", align_corners=False)
            y = self.head(self.fine(torch.cat([y, half], dim=1)))
            return F.interpolate(y, size=(h, wd), mode="bilinear", align_corners=False)[:, 0]

    return OccupancyNet(config)


def predict(model: Any, x: np.ndarray, batch_size: int = 16) -> np.ndarray:
    """``sigmoid`` of the network's output for encoded inputs ``x`` (:func:`encode`), in
    batches: the peak-1 occupancy estimates, ``(n, h, w)`` float32."""
    torch = require_torch()
    out = np.empty((len(x),) + x.shape[2:], dtype=np.float32)
    with torch.inference_mode():
        for i in range(0, len(x), batch_size):
            logits = model(torch.from_numpy(x[i:i + batch_size]))
            out[i:i + batch_size] = torch.sigmoid(logits).numpy()
    return out


def save(path: str | os.PathLike, model: Any, norm: InputNorm, meta: dict[str, Any]) -> None:
    """Write the weights file atomically (loadable with ``weights_only=True``)."""
    torch = require_torch()
    import io

    from ..scene import write_atomic

    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    blob = {"format": FORMAT, "version": VERSION,
            "config": {"widths": list(model.config.widths)}, "norm": asdict(norm),
            "state_dict": state, "meta": meta}
    buf = io.BytesIO()
    torch.save(blob, buf)
    write_atomic(Path(path), buf.getvalue())


def load(path: str | os.PathLike) -> tuple[Any, InputNorm, dict[str, Any]]:
    """The network (in eval mode), its input scaling and its metadata from a weights file.

    Raises
    ------
    WeightsError
        When the file is missing, unreadable, not a laxray occupancy network, or its tensors do
        not fit the architecture it names.
    """
    torch = require_torch()
    p = Path(path)
    if not p.is_file():
        raise WeightsError(f"weights file {p} does not exist")
    try:
        blob = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a damaged or foreign file
        raise WeightsError(f"{p} is not a readable weights file ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0] if str(exc) else 'no details'})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise WeightsError(f"{p} is not a laxray occupancy network (no '{FORMAT}' header)")
    if blob.get("version") != VERSION:
        raise WeightsError(f"{p} is version {blob.get('version')} of the weights format; this "
                           f"laxray reads version {VERSION}")
    try:
        config = ModelConfig(tuple(int(w) for w in blob["config"]["widths"]))
        norm = InputNorm(**{k: float(v) for k, v in blob["norm"].items()})
        model = build(config)
        model.load_state_dict(blob["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise WeightsError(f"{p} does not fit the occupancy network it names: {first}") from None
    model.eval()
    return model, norm, dict(blob.get("meta") or {})
